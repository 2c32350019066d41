r"""The geometry of a throw-bounce-tangle pair, one registry entry per engine.

The stages of :mod:`meshstaple._kernels.tbt` and the trap rules of
:mod:`meshstaple._kernels.traps` ask a pair seven questions; each is an
operation of the registry :data:`ENGINES`, dispatched at compile time on the
type of ``pair.engine`` (as the rule registries dispatch on their rules), so
that a run compiles one engine only:

``pair_overlaps(engine, pair, r, tx, ty, tz)``
    do the solids overlap at the pose (stage 2)?
``pair_contact(engine, pair, r, tx, ty, tz, ux, uy, uz, floor, apart)``
    (s, i, j): the least s >= 0 at which the solids touch along u, among the
    pieces whose contact interval ends beyond ``floor`` (-inf: every piece,
    the throw of stage 3; ``pair.eps``: leave the touching pieces out, the
    renewed contact of the trap tests); ``apart``: the pose is known to be
    apart (it passed the placement test); (inf, -1, -1) if none. i and j
    name the touching pieces (engine-specific);
``contact_frame(engine, pair, r, tx, ty, tz, ux, uy, uz, s, i, j)``
    contact point on particle 1 and unit normal (1 to 2) of a contact found
    by ``pair_contact``;
``pair_engagement(engine, pair, r, tx, ty, tz)``
    (branch, triangle, tau, engaged): the first forward crossing and the
    verdict of reciprocal engagement (stage 4);
``pair_escape(engine, pair, r, tx, ty, tz, bx, by, bz, los, his, start)``
    the translation along b at which the engagement is lost;
``pair_work(engine, pair)``
    the interval lists (los, his, start) that ``pair_escape`` fills;
``edge_recontact(engine, pair, r, tx, ty, tz, bx, by, bz, edges, s_c)``
    does a backbone segment of 1 among ``edges`` make the renewed contact
    at ``s_c``? (the ``wedged`` trap).

``capsules`` (:class:`Capsules`) answers from backbones and radii
(:mod:`meshstaple._kernels.traps`); ``meshes`` from triangle meshes
(:mod:`meshstaple._kernels.meshes`).
"""

from __future__ import annotations

from typing import NamedTuple

from meshstaple._kernels.rules import Family

__all__ = ["ENGINES", "Capsules", "pair_overlaps", "pair_contact", "contact_frame", "pair_engagement", "pair_escape",
           "pair_work", "edge_recontact"]


def pair_overlaps(engine, pair, r, tx, ty, tz):
    """Dispatcher (compiled code only)."""
    raise NotImplementedError("called from compiled kernels")


def pair_contact(engine, pair, r, tx, ty, tz, ux, uy, uz, floor, apart):
    """Dispatcher (compiled code only)."""
    raise NotImplementedError("called from compiled kernels")


def contact_frame(engine, pair, r, tx, ty, tz, ux, uy, uz, s, i, j):
    """Dispatcher (compiled code only)."""
    raise NotImplementedError("called from compiled kernels")


def pair_engagement(engine, pair, r, tx, ty, tz):
    """Dispatcher (compiled code only)."""
    raise NotImplementedError("called from compiled kernels")


def pair_escape(engine, pair, r, tx, ty, tz, bx, by, bz, los, his, start):
    """Dispatcher (compiled code only)."""
    raise NotImplementedError("called from compiled kernels")


def pair_work(engine, pair):
    """Dispatcher (compiled code only)."""
    raise NotImplementedError("called from compiled kernels")


def edge_recontact(engine, pair, r, tx, ty, tz, bx, by, bz, edges, s_c):
    """Dispatcher (compiled code only)."""
    raise NotImplementedError("called from compiled kernels")


ENGINES = Family("sampling.backend", pair_overlaps, pair_contact, contact_frame, pair_engagement, pair_escape,
                 pair_work, edge_recontact)


class Capsules(NamedTuple):
    """The exact capsule engine: everything is in the pair's bodies."""
