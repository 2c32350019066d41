"""Imported surfaces become particles; bad files give one clear line."""

import numpy as np
import pytest
import trimesh

from meshstaple.errors import InputError
from meshstaple.mesh import build_mesh
from meshstaple.mesh.export import export_particle
from meshstaple.mesh.load import load_mesh_particle
from meshstaple.particle import staple


@pytest.fixture
def box_file(tmp_path):
    box = trimesh.creation.box(extents=[4.0, 2.0, 0.5])
    box.apply_translation([10.0, -3.0, 1.0])
    path = tmp_path / "box.stl"
    box.export(path)
    return path


def test_box_becomes_a_mesh_particle(box_file):
    net = [[10, -3, 1], [11, -3, 1], [11, -2, 1]]
    particle = load_mesh_particle(box_file, nets=[net])
    assert particle.kind == "mesh"
    assert len(particle.nodes) == 0 and len(particle.edges) == 0
    assert particle.volume == pytest.approx(4.0, rel=1e-9)
    assert np.allclose(particle.centroid, [10.0, -3.0, 1.0])
    assert particle.thickness == pytest.approx(0.5)  # the smallest oriented extent
    assert particle.reference_length == pytest.approx(4.0)  # the largest
    assert np.allclose(particle.nets[0], net)


def test_reference_length_is_kept(box_file):
    assert load_mesh_particle(box_file, reference_length=2.5).reference_length == 2.5


def test_build_mesh_returns_surface_in_body_frame(box_file):
    particle = load_mesh_particle(box_file)
    mesh = build_mesh(particle)
    assert np.allclose(mesh.center_mass, 0.0, atol=1e-12)
    assert np.allclose(mesh.extents, [4.0, 2.0, 0.5])
    assert np.allclose(particle.surface.center_mass, [10.0, -3.0, 1.0])  # the stored surface is untouched


@pytest.mark.parametrize("suffix", [".stl", ".obj", ".ply"])
def test_exported_staple_round_trips(tmp_path, suffix):
    design = staple()
    path = tmp_path / f"staple{suffix}"
    report = export_particle(design, path)
    particle = load_mesh_particle(path)
    assert particle.volume == pytest.approx(report.volume, rel=1e-5)  # float32 for STL and PLY
    assert 0.99 * design.thickness <= particle.thickness <= design.thickness * (1 + 1e-6)


def write(path, text):
    path.write_text(text) if isinstance(text, str) else path.write_bytes(text)
    return path


def open_box(path):
    box = trimesh.creation.box()
    box.update_faces(np.arange(10))
    box.export(path)
    return path


def inverted_box(path):
    box = trimesh.creation.box()
    box.invert()
    box.export(path)
    return path


def flipped_face_box(path):
    box = trimesh.creation.box()
    faces = box.faces.copy()
    faces[0] = faces[0, ::-1]
    trimesh.Trimesh(box.vertices, faces, process=False).export(path)
    return path


@pytest.mark.parametrize(
    "make, rule",
    [
        (lambda d: d / "missing.stl", "cannot read"),
        (lambda d: write(d / "junk.stl", b"\x00\x01junk"), "holds no triangles"),
        (lambda d: write(d / "empty.stl", "solid x\nendsolid x\n"), "holds no triangles"),
        (lambda d: write(d / "a.xyzq", "1 2 3\n"), "cannot read"),
        (lambda d: open_box(d / "open.obj"), "not watertight"),
        (lambda d: inverted_box(d / "inverted.stl"), "normals must face outward"),
        (lambda d: flipped_face_box(d / "flipped.ply"), "consistently wound"),
    ],
)
def test_bad_files_raise_one_line(tmp_path, make, rule):
    path = make(tmp_path)
    with pytest.raises(InputError, match=rule) as info:
        load_mesh_particle(path)
    assert info.value.key == "particle.file"
    assert path.name in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize("net", [[[0, 0], [1, 0], [0, 1]], [[0, 0, 0], [1, 0]], "abc"])
def test_bad_net(box_file, net):
    with pytest.raises(InputError, match=r"particle.nets\[0\]"):
        load_mesh_particle(box_file, nets=[net])
