"""A poured bundle as a 3D scene (PLY with vertex colours, or GLB): lifted particles red, the rest grey, the tool blue."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

from meshstaple.bundle.pour import Bundle
from meshstaple.errors import InputError
from meshstaple.mesh.build import build_mesh

__all__ = ["bundle_scene", "write_scene", "COLOURS"]

COLOURS = {"lifted": (214, 39, 40, 255), "bundle": (170, 170, 170, 255), "tool": (31, 119, 180, 255)}


def _copies(mesh: trimesh.Trimesh, rotations: np.ndarray, positions: np.ndarray, colour) -> list:
    out = []
    for rot, pos in zip(rotations, positions):
        v = mesh.vertices @ rot.T + pos
        out.append(trimesh.Trimesh(v, mesh.faces, vertex_colors=np.tile(colour, (len(v), 1)), process=False))
    return out


def bundle_scene(bundle: Bundle, lifted_ids=(), segments: int = 8) -> trimesh.Trimesh:
    """One mesh of every particle and the tool's staples and handle, coloured by role [length]."""
    mesh = build_mesh(bundle.particle, segments=segments)
    up = np.zeros(bundle.n, dtype=bool)
    up[np.asarray(lifted_ids, dtype=np.int64)] = True
    parts = _copies(mesh, bundle.rotations[up], bundle.positions[up], COLOURS["lifted"])
    parts += _copies(mesh, bundle.rotations[~up], bundle.positions[~up], COLOURS["bundle"])
    tool = bundle.tool
    if tool is not None:
        parts += _copies(build_mesh(tool.particle, segments=segments), tool.rotations, tool.positions, COLOURS["tool"])
        a, b = tool.handle_below(float(bundle.segments()[..., 2].max()) + 0.5 * bundle.particle.reference_length)
        handle = trimesh.creation.cylinder(radius=tool.handle_radius, segment=np.array([a, b]), sections=segments)
        handle.visual.vertex_colors = np.tile(COLOURS["tool"], (len(handle.vertices), 1))
        parts.append(handle)
    return trimesh.util.concatenate(parts)


def write_scene(bundle: Bundle, path: str | Path, lifted_ids=(), segments: int = 8) -> Path:
    """Write the scene as ``.ply`` or ``.glb`` (by the suffix)."""
    path = Path(path)
    if path.suffix.lower() not in (".ply", ".glb"):
        raise InputError("--scene", f"the scene is written as .ply or .glb, got {path.suffix or 'no suffix'}")
    bundle_scene(bundle, lifted_ids, segments).export(path)
    return path
