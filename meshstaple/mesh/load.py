"""Particles from surface files (STL, OBJ, PLY and the other formats trimesh reads).

File coordinates are taken as config length units, unscaled. A file is at
most :data:`MAX_FILE_BYTES` and :data:`~meshstaple.mesh.build.MAX_TRIANGLES` triangles; its
extents are lengths (1e-30 to 1e30, its thickness within 1e12 of its
length).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import trimesh

from meshstaple.errors import InputError
from meshstaple.mesh.build import MAX_TRIANGLES, resting_frame
from meshstaple.particle.particle import CrossSection, Particle
from meshstaple.particle.spec import DEFAULTS as D
from meshstaple.particle.spec import declared
from meshstaple.schema import Length, check_ratios

__all__ = ["load_mesh_particle", "own_solid_crossings", "MAX_FILE_BYTES"]

MAX_FILE_BYTES = 512 * 2**20
# Net points may lie this fraction of the surface's size outside its bounding box (rounding of exported files).
NET_SLACK = 1e-6


def own_solid_crossings(particle: Particle) -> list[int]:
    """Indices of the nets of a surface particle that pass through its own solid; a warning names each.

    A net vertex inside the solid (winding number > 1/2), or a net triangle
    meeting the surface. Such a net is kept: the part inside the particle
    cannot be met by another particle, so only its part outside counts
    (docs/model.md, "Nets of imported surfaces").
    """
    from meshstaple._kernels.meshes import build_tree, soups_meet
    from meshstaple._kernels.overlap import winding_numbers

    mesh = particle.surface
    tris = np.ascontiguousarray(mesh.vertices[mesh.faces], dtype=np.float64)
    tree = build_tree(tris)
    grow = 1e-12 * float(np.ptp(mesh.vertices, axis=0).max())
    identity = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    found = []
    for k, poly in enumerate(particle.nets):
        inside = winding_numbers(np.ascontiguousarray(poly, dtype=np.float64), tris) > 0.5
        net = build_tree(particle.net_triangles[particle.net_ids == k])
        if inside.any() or soups_meet(tree, net, identity, 0.0, 0.0, 0.0, grow, False, np.zeros((0, 2, 3)), 0.0,
                                                  np.zeros((0, 0)))[0] >= 0:
            found.append(k)
    if found:
        names = ", ".join(f"particle.nets[{k}]" for k in found)
        warnings.warn(f"{names} pass(es) through the surface's own solid; only the part outside it can be met "
                      "by another particle", UserWarning, stacklevel=3)
    return found


@declared()
def load_mesh_particle(path: str | Path, nets: Sequence = D.nets,
                       reference_length: float | None = D.reference_length) -> Particle:
    """Read a closed surface as a particle without backbone.

    Parameters
    ----------
    path : str or Path
        A surface file; the format follows the suffix.
    nets : sequence of (k, 3) float
        Catch-net polygons in file coordinates, k >= 3 each.
    reference_length : float, optional
        l of Eq. 3 [length]; default the length of the surface lying flat
        (its x extent in :func:`~meshstaple.mesh.build.resting_frame`).

    Returns
    -------
    Particle
        ``kind="mesh"``, no nodes or edges, the surface as read. Its
        cross-section is round with diameter the height of the surface lying
        flat (its least width over the normals of its convex hull): the
        thickness of a flat part, an upper bound for any other.

    Raises
    ------
    InputError
        Keyed ``particle.file``: the file cannot be read, is too large, holds
        no triangles, is not a closed, consistently wound, outward-facing
        surface, or its size is outside the length limits.
        Keyed ``particle.nets[k]``: a net is not a list of [x, y, z] points.
    """
    path = Path(path)
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise InputError("particle.file", f"cannot read {path}: {exc.strerror}") from None
    if size > MAX_FILE_BYTES:
        raise InputError("particle.file", f"{path} has {size} bytes; at most {MAX_FILE_BYTES} are read")
    try:
        mesh = trimesh.load(path, force="mesh")
    except Exception as exc:  # trimesh's readers raise many types; all mean "unreadable"
        message = " ".join(str(exc).split()) or type(exc).__name__
        if isinstance(exc, ImportError):  # an optional decoder trimesh reaches for on text it cannot read
            message = f"not a {path.suffix.lstrip('.').upper() or 'mesh'} file trimesh can decode"
        raise InputError("particle.file", f"cannot read {path}: {message}") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise InputError("particle.file", f"{path} holds no triangles; it must be a closed surface")
    if len(mesh.faces) > MAX_TRIANGLES:
        raise InputError("particle.file", f"{path} has {len(mesh.faces)} triangles; at most {MAX_TRIANGLES} are allowed")
    if not np.all(np.isfinite(mesh.vertices)):
        raise InputError("particle.file", f"{path} has non-finite vertex coordinates")
    Length()("particle.file", float(np.ptp(mesh.vertices, axis=0).max()))
    if not mesh.is_watertight:
        raise InputError("particle.file", f"{path} is not watertight; every edge must join exactly two triangles")
    if not mesh.is_winding_consistent:
        raise InputError("particle.file", f"{path} is not consistently wound; neighbouring triangles must agree")
    if not (mesh.volume > 0 and mesh.is_volume):
        raise InputError("particle.file", f"{path} encloses volume {mesh.volume:.6g}; the normals must face outward")
    polys = []
    for k, net in enumerate(nets):
        try:
            poly = np.asarray(net, dtype=np.float64)
        except (TypeError, ValueError):
            poly = np.zeros(0)
        if poly.ndim != 2 or poly.shape[1] != 3:
            raise InputError(f"particle.nets[{k}]", "must be a list of [x, y, z] points")
        if len(poly) < 3:
            raise InputError(f"particle.nets[{k}]", f"has {len(poly)} points; a net is a polygon of at least 3")
        if not np.all(np.isfinite(poly)):
            raise InputError(f"particle.nets[{k}]", "has non-finite coordinates")
        lo, hi = mesh.bounds
        slack = NET_SLACK * float(np.ptp(mesh.vertices, axis=0).max())
        outside = np.flatnonzero(((poly < lo - slack) | (poly > hi + slack)).any(axis=1))
        if len(outside):
            raise InputError(f"particle.nets[{k}]", f"point {int(outside[0])} {poly[outside[0]].tolist()} lies outside "
                             "the surface's bounding box; a net spans the particle's own openings")
        polys.append(poly)
    extents = resting_frame(mesh)[1]
    check_ratios("the surface's length", float(extents[0]),
                 {"particle.file": float(extents[2]), "particle.reference_length": reference_length})
    ref = float(extents[0]) if reference_length is None else reference_length
    particle = Particle(
        nodes=np.zeros((0, 3)),
        edges=np.zeros((0, 2), dtype=np.int64),
        cross_section=CrossSection.round(float(extents[2])),
        nets=tuple(polys),
        reference_length=ref,
        kind="mesh",
        surface=mesh,
    )
    own_solid_crossings(particle)
    return particle
