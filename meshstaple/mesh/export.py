"""Export particle meshes for printing or viewing, in millimetres.

The writer is chosen by the file suffix from :data:`FORMATS`. Copies are laid
out on a build plate: each lies flat in its
:func:`~meshstaple.mesh.build.resting_frame` (thinnest direction vertical,
longest side along x), at z >= 0, on a grid with a gap between neighbours.

Booleans leave slivers: edges far shorter than any feature, where surfaces
cross at grazing angles. Rounded to the float32 coordinates of STL or glTF,
their ends can fall together and break the surface, so before writing, every
edge shorter than :math:`2^{-22}` of the plate's largest coordinate (at least
twice the float32 spacing there) is collapsed and its faces dropped. That
moves the surface by less than that length; the ends of the edges left cannot
round to one point, and the written mesh stays closed.
"""

from __future__ import annotations

import importlib.util
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from meshstaple.errors import InputError
from meshstaple.mesh.build import build_mesh, resting_frame
from meshstaple.particle.particle import Particle

__all__ = ["ExportReport", "FORMATS", "Format", "export_particle", "SIZE_MM"]

#: Largest extent of one exported part [mm]: 1 um to 1000 km. The file is exact at any size (float32 keeps 7
#: digits), but readers merge vertices closer than an absolute tolerance (trimesh: 1e-8), so smaller parts
#: would be read broken.
SIZE_MM = (1e-3, 1e9)


@dataclass(frozen=True)
class Format:
    """A file format trimesh writes.

    Parameters
    ----------
    file_type : str
        trimesh's name for the writer.
    description : str
    per_mm : float
        File length units per millimetre (glTF is in metres by specification).
    requires : tuple of str
        Packages trimesh needs for the writer, beyond its own dependencies.
    """

    file_type: str
    description: str
    per_mm: float = 1.0
    requires: tuple[str, ...] = ()


FORMATS: dict[str, Format] = {
    ".stl": Format("stl", "binary STL, float32 coordinates"),
    ".3mf": Format("3mf", "3D Manufacturing Format, unit millimetre", requires=("lxml", "networkx")),
    ".obj": Format("obj", "Wavefront OBJ, text with 8 decimals"),
    ".ply": Format("ply", "binary PLY, float32 coordinates"),
    ".glb": Format("glb", "binary glTF, float32 coordinates in metres", per_mm=1e-3),
}


@dataclass(frozen=True)
class ExportReport:
    """What :func:`export_particle` wrote.

    Parameters
    ----------
    path : Path
    triangles : int
        Triangles in the file, all copies.
    volume : float
        Volume of all copies [mm^3].
    watertight : bool
        Whether the written mesh is closed.
    copies : int
    placement : (4, 4) float
        The affine map from the particle's design coordinates to the file's
        coordinates of the first copy (scale, lay-flat rotation and shift,
        file unit): what carries its nets into the file's frame
        (:meth:`file_points`).
    """

    path: Path
    triangles: int
    volume: float
    watertight: bool
    copies: int
    placement: np.ndarray | None = None

    def file_points(self, points) -> np.ndarray:
        """Design-frame points (k, 3) carried to the file's coordinates of the first copy."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        return pts @ self.placement[:3, :3].T + self.placement[:3, 3]


def export_particle(
    particle: Particle,
    path: str | Path,
    scale: float = 1.0,
    segments: int = 32,
    copies: int = 1,
    gap: float | None = None,
    progress=None,
) -> ExportReport:
    """Write copies of a particle's mesh, laid flat on a build plate.

    Parameters
    ----------
    particle : Particle
    path : str or Path
        Output file; its suffix picks the format (see :data:`FORMATS`).
    scale : float
        Size of one config length unit [mm].
    segments : int
        Mesh resolution, as in :func:`~meshstaple.mesh.build.build_mesh`.
    copies : int
        Number of copies K >= 1, on a ceil(sqrt(K))-column grid.
    gap : float, optional
        Clearance between neighbouring copies' bounding boxes [mm]; default a
        tenth of the largest extent of one copy.
    progress : callable, optional
        ``progress(done, copies)`` as copies are laid on the plate.

    Returns
    -------
    ExportReport

    Raises
    ------
    InputError
        Unknown suffix, a missing package for the format, a file that cannot
        be written, a non-positive ``scale``, ``copies`` or ``gap``, or a part
        whose largest extent is outside :data:`SIZE_MM`.
    """
    path = Path(path)
    fmt = FORMATS.get(path.suffix.lower())
    if fmt is None:
        raise InputError("export.path", f"{path}: the suffix must be one of {', '.join(FORMATS)}")
    missing = [name for name in fmt.requires if importlib.util.find_spec(name) is None]
    if missing:
        names = ", ".join(missing)
        raise InputError("export.path", f"writing {path.suffix} needs {names} (pip install {' '.join(missing)})")
    if not (isinstance(scale, (int, float, np.floating)) and math.isfinite(scale) and scale > 0):
        raise InputError("export.scale", f"must be a positive size in mm per length unit, got {scale!r}")
    if isinstance(copies, bool) or not isinstance(copies, (int, np.integer)) or copies < 1:
        raise InputError("export.copies", f"must be a whole number >= 1, got {copies!r}")
    if gap is not None and not (isinstance(gap, (int, float, np.floating)) and math.isfinite(gap) and gap > 0):
        raise InputError("export.gap", f"must be a positive clearance in mm, got {gap!r}")
    one = build_mesh(particle, segments)
    size = float(one.extents.max())  # [length]
    if not SIZE_MM[0] <= size * scale <= SIZE_MM[1]:
        raise InputError("export.scale", f"{scale:g} mm per length unit makes the part {size * scale:.3g} mm long; "
                                         f"parts from {SIZE_MM[0]:g} to {SIZE_MM[1]:g} mm are written")
    # lay out a copy of unit size: trimesh's hull and merging tolerances are absolute, so the frame and the
    # plate are computed where they hold, then scaled to millimetres
    one.apply_scale(1.0 / size)
    flat = _lay_flat(one)
    gap = 0.1 * float(one.extents.max()) if gap is None else float(gap) / (size * scale)
    plate = _arrange(one, int(copies), gap, progress)
    plate = _collapse_short_edges(plate, 2.0**-22 * float(np.abs(plate.bounds).max()))
    plate.apply_scale(size * scale)
    # design -> body frame (origin at the centroid) -> unit size -> laid flat -> mm -> file unit
    to_body = np.eye(4)
    to_body[:3, 3] = -particle.centroid
    placement = (np.diag([fmt.per_mm * size * scale] * 3 + [1.0]) @ flat @ np.diag([1.0 / size] * 3 + [1.0])
                 @ to_body)
    report = ExportReport(path, len(plate.faces), float(plate.volume), bool(plate.is_watertight), int(copies),
                          placement)
    plate.apply_scale(fmt.per_mm)
    try:
        plate.export(path, file_type=fmt.file_type)
    except OSError as exc:
        raise InputError("export.path", f"cannot write {path}: {exc.strerror or exc}") from None
    return report


def _lay_flat(mesh: trimesh.Trimesh) -> np.ndarray:
    """Turn ``mesh`` in place into its resting frame, with bounds from 0; returns the (4, 4) transform applied."""
    transform = np.eye(4)
    transform[:3, :3] = resting_frame(mesh)[0]
    mesh.apply_transform(transform)
    shift = -mesh.bounds[0]
    mesh.apply_translation(shift)
    transform[:3, 3] = shift
    return transform


def _arrange(mesh: trimesh.Trimesh, copies: int, gap: float, progress=None) -> trimesh.Trimesh:
    """``copies`` translated copies of a mesh with bounds from 0, on a grid (one array, no per-copy meshes)."""
    if copies == 1:
        return mesh.copy()
    columns = math.ceil(math.sqrt(copies))
    pitch = mesh.extents[:2] + gap
    nv = len(mesh.vertices)
    vertices = np.empty((copies, nv, 3))
    faces = np.empty((copies,) + mesh.faces.shape, dtype=np.int64)
    for k in range(copies):
        row, column = divmod(k, columns)
        vertices[k] = mesh.vertices + [column * pitch[0], row * pitch[1], 0.0]
        faces[k] = mesh.faces + k * nv
        if progress is not None and ((k + 1) % 16 == 0 or k + 1 == copies):
            progress(k + 1, copies)
    return trimesh.Trimesh(vertices.reshape(-1, 3), faces.reshape(-1, 3), process=False)


def _collapse_short_edges(mesh: trimesh.Trimesh, length: float) -> trimesh.Trimesh:
    """Merge the ends of every edge shorter than ``length``; drop the faces that vanish.

    Each cluster of merged vertices keeps the position of its lowest-indexed
    vertex. Faces left with a repeated vertex go, and so do pairs of faces on
    the same three vertices (opposite fins left by a collapse).
    """
    short = mesh.edges_unique[mesh.edges_unique_length < length]
    if len(short) == 0:
        return mesh
    n = len(mesh.vertices)
    graph = coo_matrix((np.ones(len(short)), (short[:, 0], short[:, 1])), shape=(n, n))
    _, cluster = connected_components(graph, directed=False)
    keeper = np.full(cluster.max() + 1, n)
    np.minimum.at(keeper, cluster, np.arange(n))
    faces = keeper[cluster][mesh.faces]
    faces = faces[(faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 2] != faces[:, 0])]
    _, inverse, counts = np.unique(np.sort(faces, axis=1), axis=0, return_inverse=True, return_counts=True)
    out = trimesh.Trimesh(mesh.vertices, faces[counts[inverse.reshape(-1)] == 1], process=False)
    out.remove_unreferenced_vertices()
    return out
