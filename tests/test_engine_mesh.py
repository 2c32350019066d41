"""The python-fcl mesh engine against the exact capsule engine and plain fcl.

A round mesh with n sides lies between the capsule chains of radii r_in and
r_out about its backbone, r - r_in ~ r (1 - cos(pi/n)) (the balls' meridian
facets add ~6%). So against the capsule engine overlap may only disagree in
that band, and the time of impact is bracketed by the capsule times of
impact at r_out and r_in. The filters in front of fcl must not change any
answer fcl itself would give.
"""

import numpy as np
import pytest

fcl = pytest.importorskip("fcl")
trimesh = pytest.importorskip("trimesh")

from meshstaple._kernels.rotations import uniform_rotations  # noqa: E402
from meshstaple._kernels.toi import capsule_impact_distances  # noqa: E402
from meshstaple.engine.backend import get_backend  # noqa: E402
from meshstaple.engine.capsule import CapsuleBackend, capsule_chain  # noqa: E402
from meshstaple.engine.fcl import MeshBackend  # noqa: E402
from meshstaple.particle import Particle, staple, zshape  # noqa: E402
from meshstaple.particle.particle import CrossSection  # noqa: E402

CAPSULE = CapsuleBackend()
FACET = 1.1  # the balls' facets: r - r_in <= 1.1 r (1 - cos(pi / n))


def poses(rng, k, radius):
    rot = uniform_rotations(rng.random((k, 3)))
    v = rng.normal(size=(k, 3))
    v *= (radius * rng.random(k) ** (1 / 3) / np.linalg.norm(v, axis=1))[:, None]
    return rot, v


def directions(rng, tr, spread):
    d = -tr / np.linalg.norm(tr, axis=1)[:, None] + spread * rng.normal(size=tr.shape)
    return d / np.linalg.norm(d, axis=1)[:, None]


@pytest.fixture(scope="module")
def engines():
    return {n: MeshBackend(segments=n) for n in (16, 32)}


def _band(p, n):
    return FACET * 0.5 * p.cross_section.a * (1 - np.cos(np.pi / n))


def test_overlap_differs_from_capsules_only_in_the_facet_band(engines):
    rng = np.random.default_rng(20)
    p = staple()
    q = zshape(angle=60, twist=45)
    rot, tr = poses(rng, 40000, p.bounding_radius + q.bounding_radius)
    exact = CAPSULE.overlap(p, q, rot, tr)
    worst = {}
    for n, engine in engines.items():
        for part in (p, q):
            m = engine.prepare(part)
            assert 0.5 * part.cross_section.a - m.r_in <= _band(part, n)
        res = engine.overlap(p, q, rot, tr, with_distance=False)
        wrong = res.overlap != exact.overlap
        band = _band(p, n) + _band(q, n)
        # The mesh is inside the capsules: it can only miss overlaps, and only by the band.
        assert not (res.overlap & ~exact.overlap).any()
        assert (exact.distance[wrong] >= -band).all()
        worst[n] = -exact.distance[wrong].min() if wrong.any() else 0.0
        assert wrong.any()
    assert worst[32] < 0.5 * worst[16]


def test_filters_do_not_change_fcl_answers():
    """Every pose, decided by the pipeline, against plain fcl.collide on the BVHs."""
    engine = MeshBackend(segments=12)
    p = staple(section="square")
    q = staple(angle=50)
    rng = np.random.default_rng(21)
    rot, tr = poses(rng, 6000, 0.6 * (p.bounding_radius + q.bounding_radius))
    res = engine.overlap(p, q, rot, tr, with_distance=False)
    m1, m2 = engine.prepare(p), engine.prepare(q)
    o1 = fcl.CollisionObject(m1.bvh, fcl.Transform())
    o2 = fcl.CollisionObject(m2.bvh, fcl.Transform())
    plain = np.empty(len(rot), bool)
    for k in range(len(rot)):
        o2.setTransform(fcl.Transform(rot[k], tr[k]))
        plain[k] = fcl.collide(o1, o2, fcl.CollisionRequest(), fcl.CollisionResult()) > 0
    assert 0.05 < plain.mean() < 0.5
    assert np.array_equal(res.overlap, plain)
    assert get_backend("auto", p, q, segments=12).name == "mesh"


def test_distance_matches_capsules_within_band(engines):
    rng = np.random.default_rng(22)
    p = staple()
    rot, tr = poses(rng, 300, 2.5 * p.bounding_radius)
    res = engines[32].overlap(p, p, rot, tr)
    exact = CAPSULE.overlap(p, p, rot, tr)
    sep = ~res.overlap
    band = 2 * _band(p, 32)
    diff = res.distance[sep] - exact.distance[sep]
    assert (diff >= -1e-12).all() and (diff <= band).all()
    assert (res.distance[res.overlap] == 0).all()


def test_time_of_impact_is_bracketed_and_converges(engines):
    rng = np.random.default_rng(23)
    p = staple()
    q = staple(angle=60)
    reach = p.bounding_radius + q.bounding_radius
    rot, tr = poses(rng, 1500, 1.6 * reach)
    d = directions(rng, tr, 0.5)
    exact = CAPSULE.time_of_impact(p, q, rot, tr, d)
    s1, _ = capsule_chain(p)
    s2, _ = capsule_chain(q)
    spread = {}
    for n, engine in engines.items():
        m1, m2 = engine.prepare(p), engine.prepare(q)
        res = engine.time_of_impact(p, q, rot, tr, d)
        outer = capsule_impact_distances(s1, s2, m1.r_out + m2.r_out, reach, rot, tr, d)
        inner = capsule_impact_distances(s1, s2, m1.r_in + m2.r_in, reach, rot, tr, d)
        tol = engine.tolerance * (m1.reach + m2.reach)
        assert 0.1 < res.hit.mean() < 0.9 and (res.distance == 0).any()
        assert (res.distance >= outer - 1e-12).all()
        assert (res.distance <= inner + tol).all()
        # Contact: normals agree with the exact ones where the contact is not grazing.
        gap = np.full(len(rot), np.inf)
        both = res.hit & exact.hit
        gap[both] = res.distance[both] - exact.distance[both]
        moving = (gap < 10 * _band(p, n)) & (exact.distance > 0)
        cos = -np.einsum("ij,ij->i", exact.normal[moving], d[moving])
        firm = cos > 0.5
        err = np.abs(res.distance[moving] - exact.distance[moving])[firm]
        assert (err <= 2 * (_band(p, n) + _band(q, n)) / cos[firm] + tol).all()
        dot = np.einsum("ij,ij->i", res.normal[moving], exact.normal[moving])[firm]
        assert np.percentile(dot, 5) > 0.98
        spread[n] = np.percentile(err, 95)
    assert spread[32] < 0.5 * spread[16]


def test_time_of_impact_contact_state(engines):
    """At the reported distance the meshes are within the tolerance, and they touch just after."""
    engine = engines[16]
    rng = np.random.default_rng(24)
    p = staple(section="square")
    rot, tr = poses(rng, 200, 1.6 * 2 * p.bounding_radius)
    d = directions(rng, tr, 0.2)
    res = engine.time_of_impact(p, p, rot, tr, d)
    m = engine.prepare(p)
    o1 = fcl.CollisionObject(m.bvh, fcl.Transform())
    o2 = fcl.CollisionObject(m.bvh, fcl.Transform())
    tol = engine.tolerance * 2 * m.reach
    moving = np.flatnonzero(res.hit & (res.distance > 0))
    assert len(moving) > 20
    for k in moving:
        o2.setTransform(fcl.Transform(rot[k], tr[k] + res.distance[k] * d[k]))
        gap = fcl.distance(o1, o2, fcl.DistanceRequest(), fcl.DistanceResult())
        assert 0 <= gap < tol
        ahead = np.linalg.norm(res.point[k] - (tr[k] + res.distance[k] * d[k]))
        assert ahead <= 2 * m.reach
    missed = np.flatnonzero(~res.hit)
    for k in missed[:50]:
        for s in np.linspace(0, np.linalg.norm(tr[k]) + 2 * m.reach, 60):
            o2.setTransform(fcl.Transform(rot[k], tr[k] + s * d[k]))
            assert fcl.collide(o1, o2, fcl.CollisionRequest(), fcl.CollisionResult()) == 0


def _surface_particle(mesh, nets=()):
    return Particle(np.zeros((0, 3)), np.zeros((0, 2), int), CrossSection.round(1.0), nets=nets, kind="mesh",
                    surface=mesh)


def test_imported_surfaces_and_containment():
    engine = MeshBackend()
    big = _surface_particle(trimesh.creation.icosphere(3, radius=1.0))
    small = _surface_particle(trimesh.creation.icosphere(2, radius=0.2))
    t = np.array([[0.3, 0.2, 0.0], [0.9, 0.0, 0.0], [1.5, 0.0, 0.0], [0.0, 0.0, 0.0]])
    rot = np.repeat(np.eye(3)[None], 4, axis=0)
    res = engine.overlap(big, small, rot, t)
    assert res.overlap.tolist() == [True, True, False, True]  # inside, crossing the surface, apart, centred
    res = engine.overlap(small, big, rot, -t)
    assert res.overlap.tolist() == [True, True, False, True]
    # A meshed capsule (no backbone) against the exact rod capsule.
    cap = _surface_particle(trimesh.creation.capsule(height=1.0, radius=0.05, count=[32, 32]))
    rod = Particle(np.array([[0, 0, -0.5], [0, 0, 0.5]]), np.array([[0, 1]]), CrossSection.round(0.1), kind="rod")
    rng = np.random.default_rng(25)
    rot, tr = poses(rng, 3000, 1.2)
    a = engine.overlap(cap, cap, rot, tr, with_distance=False).overlap
    b = CAPSULE.overlap(rod, rod, rot, tr)
    band = 2 * 0.05 * (1 - np.cos(np.pi / 32)) * FACET
    wrong = a != b.overlap
    assert (b.distance[wrong] >= -band).all() and (b.distance[wrong] <= 1e-12).all()
    d = directions(rng, tr, 0.3)
    ti = engine.time_of_impact(cap, cap, rot[:300], tr[:300], d[:300])
    te = CAPSULE.time_of_impact(rod, rod, rot[:300], tr[:300], d[:300])
    assert (ti.distance >= te.distance - 1e-12).all()


def test_net_crossings_are_the_capsule_ones(engines):
    rng = np.random.default_rng(26)
    p = staple()
    rot, tr = poses(rng, 2000, 1.0)
    a = engines[16].net_crossings(p, p, rot, tr)
    b = CAPSULE.net_crossings(p, p, rot, tr)
    assert np.array_equal(a.forward, b.forward) and np.array_equal(a.backward, b.backward)


def test_scale_invariance_of_the_mesh_engine():
    """An exactly scaled surface gives the same answers to rounding.

    (Meshes rebuilt from a scaled backbone are not exactly scaled copies:
    that is :func:`~meshstaple.mesh.build.build_mesh`'s business.)
    """
    rng = np.random.default_rng(27)
    cap = _surface_particle(trimesh.creation.capsule(height=1.0, radius=0.05, count=[12, 12]))
    rot, tr = poses(rng, 1500, 1.2)
    d = directions(rng, tr, 0.3)
    base = MeshBackend()
    o = base.overlap(cap, cap, rot, tr)
    t = base.time_of_impact(cap, cap, rot, tr, d)
    tol = base.tolerance * 2 * base.prepare(cap).reach
    for scale in (1e-6, 1e6):
        engine = MeshBackend()
        cs = cap.scaled(scale)
        os_ = engine.overlap(cs, cs, rot, tr * scale)
        assert np.array_equal(os_.overlap, o.overlap)
        assert np.allclose(os_.distance / scale, o.distance, rtol=1e-9, atol=1e-13)
        ts = engine.time_of_impact(cs, cs, rot, tr * scale, d)
        assert np.array_equal(ts.hit, t.hit)
        assert np.allclose(ts.distance[t.hit] / scale, t.distance[t.hit], rtol=0, atol=2 * tol)
