"""Triangle meshes of particles: building, importing and exporting."""

from meshstaple.mesh.build import build_mesh, mesh_volume_error, rectangle_pieces, resting_frame
from meshstaple.mesh.export import FORMATS, ExportReport, export_particle
from meshstaple.mesh.load import load_mesh_particle

__all__ = [
    "FORMATS",
    "ExportReport",
    "build_mesh",
    "export_particle",
    "load_mesh_particle",
    "mesh_volume_error",
    "rectangle_pieces",
    "resting_frame",
]
