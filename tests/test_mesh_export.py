"""Exported files reload closed, with the volume that was written."""

import math

import numpy as np
import pytest
import trimesh

from meshstaple.errors import InputError
from meshstaple.mesh import build_mesh
from meshstaple.mesh.export import FORMATS, export_particle
from meshstaple.particle import barbed_staple, staple

DESIGNS = {
    "staple": staple(angle=60.0),
    "staple-d1e-4": staple(diameter=1e-4),
    "barbed-square": barbed_staple(section="square"),
    "staple-twist90-square": staple(twist=90.0, section="square"),
}

# Coordinate rounding of each writer, as a fraction of the largest coordinate
# (float32 formats) or in mm (OBJ's 8 decimals); 3MF writes full precision.
RELATIVE_QUANTUM = {".stl": 2.0**-23, ".ply": 2.0**-23, ".glb": 2.0**-23, ".3mf": 2.0**-52, ".obj": 0.0}
ABSOLUTE_QUANTUM = {".obj": 0.5e-8}


def reload(path):
    mesh = trimesh.load(path, force="mesh")
    if path.suffix == ".glb":  # glTF is in metres
        mesh.apply_scale(1e3)
    return mesh


def volume_tolerance(mesh, suffix):
    """|dV| / V when each vertex moves by at most sqrt(3) quanta: area x shift / volume."""
    quantum = RELATIVE_QUANTUM[suffix] * float(np.abs(mesh.bounds).max()) + ABSOLUTE_QUANTUM.get(suffix, 0.0)
    return math.sqrt(3.0) * quantum * mesh.area / mesh.volume + 1e-12


@pytest.mark.parametrize("suffix", list(FORMATS))
@pytest.mark.parametrize("name", list(DESIGNS))
def test_export_reloads_closed_with_same_volume(tmp_path, name, suffix):
    if suffix == ".3mf":
        pytest.importorskip("lxml")
    path = tmp_path / f"part{suffix}"
    report = export_particle(DESIGNS[name], path, scale=20.0, copies=2)
    mesh = reload(path)
    assert report.path == path and report.copies == 2 and report.watertight
    assert mesh.is_watertight and mesh.is_winding_consistent and mesh.is_volume
    assert len(mesh.faces) == report.triangles
    assert mesh.volume == pytest.approx(report.volume, rel=volume_tolerance(mesh, suffix))


def test_float32_tolerance_of_an_ordinary_design(tmp_path):
    """For a 20 mm staple STL holds the volume to well within 1e-5."""
    report = export_particle(DESIGNS["staple"], tmp_path / "a.stl", scale=20.0)
    assert reload(tmp_path / "a.stl").volume == pytest.approx(report.volume, rel=1e-6)


def test_slivers_are_collapsed_before_float32(tmp_path):
    particle = DESIGNS["staple"]
    mesh = build_mesh(particle)
    mesh.apply_scale(20.0)
    assert mesh.edges_unique_length.min() < 2.0**-22 * np.abs(mesh.bounds).max()  # booleans leave slivers
    export_particle(particle, tmp_path / "a.stl", scale=20.0)
    assert reload(tmp_path / "a.stl").is_watertight


def test_volume_is_in_cubic_millimetres(tmp_path):
    particle = DESIGNS["barbed-square"]
    report = export_particle(particle, tmp_path / "a.ply", scale=12.5, copies=3)
    assert report.volume == pytest.approx(3 * particle.volume * 12.5**3, rel=1e-9)


@pytest.mark.parametrize("copies", [1, 5])
def test_copies_lie_flat_on_the_plate_apart(tmp_path, copies):
    particle = staple(angle=60.0, twist=40.0)
    gap = 1.5
    export_particle(particle, tmp_path / "plate.stl", scale=10.0, copies=copies, gap=gap)
    bodies = reload(tmp_path / "plate.stl").split(only_watertight=False)
    assert len(bodies) == copies
    single = build_mesh(particle)
    single.apply_scale(10.0)
    hull = single.convex_hull  # a part rests on a face of its hull: the thinnest such rest
    thinnest = float(np.ptp(hull.vertices @ hull.face_normals.T, axis=0).min())
    for body in bodies:
        assert body.bounds[0, 2] == pytest.approx(0.0, abs=1e-5)
        assert body.extents[2] == pytest.approx(thinnest, rel=1e-5)
    for i in range(copies):
        for j in range(i + 1, copies):
            a, b = bodies[i].bounds, bodies[j].bounds
            separation = np.maximum(b[0] - a[1], a[0] - b[1])[:2].max()
            assert separation >= gap - 1e-4


def test_unknown_suffix_names_the_rule(tmp_path):
    with pytest.raises(InputError, match=r"export.path: .*\.step.*\.stl, \.3mf, \.obj, \.ply, \.glb"):
        export_particle(DESIGNS["staple"], tmp_path / "a.step")


def test_missing_writer_package_is_named(tmp_path, monkeypatch):
    import meshstaple.mesh.export as export

    real = export.importlib.util.find_spec
    monkeypatch.setattr(export.importlib.util, "find_spec", lambda name: None if name == "lxml" else real(name))
    with pytest.raises(InputError, match="pip install lxml"):
        export_particle(DESIGNS["staple"], tmp_path / "a.3mf")


def test_unwritable_path(tmp_path):
    with pytest.raises(InputError, match="cannot write"):
        export_particle(DESIGNS["staple"], tmp_path / "missing" / "a.stl")


@pytest.mark.parametrize(
    "kwargs, key",
    [({"scale": 0.0}, "export.scale"), ({"scale": float("inf")}, "export.scale"), ({"copies": 0}, "export.copies"),
     ({"copies": 2.0}, "export.copies"), ({"gap": 0.0}, "export.gap"), ({"gap": -1.0}, "export.gap")],
)
def test_bad_arguments(tmp_path, kwargs, key):
    with pytest.raises(InputError, match=key):
        export_particle(DESIGNS["staple"], tmp_path / "a.stl", **kwargs)


def exact_reload(path):
    """The written STL with vertices joined only where their float32 coordinates are equal (no tolerance)."""
    raw = trimesh.load(path, process=False)
    vertices, inverse = np.unique(raw.vertices, axis=0, return_inverse=True)
    return trimesh.Trimesh(vertices, inverse.reshape(-1)[raw.faces], process=False)


@pytest.mark.parametrize("scale", [2e-3, 1e4, 5e8])
def test_any_stated_size_exports_closed(tmp_path, scale):
    """Frame and plate are computed at unit size, so trimesh's absolute tolerances hold at any size."""
    p = staple(leg=0.5, diameter=0.05)
    report = export_particle(p, tmp_path / "a.stl", scale=scale, segments=8, copies=2)
    unit = export_particle(p, tmp_path / "u.stl", scale=1.0, segments=8, copies=2)
    assert report.watertight and report.triangles == unit.triangles
    assert report.volume / scale**3 == pytest.approx(unit.volume, rel=1e-6)
    back, one = exact_reload(tmp_path / "a.stl"), exact_reload(tmp_path / "u.stl")
    assert back.is_watertight and len(back.faces) == report.triangles
    assert float(back.extents.max()) == pytest.approx(float(one.extents.max()) * scale, rel=1e-6)


@pytest.mark.parametrize("scale", [1e-7, 1e15])
def test_sizes_outside_the_stated_range_are_refused(tmp_path, scale):
    with pytest.raises(InputError, match="export.scale: .* parts from 0.001 to 1e\\+09 mm"):
        export_particle(staple(), tmp_path / "a.stl", scale=scale, segments=8)


def test_plate_progress_counts_every_copy(tmp_path):
    seen = []
    export_particle(staple(), tmp_path / "a.stl", segments=6, copies=20, progress=lambda d, n: seen.append((d, n)))
    assert seen == [(16, 20), (20, 20)]
