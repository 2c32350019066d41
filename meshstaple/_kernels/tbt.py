r"""Throw-bounce-tangle kernels on capsule chains (paper Eqs. 5-7), stage by stage.

Particle 1 is fixed at the identity of its body frame; particle 2 is posed by
a rotation r (row-major 9-tuple) and a translation t, and moves only by
translations s u. The stages, each a function of the pose:

1. **placement** (:func:`placement_pose`): orientation and point on the
   :math:`R_{ex}` sphere from the counter-based stream;
2. **placement overlap** (:func:`placement_overlaps`): the capsule overlap
   test of the engine (:func:`~meshstaple._kernels.overlap.chains_overlap`);
3. **first contact** (:func:`first_contact`): the engine's exact time of
   impact (capsules: :func:`~meshstaple._kernels.toi.apart_impact`, the placement
   test has just shown the pair apart), its contact point
   and normal (:func:`~meshstaple._kernels.toi.impact_contact`);
4. **engagement** (:func:`engagement`): the engine's net-crossing test
   (:func:`~meshstaple._kernels.nets.pose_engagement`), exact for centreline
   crossings;
5. **bounce and trap**: a direction of the sector :math:`\Omega_b`
   (:mod:`~meshstaple._kernels.bounces`) and the trap rule
   (:mod:`~meshstaple._kernels.traps`), both chosen by their registries.

A second engine implements stages 2-5 on its own geometry; stage 1 and the
estimator are shared.

The particle's arrays come grouped (:class:`Body`, :class:`Pair`), the
options too (:class:`Sampling`), and the random numbers of each placement
follow one layout (:func:`counter_layout`). The entry kernels take the
groups as tuples and hand them to the stages by reference
(:func:`~meshstaple._kernels.shared.by_reference`), which keeps compiling
them cheap. :func:`tbt_samples` returns one
row per placement with the columns :data:`COLUMNS`; :func:`tbt_detail`
returns the same rows and, per followed throw, the sampled pose, direction,
contact, normal, bounce and outcome (:data:`DETAIL`).
"""

from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np
from numba import typeof, types

from meshstaple._kernels import capsules, meshes  # noqa: F401  (the engines' registry entries)
from meshstaple._kernels.bounces import bounce_direction
from meshstaple._kernels.crossings import CROSSINGS, branch_meets
from meshstaple._kernels.engines import ENGINES, contact_frame, pair_contact, pair_engagement, pair_overlaps, pair_work
from meshstaple._kernels.jit import entry, kernel
from meshstaple._kernels.overlap import matrix9
from meshstaple._kernels.shared import by_reference, reference_type, share
from meshstaple._kernels.sampling import haar_rotation, relative_rotation, sphere_direction, uniform, unit_vector
from meshstaple._kernels.threads import run_ranges
from meshstaple._kernels.traps import trap_holds

__all__ = [
    "Body", "Pair", "Layout", "Director", "Sampling", "COLUMNS", "DETAIL", "WEIGHTINGS", "counter_layout",
    "director_layout", "stage_block", "trap_block", "STAGES", "compile_ahead", "compile_stages", "tbt_samples",
    "tbt_detail", "overlaps_at", "throw_distances", "engaged_at", "traps_at",
]

BLOCK = 64

# -- grouped inputs ------------------------------------------------------------------


@share
class Body(NamedTuple):
    """One particle's body-frame arrays.

    segs : (m, 2, 3) float, backbone segments; spheres : (m, 5) float, their
    bounding spheres (:func:`~meshstaple._kernels.overlap.segment_spheres`);
    tris : (t, 3, 3) float, non-degenerate net triangles; tri_net : (t,) int,
    their nets; corners : (c, 3) float, enclosed net corners; corner_net :
    (c,) int; corner_edges : (c, 2) int, the backbone segments that bound each
    corner (-1 for none); radius : capsule radius d/2 [length]; bounding :
    bounding radius of the solid [length].
    """

    segs: np.ndarray
    spheres: np.ndarray
    tris: np.ndarray
    tri_net: np.ndarray
    corners: np.ndarray
    corner_net: np.ndarray
    corner_edges: np.ndarray
    radius: float
    bounding: float


@share
class Pair(NamedTuple):
    """Two bodies and what their pair tests share.

    rho : r1 + r2; reach : sum of bounding radii; tau2 : (m1, m2) prism
    thresholds (:func:`~meshstaple._kernels.toi.pair_thresholds`); reach_f,
    reach_b : net-crossing early-out radii; crossing : the crossing rule
    (:data:`~meshstaple._kernels.crossings.CROSSINGS`); radius_f, radius_b :
    radii of the branches of 2 and of 1 (read by ``surface``); eps :
    tolerance of "moving apart" and of joining crossing intervals [length];
    engine : the geometry that answers the stages' questions, an entry of
    :data:`~meshstaple._kernels.engines.ENGINES` (``Capsules()``, or the
    meshes of :class:`~meshstaple._kernels.meshes.Meshes`).
    """

    one: Body
    two: Body
    rho: float
    reach: float
    tau2: np.ndarray
    reach_f: float
    reach_b: float
    crossing: tuple
    radius_f: float
    radius_b: float
    eps: float
    engine: tuple


class Layout(NamedTuple):
    """Where the uniforms of placement i live: counter ``i * stride + offset``.

    The offsets, in order: ``ROTATION`` (3 uniforms, the relative rotation),
    ``PLACEMENT`` (2, the point on the sphere), ``THROW`` (2 for K = 1, the
    throw direction; 3 for K > 1, the rotation of the direction set), then
    ``bounce`` + j ``bounce_width`` for the bounce of throw j. The director
    draws of the placement weighting live apart (:class:`Director`), so that
    both weightings draw the same placements and throws.
    """

    stride: int
    bounce: int
    bounce_width: int


class Director(NamedTuple):
    """The placement weighting's director draws: at most ``draws``, 2 uniforms each.

    Draw k of placement i uses counters ``base + i * stride + 2 k`` (with
    K = 1 the throw itself is draw 0 and k counts from 1). Passing None
    instead selects the throw weighting, and its code is then not compiled.
    """

    draws: int
    base: int
    stride: int


ROTATION = 0
PLACEMENT = 3
THROW = 5
BOUNCE = 8
# Start of the director draws: 2^62 counters away from any placement's own.
DIRECTOR = 2 ** 62


def counter_layout(directions: int, bounce_width: int) -> Layout:
    """The counter layout of a run's placements (the only place it is defined).

    Parameters
    ----------
    directions : int
        K, throws per placement.
    bounce_width : int
        Uniforms of one bounce draw (the bounce rule's ``uniforms``).
    """
    return Layout(BOUNCE + directions * bounce_width, BOUNCE, bounce_width)


def director_layout(directions: int, draws: int) -> Director:
    """The counters of the placement weighting's ``draws`` director draws per placement."""
    return Director(draws, DIRECTOR, 2 * max(draws - (1 if directions == 1 else 0), 0))


WEIGHTINGS = ("throw", "placement")


@share
class Sampling(NamedTuple):
    """Options of the sampler.

    r_ex : placement radius [length]; centre : (3,) float, the point of each
    particle the placement sphere joins (body frame); orientation, bases :
    :func:`~meshstaple._kernels.sampling.relative_rotation` mode and rests;
    placement : :func:`~meshstaple._kernels.sampling.sphere_direction` mode;
    directions : (K, 3) float, the throw set (K = 1: one uniform direction);
    throw_limit : longest throw that counts as a hit [length] (inf: none);
    need_engage, need_bounce : which stages run; layout : :class:`Layout`.
    The weighting is the ``director`` argument of the kernels (None: throw
    weighting; a :class:`Director`: placement weighting).
    """

    r_ex: float
    centre: np.ndarray
    orientation: int
    bases: np.ndarray
    placement: int
    directions: np.ndarray
    throw_limit: float
    need_engage: bool
    need_bounce: bool
    layout: Layout


# -- output columns --------------------------------------------------------------------

COLUMNS = ("accepted", "hit", "directed", "engaged", "trapped", "undirected")
"""Per placement: accepted (did not overlap); hit, the fraction of its K throws
that hit (Omega_v / 4 pi); directed, the weight of its directors (throw
weighting: the hits, each throw that hits is a director; placement weighting:
1, one director per placement); engaged and trapped, of its directors; and
undirected, 1 when the placement weighting found no director in its draws."""
ACCEPTED, HIT, DIRECTED, ENGAGED, TRAPPED, UNDIRECTED = range(len(COLUMNS))

DETAIL = ("placement", "direction", "accepted", "hit", "engaged", "trapped",
          "r00", "r01", "r02", "r10", "r11", "r12", "r20", "r21", "r22", "x", "y", "z", "ux", "uy", "uz",
          "distance", "px", "py", "pz", "nx", "ny", "nz", "bx", "by", "bz")
"""Per followed throw: placement index, throw index (-1 for the director of
the placement weighting), outcome flags, rotation, position at placement,
direction, distance to contact, contact point on particle 1, normal (1 to 2)
and bounce direction; NaN where a stage did not run."""
_D_POSE = 6
_D_DIR = 18
_D_CONTACT = 21


# -- the stages ---------------------------------------------------------------------------


@nb.njit(inline="always")
def placement_pose(i, key, smp, rot, tmp):
    """Stage 1: base counter c, rotation r (9-tuple, also in ``rot``) and translation t of placement i.

    The placement centre of particle 2 (``R centre + t``) lies on the sphere of
    radius r_ex about particle 1's (``centre``).
    """
    c = np.uint64(i) * np.uint64(smp.layout.stride)
    relative_rotation(smp.orientation, uniform(key, c + np.uint64(ROTATION)),
                      uniform(key, c + np.uint64(ROTATION + 1)), uniform(key, c + np.uint64(ROTATION + 2)),
                      smp.bases, rot, tmp)
    px, py, pz = sphere_direction(smp.placement, uniform(key, c + np.uint64(PLACEMENT)),
                                  uniform(key, c + np.uint64(PLACEMENT + 1)))
    k = smp.centre
    tx = smp.r_ex * px + (k[0] - (rot[0, 0] * k[0] + rot[0, 1] * k[1] + rot[0, 2] * k[2]))
    ty = smp.r_ex * py + (k[1] - (rot[1, 0] * k[0] + rot[1, 1] * k[1] + rot[1, 2] * k[2]))
    tz = smp.r_ex * pz + (k[2] - (rot[2, 0] * k[0] + rot[2, 1] * k[1] + rot[2, 2] * k[2]))
    return c, matrix9(rot), tx, ty, tz


@nb.njit(inline="always")
def placement_overlaps(pair, r, tx, ty, tz):
    """Stage 2: do the particles overlap at this pose (capsules: centreline distance < rho)?"""
    return pair_overlaps(pair.engine, pair, r, tx, ty, tz)


@nb.njit(inline="always")
def first_contact(pair, r, tx, ty, tz, ux, uy, uz, limit, apart):
    """Stage 3: (s, i, j), the translation along u to first contact and the touching pieces (segments, triangles).

    (inf, -1, -1) on a miss or when the contact lies beyond ``limit``.
    ``apart``: the pose passed the placement test, so its distance is not
    computed again (:func:`~meshstaple._kernels.toi.apart_impact`).
    """
    s, i, j = pair_contact(pair.engine, pair, r, tx, ty, tz, ux, uy, uz, -np.inf, apart)
    if i < 0 or s > limit:
        return np.inf, -1, -1
    return s, i, j


@nb.njit(inline="always")
def engagement(pair, r, tx, ty, tz):
    """Stage 4: (segment, triangle, tau, engaged) of the pose: the first forward crossing and the verdict."""
    return pair_engagement(pair.engine, pair, r, tx, ty, tz)


@nb.njit(inline="always")
def _throw_direction(smp, key, c, j, rot):
    """Throw direction j of the placement with base counter c (``rot`` holds the set's rotation)."""
    if smp.directions.shape[0] == 1:
        return unit_vector(uniform(key, c + np.uint64(THROW)), uniform(key, c + np.uint64(THROW + 1)))
    d = smp.directions[j]
    return (rot[0, 0] * d[0] + rot[0, 1] * d[1] + rot[0, 2] * d[2],
            rot[1, 0] * d[0] + rot[1, 1] * d[1] + rot[1, 2] * d[2],
            rot[2, 0] * d[0] + rot[2, 1] * d[1] + rot[2, 2] * d[2])


# An engaged contact waiting for its bounce: the pose at contact (rotation, translation), the
# throw direction, the contact normal and the first forward crossing's parameter ...
_C_ROT, _C_T, _C_U, _C_N, _C_TAU, _C_WIDTH = 0, 9, 12, 15, 18, 19
# ... and its throw index, forward crossing (segment of 2, triangle of 1), and detail row (-1: none).
_I_THROW, _I_SEG, _I_TRI, _I_ROW = 0, 1, 2, 3


@nb.njit(inline="always")
def _put3(row, at, a, b, c):
    row[at] = a
    row[at + 1] = b
    row[at + 2] = c


@kernel
def _engage(pair, smp, r, tx, ty, tz, ux, uy, uz, s, i, j, throw, contact, ints, row, drow):
    """Stage 4 of a throw that hits. If engaged and a bounce is needed, store the contact; True if engaged.

    ``row``: its detail row, or None (then no detail code is compiled).
    """
    cx = tx + s * ux
    cy = ty + s * uy
    cz = tz + s * uz
    fs, ft, fa, engaged = engagement(pair, r, cx, cy, cz)
    if row is None:
        if not (engaged and smp.need_bounce):
            return engaged
        nx, ny, nz = contact_frame(pair.engine, pair, r, tx, ty, tz, ux, uy, uz, s, i, j)[3:]
    else:
        px, py, pz, nx, ny, nz = contact_frame(pair.engine, pair, r, tx, ty, tz, ux, uy, uz, s, i, j)
        row[4] = 1.0 if engaged else 0.0
        _put3(row, _D_CONTACT + 1, px, py, pz)
        _put3(row, _D_CONTACT + 4, nx, ny, nz)
    if engaged and smp.need_bounce:
        for k in range(9):
            contact[_C_ROT + k] = r[k]
        _put3(contact, _C_T, cx, cy, cz)
        _put3(contact, _C_U, ux, uy, uz)
        _put3(contact, _C_N, nx, ny, nz)
        contact[_C_TAU] = fa
        ints[_I_THROW] = throw
        ints[_I_SEG] = fs
        ints[_I_TRI] = ft
        ints[_I_ROW] = drow
    return engaged


@nb.njit(inline="always")
def _start_row(row, i, j, accepted, r, tx, ty, tz):
    row[0] = i
    row[1] = j
    row[2] = 1.0 if accepted else 0.0
    for k in range(9):
        row[_D_POSE + k] = r[k]
    _put3(row, _D_POSE + 9, tx, ty, tz)


@nb.njit(inline="always")
def _throw_row(row, ux, uy, uz, s, hit):
    row[3] = 1.0 if hit else 0.0
    _put3(row, _D_DIR, ux, uy, uz)
    row[_D_CONTACT] = s


@kernel
def _throws(c, key, pair, smp, r, tx, ty, tz, dset, engage, contacts, ints, detail):
    """The K throws of a placement; (hits, engaged, stored contacts, first throw's (s, i, j)).

    ``engage``: follow each hitting throw to engagement (throw weighting).
    """
    hits = 0
    engaged = 0
    stored = 0
    s0 = np.inf
    i0 = -1
    j0 = -1
    for j in range(smp.directions.shape[0]):
        ux, uy, uz = _throw_direction(smp, key, c, j, dset)
        s, a, b = first_contact(pair, r, tx, ty, tz, ux, uy, uz, smp.throw_limit, True)
        if detail is not None:
            if engage:
                _throw_row(detail[j], ux, uy, uz, s, a >= 0)
        if j == 0:
            s0, i0, j0 = s, a, b
        if a < 0:
            continue
        hits += 1
        if engage:
            if detail is None:
                e = _engage(pair, smp, r, tx, ty, tz, ux, uy, uz, s, a, b, j, contacts[stored], ints[stored], None, -1)
            else:
                e = _engage(pair, smp, r, tx, ty, tz, ux, uy, uz, s, a, b, j, contacts[stored], ints[stored],
                            detail[j], j)
            if e:
                engaged += 1
                if smp.need_bounce:
                    stored += 1
    return hits, engaged, stored, s0, i0, j0


@kernel
def _direct(i, c, key, pair, smp, director, r, tx, ty, tz, dset, contacts, ints, first_throw, detail):
    """Placement weighting: a director uniform in Omega_v (uniform draws until one hits).

    Returns (found, engaged, stored contacts).
    """
    K = smp.directions.shape[0]
    first = 1 if K == 1 else 0
    for k in range(director.draws):
        if k == 0 and first == 1:
            ux, uy, uz = _throw_direction(smp, key, c, 0, dset)
            s, a, b = first_throw
        else:
            cd = np.uint64(director.base) + np.uint64(i) * np.uint64(director.stride) + np.uint64(2 * (k - first))
            ux, uy, uz = unit_vector(uniform(key, cd), uniform(key, cd + np.uint64(1)))
            s, a, b = first_contact(pair, r, tx, ty, tz, ux, uy, uz, smp.throw_limit, True)
        if a < 0:
            continue
        if detail is None:
            e = _engage(pair, smp, r, tx, ty, tz, ux, uy, uz, s, a, b, 0, contacts[0], ints[0], None, -1)
        else:
            _throw_row(detail[0], ux, uy, uz, s, True)
            e = _engage(pair, smp, r, tx, ty, tz, ux, uy, uz, s, a, b, 0, contacts[0], ints[0], detail[0], 0)
        return True, e, 1 if e and smp.need_bounce else 0
    if detail is not None:
        detail[0, 3] = 0.0
    return False, False, 0


@kernel
def sample_placement(i, key, pair, smp, director, rot, tmp, dset, out, contacts, ints, detail):
    """Stages 1-4 of placement i.

    Fills its row ``out`` (:data:`COLUMNS`, all but ``trapped``), stores the
    engaged contacts that wait for a bounce in ``contacts`` (K, 19) and
    ``ints`` (K, 4), and, if ``detail`` is not None, its detail rows. Returns
    the number of stored contacts. Independent of the bounce and trap rules,
    so that a new rule compiles only :func:`trap_block`. ``director``: None
    (throw weighting) or a :class:`Director`.
    """
    c, r, tx, ty, tz = placement_pose(i, key, smp, rot, tmp)
    overlap = placement_overlaps(pair, r, tx, ty, tz)
    if detail is not None:
        for d in range(detail.shape[0]):
            _start_row(detail[d], i, d if director is None else -1, not overlap, r, tx, ty, tz)
    if overlap:
        return 0
    out[ACCEPTED] = 1.0
    K = smp.directions.shape[0]
    if K > 1:
        haar_rotation(uniform(key, c + np.uint64(THROW)), uniform(key, c + np.uint64(THROW + 1)),
                      uniform(key, c + np.uint64(THROW + 2)), dset)
    if director is None:
        hits, engaged, stored, s0, i0, j0 = _throws(c, key, pair, smp, r, tx, ty, tz, dset, smp.need_engage, contacts,
                                                    ints, detail)
        out[HIT] = hits / K
        out[DIRECTED] = hits / K
        out[ENGAGED] = engaged / K
        return stored
    hits, engaged, stored, s0, i0, j0 = _throws(c, key, pair, smp, r, tx, ty, tz, dset, False, contacts, ints, detail)
    out[HIT] = hits / K
    out[DIRECTED] = 1.0
    if not smp.need_engage:
        return 0
    found, e, stored = _direct(i, c, key, pair, smp, director, r, tx, ty, tz, dset, contacts, ints, (s0, i0, j0),
                               detail)
    out[ENGAGED] = 1.0 if e else 0.0
    out[UNDIRECTED] = 0.0 if found else 1.0
    return stored


@nb.njit(inline="always")
def bounce_and_trap(pair, smp, bounce, trap, key, i, contact, ints, los, his, start, detail):
    """Stage 5 of a stored engaged contact of placement i: a bounce drawn in Omega_b, and the trap test."""
    k = contact
    cb = (np.uint64(i) * np.uint64(smp.layout.stride)
          + np.uint64(smp.layout.bounce + ints[_I_THROW] * smp.layout.bounce_width))
    r = (k[0], k[1], k[2], k[3], k[4], k[5], k[6], k[7], k[8])
    bx, by, bz = bounce_direction(bounce, key, cb, k[_C_N], k[_C_N + 1], k[_C_N + 2], k[_C_U], k[_C_U + 1],
                                  k[_C_U + 2])
    trapped = trap_holds(trap, pair, r, k[_C_T], k[_C_T + 1], k[_C_T + 2], bx, by, bz, ints[_I_SEG], ints[_I_TRI],
                         k[_C_TAU], los, his, start)
    if detail is not None:
        row = detail[ints[_I_ROW]]
        row[5] = 1.0 if trapped else 0.0
        _put3(row, _D_CONTACT + 7, bx, by, bz)
    return trapped


@nb.njit(inline="always")
def _trap_work(pair):
    """The trap test's interval lists (los, his, start), from the pair's engine."""
    return pair_work(pair.engine, pair)


@nb.njit(inline="always")
def _work():
    """Scratch (3, 3) arrays of one thread: the rotation, the pancake yaw, the throw direction set's rotation."""
    return np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))


def _contact_buffers(n, directions):
    """Storage for the engaged contacts of n placements: (n K, 19) float, (n K, 4) int, owner (n K,) int."""
    m = int(n) * int(directions)
    return np.empty((m, _C_WIDTH)), np.empty((m, 4), dtype=np.int64), np.empty(m, dtype=np.int64)


@nb.njit(inline="always")
def _stage_block(pair, smp, director, key, first, out, contacts, ints, owner, detail, per):
    """:func:`stage_block` on the pair and sampling options by reference (inlined: its only caller)."""
    rot, tmp, dset = _work()
    m = 0
    for n in range(out.shape[0]):
        if detail is None:
            k = sample_placement(first + n, key, pair, smp, director, rot, tmp, dset, out[n], contacts[m:],
                                 ints[m:], None)
        else:
            k = sample_placement(first + n, key, pair, smp, director, rot, tmp, dset, out[n], contacts[m:],
                                 ints[m:], detail[n * per:(n + 1) * per])
        for q in range(k):
            owner[m + q] = n
        m += k
    return m


@nb.njit(inline="always")
def _trap_block(pair, smp, director, bounce, trap, key, first, out, contacts, ints, owner, m, detail, per):
    """:func:`trap_block` on the pair and sampling options by reference (inlined: its only caller)."""
    los, his, start = _trap_work(pair)
    for k in range(m):
        n = owner[k]
        if detail is None:
            trapped = bounce_and_trap(pair, smp, bounce, trap, key, first + n, contacts[k], ints[k], los, his, start,
                                      None)
        else:
            trapped = bounce_and_trap(pair, smp, bounce, trap, key, first + n, contacts[k], ints[k], los, his, start,
                                      detail[n * per:(n + 1) * per])
        if trapped:
            out[n, TRAPPED] += 1.0
    if director is None:
        K = smp.directions.shape[0]
        for n in range(out.shape[0]):
            out[n, TRAPPED] = out[n, TRAPPED] / K


@entry(nogil=True)
def stage_block(pair, smp, director, key, first, out, contacts, ints, owner, detail, per):
    """Stages 1-4 of placements first .. first + len(out) - 1; the rows ``out`` but their ``trapped``.

    Stores the engaged contacts that wait for a bounce (``contacts``,
    ``ints``; ``owner`` gives the row of each) and returns their number.
    ``detail``: None, or ``per`` detail rows per placement. Releases the GIL.
    The stages read ``pair`` and ``smp`` by reference
    (:func:`~meshstaple._kernels.shared.by_reference`).
    """
    return _stage_block(by_reference(pair), by_reference(smp), director, key, first, out, contacts, ints, owner, detail, per)


@entry(nogil=True)
def trap_block(pair, smp, director, bounce, trap, key, first, out, contacts, ints, owner, m, detail, per):
    """Stage 5 of the m stored contacts of :func:`stage_block`: fills the ``trapped`` column. Releases the GIL.

    The only kernel compiled anew for another bounce or trap rule; it reads
    ``pair`` and ``smp`` by reference, as :func:`stage_block` does.
    """
    _trap_block(by_reference(pair), by_reference(smp), director, bounce, trap, key, first, out, contacts, ints, owner, m, detail,
                per)


def _run_block(pair, smp, director, bounce, trap, key, first, out, detail, per):
    contacts, ints, owner = _contact_buffers(len(out), smp.directions.shape[0])
    m = stage_block(pair, smp, director, key, first, out, contacts, ints, owner, detail, per)
    if smp.need_bounce:  # without it the trap stage is neither run nor compiled
        trap_block(pair, smp, director, bounce, trap, key, first, out, contacts, ints, owner, m, detail, per)


STAGES = ("placement", "trap")


def compile_ahead(pair):
    """Compile (or load) what a first run's helper compiles before the trap stage, for the run to load.

    The two kernels both stages call, the engine's first contact and the
    crossing test, and the engine's contact frame, which only the
    placement stages call, last of their kernels. numba compiles a
    kernel's callees depth-first, as it types the calls, and caches each
    when it is done; a first run whose helper process compiles the trap
    stage while the run compiles the placement stages
    (:mod:`meshstaple.model.aside`) then finds these in the cache when it
    reaches them, instead of compiling them in both processes (the shared
    two) or in the longer process (the frame). The signatures are those of
    the stages' calls: ``pair_contact`` (the engine, the pair by reference,
    the rotation 9-tuple, six coordinates and the floor, the flag
    ``apart``), ``branch_meets`` (the rule and sixteen coordinates) and
    ``contact_frame`` (the engine, the pair, the rotation, seven
    coordinates, the segment and triangle indices).
    """
    f8 = types.float64
    posed = (typeof(pair.engine), reference_type(typeof(pair)), types.UniTuple(f8, 9))
    ENGINES.kernel(pair_contact, pair.engine).compile(posed + (f8,) * 7 + (types.boolean,))
    CROSSINGS.kernel(branch_meets, pair.crossing).compile((typeof(pair.crossing),) + (f8,) * 16)
    ENGINES.kernel(contact_frame, pair.engine).compile(posed + (f8,) * 7 + (types.int64,) * 2)


def compile_stages(pair, smp, director, bounce, trap, stages=STAGES):
    """Compile (or load from the cache) the kernels :func:`tbt_samples` runs, without running a placement.

    ``stages``: ``placement`` (:func:`stage_block`, stages 1-4) and/or
    ``trap`` (:func:`trap_block`, stage 5, only where ``smp.need_bounce``,
    after :func:`compile_ahead`); the arguments are those of
    :func:`tbt_samples`, so the kernels are the ones its run will call.
    """
    out = np.zeros((0, len(COLUMNS)))
    contacts, ints, owner = _contact_buffers(0, smp.directions.shape[0])
    key = np.uint64(0)
    if "placement" in stages:
        stage_block(pair, smp, director, key, 0, out, contacts, ints, owner, None, 0)
    if "trap" in stages and smp.need_bounce:
        compile_ahead(pair)
        trap_block(pair, smp, director, bounce, trap, key, 0, out, contacts, ints, owner, 0, None, 0)


def tbt_samples(pair, smp, director, bounce, trap, key, n):
    """(n, len(COLUMNS)) float: one row per placement of the chunk ``key`` (Eqs. 5-7).

    Rejected placements are rows of zeros. Every number depends only on
    (key, placement index), never on the thread (:func:`~meshstaple._kernels.threads.run_ranges`).
    """
    out = np.zeros((int(n), len(COLUMNS)))
    run_ranges(lambda a, b: _run_block(pair, smp, director, bounce, trap, key, a, out[a:b], None, 0), int(n), BLOCK)
    return out


def tbt_detail(pair, smp, director, bounce, trap, key, first, n):
    """Rows of placements first .. first + n - 1 of chunk ``key``, and their followed throws.

    Returns (rows, detail): rows (n, len(COLUMNS)) as :func:`tbt_samples`
    gives them, and detail (n R, len(DETAIL)) with R = K rows per placement
    (throw weighting) or 1 (the director of the placement weighting).
    """
    per = smp.directions.shape[0] if director is None else 1
    out = np.zeros((int(n), len(COLUMNS)))
    detail = np.full((int(n) * per, len(DETAIL)), np.nan)
    _run_block(pair, smp, director, bounce, trap, key, int(first), out, detail, per)
    return out, detail


# -- single-pose stage queries (tests, pictures) ----------------------------------------------


@entry
def overlaps_at(pair_tuple, rotation, translation):
    """Stage 2 at one pose, rotation (3, 3) and translation (3,)."""
    pair = by_reference(pair_tuple)
    t = translation
    return placement_overlaps(pair, matrix9(rotation), t[0], t[1], t[2])


@entry
def throw_distances(pair_tuple, rotation, translation, directions, limit):
    """Stage 3 at one pose: (K,) distance to contact per unit direction (inf on a miss)."""
    pair = by_reference(pair_tuple)
    r = matrix9(rotation)
    t = translation
    out = np.empty(directions.shape[0])
    for j in range(directions.shape[0]):
        u = directions[j]
        out[j] = first_contact(pair, r, t[0], t[1], t[2], u[0], u[1], u[2], limit, False)[0]
    return out


@entry
def engaged_at(pair_tuple, rotation, translation):
    """Stage 4 at one pose: (engaged, segment of 2, triangle of 1) of the first forward crossing."""
    pair = by_reference(pair_tuple)
    t = translation
    fs, ft, fa, ok = engagement(pair, matrix9(rotation), t[0], t[1], t[2])
    return ok, fs, ft


@entry
def traps_at(pair_tuple, trap, rotation, translation, bounce_dirs):
    """Stage 5 at one engaged pose: (B,) bool, does each bounce direction trap? All False if not engaged."""
    pair = by_reference(pair_tuple)
    out = np.zeros(bounce_dirs.shape[0], dtype=np.bool_)
    r = matrix9(rotation)
    t = translation
    fs, ft, fa, ok = engagement(pair, r, t[0], t[1], t[2])
    if not ok:
        return out
    los, his, start = _trap_work(pair)
    for k in range(bounce_dirs.shape[0]):
        b = bounce_dirs[k]
        out[k] = trap_holds(trap, pair, r, t[0], t[1], t[2], b[0], b[1], b[2], fs, ft, fa, los, his, start)
    return out
