"""Throw-bounce-tangle on the mesh engine: exact triangle-soup intervals against known answers, fcl and the capsules.

Monte Carlo assertions use fixed seeds and state their tolerance in standard
errors; geometric ones state their bound.
"""

import math
import re

import numpy as np
import pytest

from meshstaple._kernels import meshes as km
from meshstaple._kernels.overlap import matrix9
from meshstaple.engine.backend import net_crossings
from meshstaple.engine.fcl import MeshBackend
from meshstaple.errors import InputError
from meshstaple.model.montecarlo import Budget
from meshstaple.model.tbt import ThrowBounceTangle, mesh_pair, tbt_pair
from meshstaple.particle import backbone, staple
from scipy.spatial.transform import Rotation

Z = 3.0


def _box(lo, hi):
    """12 outward triangles of an axis-aligned box."""
    import trimesh

    return np.asarray(trimesh.creation.box(bounds=[lo, hi]).triangles)


def _toi(tris1, tris2, rot, t, u, floor=-math.inf):
    t1 = km.build_tree(tris1)
    t2 = km.build_tree(tris2)
    return km.first_meeting(t1, t2, matrix9(rot), *t, *u, floor, 0.0, math.inf, 1e-12, np.zeros((0, 2, 3)), 0.0,
                            np.zeros((0, 0)))


def test_triangle_pair_interval_known_answers():
    # a unit triangle in z = 0 and a needle-thin triangle above it, falling straight down
    a = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0)
    b = (0.2, 0.2, 1.0, 0.2 + 1e-9, 0.2, 1.0, 0.2, 0.2, 3.0)
    lo, hi, piece = km.triangle_pair_interval(a, b, 0.0, 0.0, -1.0, 0.0)
    assert lo == pytest.approx(1.0, abs=1e-12) and hi == pytest.approx(3.0, abs=1e-12)
    assert piece in (3, 4, 5)  # a's face against a vertex of b
    # sliding sideways past: the thin triangle never meets a
    lo, hi, piece = km.triangle_pair_interval(a, b, 1.0, 0.0, 0.0, 0.0)
    assert lo > hi and piece == -1


def test_thin_plate_edge_on_is_not_missed():
    """A plate 1e-6 thick thrown edge-on: the exact intervals find it; stepping by the size would not."""
    plate = _box([-1e-6 / 2, -1.0, -1.0], [1e-6 / 2, 1.0, 1.0])
    needle = _box([-1.0, -1e-6, -1e-6], [1.0, 1e-6, 1e-6])
    # the needle, along x, starts at x = 3 and moves along -x: contact when its tip x = -1 + 3 - s = 5e-7
    s, f, piece, g = _toi(plate, needle, np.eye(3), (3.0, 0.3, -0.2), (-1.0, 0.0, 0.0))
    assert f >= 0 and s == pytest.approx(2.0 - 5e-7, abs=1e-12)
    # moving along y the needle passes the plate's face region: contact at the plate's face y extent
    s, f, piece, g = _toi(plate, needle, np.eye(3), (0.0, 3.0, 0.0), (0.0, -1.0, 0.0))
    assert f >= 0 and s == pytest.approx(3.0 - 1.0 - 1e-6, abs=1e-12)
    # and a throw that passes 2e-6 beside the plate's edge misses
    s, f, piece, g = _toi(plate, needle, np.eye(3), (3.0, 0.0, 1.0 + 3e-6), (-1.0, 0.0, 0.0))
    assert f < 0


@pytest.mark.parametrize("section", ["round", "square"])
def test_first_contact_agrees_with_fcl_conservative_advancement(section):
    """The exact mesh intervals against the engine's fcl conservative advancement (tolerance 1e-7 of the size)."""
    p = staple(angle=60, diameter=0.1, section=section)
    pair = mesh_pair(p, segments=12)
    rng = np.random.default_rng(5)
    k = 150
    rot = Rotation.random(k, random_state=rng).as_matrix()
    x = rng.normal(size=(k, 3))
    x = 0.9 * x / np.linalg.norm(x, axis=1)[:, None]
    u = -x / np.linalg.norm(x, axis=1)[:, None] + 0.35 * rng.normal(size=(k, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    ref = MeshBackend(segments=12).time_of_impact(p, p, rot, x, u)
    got = np.array([km.mesh_contact(pair.engine, pair, matrix9(rot[i]), *x[i], *u[i], -math.inf, False)[0]
                    for i in range(k)])
    hit = np.isfinite(ref.distance)
    assert (np.isfinite(got) == hit).all()
    assert hit.sum() > 40
    # conservative advancement stops short of the contact (gap < 1e-7 of the size, divided by the cosine of
    # the approach): never past the exact contact, and close to it
    gap = got[hit] - ref.distance[hit]
    size = p.bounding_radius
    assert gap.min() > -1e-12 * size
    assert np.median(gap) < 1e-7 * size and gap.max() < 1e-5 * size


def test_mesh_placement_overlap_agrees_with_fcl():
    p = staple(angle=60, diameter=0.1, section="square")
    pair = mesh_pair(p, segments=8)
    rng = np.random.default_rng(2)
    k = 400
    rot = Rotation.random(k, random_state=rng).as_matrix()
    x = rng.uniform(-0.6, 0.6, size=(k, 3))
    ref = MeshBackend(segments=8).overlap(p, p, rot, x, with_distance=False).overlap
    got = np.array([km.mesh_overlaps(pair.engine, pair, matrix9(rot[i]), *x[i]) for i in range(k)])
    assert 50 < ref.sum() < k - 50
    assert (got == ref).all()


# -- the solid crossing test (model.crossing: surface), same meaning on both engines --------------


def _ring_and_needle(d=0.1):
    ring = backbone(nodes=[[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], edges=[[0, 1], [1, 2], [2, 3], [3, 0]],
                    nets=[[0, 1, 2, 3]], diameter=d)
    needle = backbone(nodes=[[0, 0, -2], [0, 0, 2]], edges=[[0, 1]], nets=[], diameter=d)
    return ring, needle


def _forward(ring, needle, x, rot=np.eye(3), crossing="surface", engine="capsule"):
    t = np.asarray(x, dtype=float) - rot @ needle.centroid + ring.centroid
    if engine == "capsule":
        return bool(net_crossings(ring, needle, rot, t, crossing=crossing).forward[0])
    return bool(MeshBackend(segments=16).net_crossings(ring, needle, rot, t, crossing=crossing).forward[0])


@pytest.mark.parametrize("engine", ["capsule", "mesh"])
def test_surface_crossing_known_answers(engine):
    ring, needle = _ring_and_needle(0.1)
    along_x = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
    # a needle through the ring's net: both rules
    assert _forward(ring, needle, [0.3, 0.2, 0.0], engine=engine)
    assert _forward(ring, needle, [0.3, 0.2, 0.0], crossing="centreline", engine=engine)
    # a wire whose surface touches the net's edge from outside (axis 0.04 beyond it, radius 0.05)
    assert _forward(ring, needle, [1.04, 0.0, 0.0], engine=engine)
    assert not _forward(ring, needle, [1.04, 0.0, 0.0], crossing="centreline", engine=engine)
    # ... and one 0.06 beyond it does not
    assert not _forward(ring, needle, [1.06, 0.0, 0.0], engine=engine)
    # a wire lying in the net's plane, inside the ring: the solid meets the net, the centreline never crosses
    assert _forward(ring, needle, [0.0, 0.0, 0.0], rot=along_x, engine=engine) is True
    assert not _forward(ring, needle, [0.0, 0.0, 0.0], rot=along_x, crossing="centreline", engine=engine)
    # ... and one lying 0.06 above the plane does not touch it
    assert not _forward(ring, needle, [0.0, 0.0, 0.06], rot=along_x, engine=engine)


# -- the model on meshes ------------------------------------------------------------------


def test_backend_choice():
    round_ = staple(angle=60)
    square = staple(angle=60, section="square")
    assert tbt_pair(round_).engine.__class__.__name__ == "Capsules"
    assert tbt_pair(square).engine.__class__.__name__ == "Meshes"
    assert tbt_pair(round_, backend="mesh", segments=8).engine.__class__.__name__ == "Meshes"
    with pytest.raises(InputError, match="sampling.backend"):
        tbt_pair(square, backend="capsule")
    with pytest.raises(InputError, match="model.trap"):
        ThrowBounceTangle(trap="corner", crossing="surface").pair(square)


def test_round_mesh_converges_to_capsules_on_common_random_numbers():
    """p_v ... p_t of a round staple on meshes of 16 sides against the exact capsules, same placements.

    The meshes are inscribed, so every difference is of order r (1 - cos(pi/16)): within 3 standard
    errors of the two estimates; the table at 16/32/64 (paired errors, 1/n^2) is benchmarks/tbt.py's.
    """
    p = staple(angle=60, diameter=0.1)
    budget = Budget(samples=4096, chunk=4096)
    cap = ThrowBounceTangle().run(p, 0.45, seed=9, budget=budget).probabilities
    mesh = ThrowBounceTangle(backend="mesh", segments=16).run(p, 0.45, seed=9, budget=budget).probabilities
    for name in ("p_v", "p_e", "p_et", "p_t"):
        a, b = cap[name], mesh[name]
        assert abs(a.value - b.value) < Z * math.hypot(a.stderr, b.stderr), name


def _first_contacts(pair, frame, contact, rot, x, u):
    """(k,) distances and (k, 6) contact frames of a kernel pair along the throws.

    A frame is the contact point on particle 1 and the unit normal from 1 to 2; inf and NaN on a miss.
    """
    out = np.full(len(rot), np.inf)
    frames = np.full((len(rot), 6), np.nan)
    for i in range(len(rot)):
        r = matrix9(rot[i])
        s, a, b = contact(pair.engine, pair, r, *x[i], *u[i], -math.inf, False)
        if np.isfinite(s) and a >= 0:
            out[i] = s
            frames[i] = frame(pair.engine, pair, r, *x[i], *u[i], s, a, b)
    return out, frames


def test_square_lies_between_the_inscribed_and_circumscribed_rounds():
    """Round d inside the square of side d inside the round d sqrt 2, wherever the contact is along the sections.

    Both orders, throw by throw: the inner solid is met no earlier, the outer no later. Near a free end
    (the round's cap sticks out of the square's flat end) and a mitred joint (its corner sticks out of the
    d sqrt 2 capsule) the sections do not nest, so contacts that near a node are left out.
    """
    from meshstaple._kernels import capsules as kc
    from meshstaple.model.tbt import capsule_pair

    d = 0.1
    kw = dict(angle=60, leg=0.5)
    square = staple(diameter=d, section="square", **kw)
    inner = capsule_pair(staple(diameter=d, **kw))
    outer = capsule_pair(staple(diameter=d * math.sqrt(2), **kw))
    sq = mesh_pair(square, segments=8)
    rng = np.random.default_rng(8)
    k = 300
    rot = Rotation.random(k, random_state=rng).as_matrix()
    x = rng.normal(size=(k, 3))
    x = 0.6 * x / np.linalg.norm(x, axis=1)[:, None]
    u = -x / 0.6 + 0.3 * rng.normal(size=(k, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    s_in, f_in = _first_contacts(inner, kc.capsule_contact_frame, kc.capsule_contact, rot, x, u)
    s_sq, f_sq = _first_contacts(sq, km.mesh_contact_frame, km.mesh_contact, rot, x, u)
    s_out = _first_contacts(outer, kc.capsule_contact_frame, kc.capsule_contact, rot, x, u)[0]
    p_in, p_sq = f_in[:, :3], f_sq[:, :3]
    nodes = square.body_nodes
    # a mitre's corner moves along its edges by up to (d / sqrt 2) / tan(alpha / 2) from the node
    mitre = d / math.sqrt(2) / math.tan(math.radians(60) / 2) + d

    def along_sections(p, s, clear):
        """Contact points at least ``clear`` from every node, on both particles."""
        q = np.einsum("kji,kj->ki", rot, p - x - s[:, None] * u)  # in particle 2's body frame
        far1 = np.linalg.norm(p[:, None, :] - nodes, axis=2).min(axis=1) > clear
        far2 = np.linalg.norm(q[:, None, :] - nodes, axis=2).min(axis=1) > clear
        return far1 & far2

    tol = 1e-9
    # the inner round is met no earlier than the square, where the inner round's contact is along the sections
    ok = np.isfinite(s_in) & along_sections(np.nan_to_num(p_in), np.where(np.isfinite(s_in), s_in, 0.0), d)
    assert ok.sum() > 30
    assert (s_sq[ok] <= s_in[ok] + tol).all()
    # the outer round is met no later than the square, where the square's contact is along the sections
    ok = np.isfinite(s_sq) & along_sections(np.nan_to_num(p_sq), np.where(np.isfinite(s_sq), s_sq, 0.0),
                                            mitre)
    assert ok.sum() > 30
    assert (s_out[ok] <= s_sq[ok] + tol).all()
    # and strictly somewhere: the three solids differ
    assert (s_out < s_sq - 1e-3).any() and (s_sq < s_in - 1e-3).any()


def _ring_phase(pair, n, r, end):
    """The polar angle of a vertex of the n-gon end ring (z = end) of a rod along z (all n are checked)."""
    v = pair.engine.tree.tris.reshape(-1, 3)
    ring = v[(np.abs(v[:, 2] - end) < 1e-9) & (np.abs(np.hypot(v[:, 0], v[:, 1]) - r) < 1e-6 * r)]
    turn = 2 * math.pi / n
    phases = np.mod(np.arctan2(ring[:, 1], ring[:, 0]) - np.arctan2(ring[0, 1], ring[0, 0]) + 0.5 * turn, turn)
    assert len(ring) >= n and np.ptp(phases) < 1e-6  # a regular n-gon
    return float(np.arctan2(ring[0, 1], ring[0, 0]))


def _crossed_rod_deficit(n, psi1, psi2, d=0.1, gap=1.0):
    """First contact on meshes of n sides minus on capsules of two crossed rods, at the middle of both.

    Rod 1 lies along z; rod 2, across it along e_z x e, starts at ``gap`` along e = (cos psi1, sin psi1, 0)
    and is thrown along -e. ``psi2`` is the polar angle, in rod 2's body frame, of the direction of its
    section that faces rod 1.
    """
    from meshstaple._kernels import capsules as kc
    from meshstaple.model.tbt import capsule_pair

    rod = backbone(nodes=[[0, 0, -1], [0, 0, 1]], edges=[[0, 1]], nets=[], diameter=d)
    e = np.array([math.cos(psi1), math.sin(psi1), 0.0])
    axis = np.cross([0.0, 0.0, 1.0], e)
    f = np.array([math.cos(psi2), math.sin(psi2), 0.0])
    g = np.cross([0.0, 0.0, 1.0], f)
    rot = np.column_stack([-e, [0.0, 0.0, 1.0], axis]) @ np.stack([f, g, [0.0, 0.0, 1.0]])  # f -> -e, z -> axis
    args = (rot[None], gap * e[None], -e[None])
    s_mesh = _first_contacts(mesh_pair(rod, segments=n), km.mesh_contact_frame, km.mesh_contact, *args)[0][0]
    s_cap = _first_contacts(capsule_pair(rod), kc.capsule_contact_frame, kc.capsule_contact, *args)[0][0]
    assert s_cap == pytest.approx(gap - d, abs=1e-12)
    return s_mesh - s_cap, mesh_pair(rod, segments=n)


def test_first_contact_deficit_of_inscribed_polygons_falls_as_one_over_n_squared():
    """Crossed rods meet where their sections' supports along the throw meet: the deficit is exact.

    A regular n-gon inscribed in the circle of radius r reaches r cos(phi) along a direction phi from its
    nearest vertex, so two crossed prisms meet (r - r cos phi1) + (r - r cos phi2) later than the
    cylinders: 0 vertex to vertex, 2 r (1 - cos(pi/n)) face to face. Between n = 8 and 16 the face-to-face
    ratio is (1 - cos(pi/8)) / (1 - cos(pi/16)) = 4 cos^2(pi/32) = 3.9616, inside [4 cos^2(pi/4n), 4]. The
    mesh vertices lie on the exact surface to manifold3d's ~1e-8 of the size: the bound is 1e-7 here.
    """
    r = 0.05
    face = {}
    for n in (8, 16):
        _, pair = _crossed_rod_deficit(n, 0.0, 0.0)
        phase = _ring_phase(pair, n, r, 1.0)
        vertex, _ = _crossed_rod_deficit(n, phase, phase)
        face[n], _ = _crossed_rod_deficit(n, phase + math.pi / n, phase + math.pi / n)
        assert abs(vertex) < 1e-7
        assert face[n] == pytest.approx(2 * r * (1 - math.cos(math.pi / n)), abs=1e-7)
        # and between: a quarter-face turn of rod 1, rod 2 face to face
        mixed, _ = _crossed_rod_deficit(n, phase + 0.5 * math.pi / n, phase + math.pi / n)
        assert mixed == pytest.approx(r * (1 - math.cos(0.5 * math.pi / n)) + r * (1 - math.cos(math.pi / n)),
                                      abs=1e-7)
    ratio = face[8] / face[16]
    assert ratio == pytest.approx(4 * math.cos(math.pi / 32) ** 2, abs=1e-4)
    assert 4 * math.cos(math.pi / 32) ** 2 - 1e-4 <= ratio <= 4


def test_wire_normals_of_a_round_mesh_fall_as_one_over_n_squared_and_facets_as_one_over_n():
    """The contact normal of a round staple's mesh against the capsules', throw by throw (300 fixed throws).

    A facet's normal is up to pi/n off the round wire's (and an edge pair's cross product is arbitrary
    where the wires run nearly parallel), so with ``mesh_normals: facets`` the mean angle halves from
    n = 12 to 24 (first order: ratio 2; measured 2.04). With ``wire`` the normal is the capsule frame of
    the touching triangles' backbone segments at the mesh's contact, off only through the contact's
    O(1/n^2) delay: ratio 4 at second order (measured 4.15). The bounds are 2.6 and 3.2, between the
    two orders; and at n = 24 the wire's mean angle is below a tenth of the facets' (measured 0.064).
    """
    from meshstaple._kernels import capsules as kc
    from meshstaple.model.tbt import capsule_pair

    d = 0.067
    p = staple(angle=60, leg=0.5, diameter=d)
    rng = np.random.default_rng(5)
    rot = Rotation.random(300, random_state=rng).as_matrix()
    x = rng.normal(size=(300, 3))
    x *= (1.2 / np.linalg.norm(x, axis=1))[:, None]
    u = -x / 1.2 + 0.3 * rng.normal(size=(300, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    s_cap, f_cap = _first_contacts(capsule_pair(p), kc.capsule_contact_frame, kc.capsule_contact, rot, x, u)
    n_cap = f_cap[:, 3:]
    mean = {}
    for n in (12, 24):
        wire = mesh_pair(p, segments=n, normals="wire")
        facets = wire._replace(engine=wire.engine._replace(wire_normals=False))  # the same mesh and trees
        for name, pair in (("wire", wire), ("facets", facets)):
            s, f = _first_contacts(pair, km.mesh_contact_frame, km.mesh_contact, rot, x, u)
            m = f[:, 3:]
            both = np.isfinite(s) & np.isfinite(s_cap)
            both[both] = np.abs(s[both] - s_cap[both]) < 0.5 * d  # the same contact, not another part
            assert both.sum() > 150
            mean[name, n] = np.degrees(np.arccos(np.clip((m[both] * n_cap[both]).sum(1), -1.0, 1.0))).mean()
    assert mean["facets", 12] / mean["facets", 24] < 2.6
    assert mean["wire", 12] / mean["wire", 24] > 3.2
    assert mean["wire", 24] < 0.1 * mean["facets", 24]


@pytest.mark.parametrize("section", ["round", "square"])
def test_exported_design_reloaded_as_a_surface_gives_the_same_answers(section, tmp_path):
    """examples/stl_roundtrip.py at a small budget: every estimate within 3 standard errors."""
    import runpy
    from pathlib import Path

    example = runpy.run_path(str(Path(__file__).parents[1] / "examples" / "stl_roundtrip.py"))
    res = example["roundtrip"](section, tmp_path, samples=4096, segments=8)
    for name in ("v_ex", "p_v", "p_e", "p_t", "phi_t"):
        a, b = res["generated"][name], res["imported"][name]
        assert abs(a.value - b.value) <= Z * math.hypot(a.stderr, b.stderr), (name, a, b)
    assert res["imported"]["p_e"].value > 0


def test_bad_nets_of_a_surface_exit_2_naming_the_net(tmp_path):
    from meshstaple.mesh import export_particle
    from meshstaple.mesh.load import load_mesh_particle

    design = staple(angle=60, diameter=0.1)
    path = tmp_path / "s.stl"
    report = export_particle(design, path, segments=8)
    nets = [report.file_points(net).tolist() for net in design.nets]
    with pytest.raises(InputError, match=r"particle\.nets\[1\].*at least 3"):
        load_mesh_particle(path, nets=[nets[0], nets[0][:2]])
    with pytest.raises(InputError, match=r"particle\.nets\[0\].*outside"):
        load_mesh_particle(path, nets=[[[0, 0, 0], [50, 0, 0], [0, 1, 0]]])
    # a staple's nets start on its centreline, inside its own solid: reported, and kept
    with pytest.warns(UserWarning, match=r"particle\.nets\[0\] pass"):
        surface = load_mesh_particle(path, nets=nets)
    assert len(surface.nets) == 1


# -- progress of the mesh pair's build ------------------------------------------------------


def _build_output(monkeypatch, seconds_per_report):
    """What the CLI's progress bar prints while a mesh pair is built, on a clock that advances per report."""
    import io

    import tqdm.std

    from meshstaple.cli.common import progress_bar

    clock = [0.0]
    monkeypatch.setattr(tqdm.std, "time", lambda: clock[0])
    out = io.StringIO()
    bar = progress_bar("design", file=out, disable=False)  # the default delay (2 s), on a stream
    seen = []

    def report(done, total):
        clock[0] += seconds_per_report
        seen.append((done, total))
        bar("mesh pair", done, math.nan, total)

    pair = mesh_pair(staple(angle=60, diameter=0.1), segments=8, progress=report)  # a new particle: not cached
    bar.close()
    return out.getvalue(), seen, pair


def test_a_long_mesh_pair_build_shows_progress_with_an_eta(monkeypatch):
    text, seen, pair = _build_output(monkeypatch, 0.5)
    total = len(pair.engine.tree.tris) + len(pair.engine.net_tree.tris)
    assert seen[-1] == (total, total) and len(seen) > 20
    done = [d for d, t in seen if t == total]
    assert done == sorted(done)
    assert "design mesh pair" in text and "triangles" in text
    assert re.search(r"\d\d:\d\d<\d\d:\d\d", text)  # elapsed < remaining: the ETA


def test_a_short_mesh_pair_build_prints_nothing(monkeypatch):
    text, seen, _ = _build_output(monkeypatch, 1e-3)
    assert len(seen) > 20 and text == ""


def test_the_pipeline_reports_the_mesh_pair_build_before_the_tbt_stage():
    from meshstaple.config import Config, ModelSpec, SamplingSpec
    from meshstaple.model.pipeline import run_particle

    calls = []
    cfg = Config(model=ModelSpec(outputs=("p_v",)), sampling=SamplingSpec(samples=1024, seed=1, segments=8))
    run_particle(staple(angle=60, diameter=0.1, section="square"), cfg,
                 progress=lambda stage, *a: calls.append((stage, a)))
    stages = [s for s, _ in calls]
    assert "mesh pair" in stages and stages.index("mesh pair") < stages.index("tbt")
    last = [a for s, a in calls if s == "mesh pair"][-1]
    assert last[0] == last[2] > 0  # (done, rse, total): every triangle placed
