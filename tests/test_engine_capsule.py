"""The exact capsule engine against independent references.

* Overlap and distance: a numpy reference (ternary search of the convex
  point-to-segment distance along one segment) and python-fcl's Capsule
  primitives, on >= 1e4 random and near-contact poses, with parallel,
  collinear and zero-length segments.
* Time of impact: per segment pair, the distance along the ray is convex, so
  its minimum is found by ternary search and the first root by bisection
  before it; the chain's time of impact is the least over pairs.
* Contacts that stepping methods miss: grazing at rho (1 -+ 1e-12), thin
  fast crossings, head-on approaches, touching starts.
* Scale invariance from 1e-6 to 1e6.
"""

import math

import numba as nb
import numpy as np
import pytest

from meshstaple._kernels.geometry import segment_segment_dist2
from meshstaple._kernels.rotations import uniform_rotations
from meshstaple.engine.capsule import CapsuleBackend, capsule_chain
from meshstaple.errors import InputError
from meshstaple.particle import Particle, sphere, staple, star, zshape
from meshstaple.particle.particle import CrossSection

BAND = 1e-9  # mismatches allowed only this close to contact [length, unit-size particles]
ENGINE = CapsuleBackend()


def rod(length=1.0, diameter=0.035):
    return Particle(np.array([[-0.5 * length, 0, 0], [0.5 * length, 0, 0]]), np.array([[0, 1]]),
                    CrossSection.round(diameter), kind="rod")


def dumbbell(diameter=0.035):
    """A backbone with a zero-length edge (two nodes at one place) and a normal edge."""
    nodes = np.array([[0.0, 0, 0], [0.0, 0, 0], [0.7, 0.2, 0.1]])
    return Particle(nodes, np.array([[0, 1], [1, 2]]), CrossSection.round(diameter), kind="dumbbell")


# -- references ------------------------------------------------------------------


def _point_segment(p, a, b):
    e = b - a
    ee = np.einsum("...i,...i->...", e, e)
    t = np.einsum("...i,...i->...", p - a, e) / np.where(ee > 0, ee, 1.0)
    t = np.clip(np.where(ee > 0, t, 0.0), 0.0, 1.0)
    return np.linalg.norm(p - a - t[..., None] * e, axis=-1)


def reference_segment_distance(a0, a1, b0, b1, iterations=90):
    """min over alpha of dist(a0 + alpha (a1 - a0), [b0, b1]): convex in alpha, ternary search."""
    lo = np.zeros(a0.shape[:-1])
    hi = np.ones(a0.shape[:-1])
    f = lambda x: _point_segment(a0 + x[..., None] * (a1 - a0), b0, b1)  # noqa: E731
    for _ in range(iterations):
        m1 = lo + (hi - lo) / 3
        m2 = hi - (hi - lo) / 3
        left = f(m1) <= f(m2)
        hi = np.where(left, m2, hi)
        lo = np.where(left, lo, m1)
    return np.minimum(np.minimum(f(lo), f(np.zeros_like(lo))), f(np.ones_like(lo)))


def reference_chain_distance(segs1, segs2, rot, tr):
    """(k,) centreline distance by the ternary reference, over all segment pairs."""
    posed = np.einsum("kij,mej->kmei", rot, segs2) + tr[:, None, None, :]
    best = np.full(len(rot), np.inf)
    for i in range(len(segs1)):
        for j in range(len(segs2)):
            a0 = np.broadcast_to(segs1[i, 0], (len(rot), 3))
            a1 = np.broadcast_to(segs1[i, 1], (len(rot), 3))
            best = np.minimum(best, reference_segment_distance(a0, a1, posed[:, j, 0], posed[:, j, 1]))
    return best


@nb.njit(cache=True)
def _pair_distance(a, b0, b1, s, u):
    return math.sqrt(segment_segment_dist2(a[0], a[1], b0 + s * u, b1 + s * u))


@nb.njit(cache=True)
def reference_first_contact(segs1, posed2, u, rho, smax):
    """Least over pairs of the first root of D_ij(s) = rho, D_ij convex: ternary, then bisection."""
    best = np.inf
    for i in range(segs1.shape[0]):
        for j in range(posed2.shape[0]):
            a = segs1[i]
            b0 = posed2[j, 0]
            b1 = posed2[j, 1]
            if _pair_distance(a, b0, b1, 0.0, u) <= rho:
                return 0.0
            lo = 0.0
            hi = smax
            for _ in range(200):
                m1 = lo + (hi - lo) / 3
                m2 = hi - (hi - lo) / 3
                if _pair_distance(a, b0, b1, m1, u) <= _pair_distance(a, b0, b1, m2, u):
                    hi = m2
                else:
                    lo = m1
            if _pair_distance(a, b0, b1, lo, u) > rho:
                continue
            left = 0.0
            right = lo
            for _ in range(200):
                mid = 0.5 * (left + right)
                if _pair_distance(a, b0, b1, mid, u) <= rho:
                    right = mid
                else:
                    left = mid
            best = min(best, right)
    return best


def random_poses(rng, k, radius):
    rot = uniform_rotations(rng.random((k, 3)))
    v = rng.normal(size=(k, 3))
    v *= (radius * rng.random(k) ** (1 / 3) / np.linalg.norm(v, axis=1))[:, None]
    return rot, v


def mixed_poses(rng, p, q, n):
    """n random poses in the ball of the bounding radii, then about n near contact."""
    reach = p.bounding_radius + q.bounding_radius
    rot, tr = random_poses(rng, n, reach)
    rot_g, tr_g = near_contact(rng, p, q, *random_poses(rng, n, 2 * reach))
    return np.concatenate([rot, rot_g]), np.concatenate([tr, tr_g])


def near_contact(rng, p1, p2, rot, tr):
    """Shift each pose along the normal of its closest pair to surface distance +-10^U(-13, -3)."""
    res = ENGINE.time_of_impact(p1, p2, rot, tr, -tr / np.linalg.norm(tr, axis=1)[:, None])
    hit = res.hit & (res.distance > 0)
    tr = tr[hit] + res.distance[hit, None] * (-tr[hit] / np.linalg.norm(tr[hit], axis=1)[:, None])
    rot = rot[hit]
    delta = rng.choice([-1.0, 1.0], len(tr)) * 10 ** rng.uniform(-13, -3, len(tr))
    return rot, tr + delta[:, None] * res.normal[hit]


def designs():
    return {
        "staple": staple(),
        "zshape-twist": zshape(angle=60, twist=90),
        "star": star(),
        "rod": rod(),
        "sphere": sphere(0.2),
        "dumbbell": dumbbell(),
    }


# -- overlap -----------------------------------------------------------------------


@pytest.mark.parametrize("name", ["staple", "zshape-twist", "rod", "dumbbell"])
def test_overlap_matches_reference_random_and_grazing(name):
    rng = np.random.default_rng(1)
    p = designs()[name]
    other = staple(angle=70)
    rot, tr = mixed_poses(rng, p, other, 6000)
    s1, r1 = capsule_chain(p)
    s2, r2 = capsule_chain(other)
    ref = reference_chain_distance(s1, s2, rot, tr) - r1 - r2
    res = ENGINE.overlap(p, other, rot, tr)
    assert len(rot) >= 10_000
    assert np.abs(res.distance - ref).max() < 1e-12
    outside = np.abs(ref) > BAND
    assert np.array_equal(res.overlap[outside], ref[outside] < 0)
    assert np.count_nonzero(np.abs(ref) < 1e-6) > 1000  # the near-contact poses are really there


def test_overlap_parallel_collinear_zero_length():
    """Exact rotations (0, +-1 entries) keep parallel and collinear segments exactly so."""
    p = rod()
    rho = p.cross_section.a
    flips = [np.eye(3), np.diag([-1.0, -1.0, 1.0]), np.diag([-1.0, 1.0, -1.0])]
    rng = np.random.default_rng(2)
    poses = []
    for k in range(3000):
        rot = flips[k % 3]
        kind = k % 4
        if kind == 0:  # side by side, grazing
            t = [rng.uniform(-1.2, 1.2), rho * (1 + rng.choice([-1, 1]) * 10 ** rng.uniform(-8, -2)), 0.0]
        elif kind == 1:  # collinear, end to end
            t = [1.0 + rho * (1 + rng.choice([-1, 1]) * 10 ** rng.uniform(-8, -2)), 0.0, 0.0]
        elif kind == 2:  # collinear, overlapping
            t = [rng.uniform(-0.99, 0.99), 0.0, 0.0]
        else:  # parallel, skew offset
            t = [rng.uniform(-1.5, 1.5), rng.uniform(-2, 2) * rho, rng.uniform(-2, 2) * rho]
        poses.append((rot, t))
    rot = np.array([q[0] for q in poses])
    tr = np.array([q[1] for q in poses], dtype=float)
    s, r = capsule_chain(p)
    ref = reference_chain_distance(s, s, rot, tr) - 2 * r
    res = ENGINE.overlap(p, p, rot, tr)
    assert np.abs(res.distance - ref).max() < 1e-14
    outside = np.abs(ref) > BAND
    assert np.array_equal(res.overlap[outside], ref[outside] < 0)
    # Zero-length segments: balls.
    b = sphere(0.2)
    t = np.array([[0.2 * (1 + 1e-12), 0, 0], [0.2 * (1 - 1e-12), 0, 0], [0.0, 0.0, 0.0]])
    res = ENGINE.overlap(b, b, np.repeat(np.eye(3)[None], 3, axis=0), t)
    assert res.overlap.tolist() == [False, True, True]
    assert np.allclose(res.distance, [2e-13, -2e-13, -0.2], atol=1e-16)


def test_closed_forms():
    r = rod(2.0, 0.1)
    ident = np.eye(3)
    quarter = np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])  # x -> y
    cases = [
        (ident, [0.0, 0.3, 0.0], 0.3),  # parallel
        (quarter, [0.0, 0.0, 0.5], 0.5),  # crossed
        (quarter, [1.5, 0.0, 0.4], math.hypot(0.5, 0.4)),  # skew, end of one to the other
        (ident, [2.5, 0.0, 0.0], 0.5),  # collinear end to end
    ]
    rot = np.array([c[0] for c in cases])
    tr = np.array([c[1] for c in cases])
    res = ENGINE.overlap(r, r, rot, tr)
    assert np.allclose(res.distance, np.array([c[2] for c in cases]) - 0.1, rtol=0, atol=1e-15)


def _fcl_capsules(fcl, segs, r):
    """One fcl object per segment and its body-frame transform (capsule along z, or a ball)."""
    out = []
    for a, b in segs:
        e = b - a
        length = np.linalg.norm(e)
        if length == 0:
            out.append((fcl.CollisionObject(fcl.Sphere(r)), np.eye(3), a))
            continue
        z = e / length
        x = np.cross(z, [1.0, 0, 0] if abs(z[0]) < 0.9 else [0, 1.0, 0])
        x /= np.linalg.norm(x)
        out.append((fcl.CollisionObject(fcl.Capsule(r, length)), np.stack([x, np.cross(z, x), z], axis=1), (a + b) / 2))
    return out


@pytest.mark.parametrize("name", ["staple", "dumbbell"])
def test_overlap_matches_fcl_capsules(name):
    """fcl's capsule distance is exact (the sign decides overlap); fcl.collide uses GJK, ~1e-6."""
    fcl = pytest.importorskip("fcl")
    rng = np.random.default_rng(3)
    p = designs()[name]
    q = staple(angle=50)
    rot, tr = mixed_poses(rng, p, q, 5000)
    s1, r1 = capsule_chain(p)
    s2, r2 = capsule_chain(q)
    caps1 = _fcl_capsules(fcl, s1, r1)
    caps2 = _fcl_capsules(fcl, s2, r2)
    for obj, local, centre in caps1:
        obj.setRotation(local)
        obj.setTranslation(centre)
    dist = np.empty(len(rot))
    collide = np.empty(len(rot), dtype=bool)
    dreq = fcl.DistanceRequest()
    creq = fcl.CollisionRequest()
    for k in range(len(rot)):
        for obj, local, centre in caps2:
            obj.setRotation(rot[k] @ local)
            obj.setTranslation(rot[k] @ centre + tr[k])
        dist[k] = min(fcl.distance(o1, o2, dreq, fcl.DistanceResult()) for o1, _, _ in caps1 for o2, _, _ in caps2)
        collide[k] = any(fcl.collide(o1, o2, creq, fcl.CollisionResult()) for o1, _, _ in caps1 for o2, _, _ in caps2)
    res = ENGINE.overlap(p, q, rot, tr)
    sep = dist > 0
    assert np.abs(res.distance[sep] - dist[sep]).max() < 1e-12
    outside = np.abs(dist) > BAND
    assert np.array_equal(res.overlap[outside], dist[outside] < 0)
    outside = np.abs(res.distance) > 2e-6
    assert np.array_equal(res.overlap[outside], collide[outside])


# -- time of impact --------------------------------------------------------------------


@pytest.mark.parametrize("name", ["staple", "zshape-twist", "star", "dumbbell", "sphere"])
def test_time_of_impact_matches_bisection(name):
    rng = np.random.default_rng(4)
    p = designs()[name]
    q = staple(angle=60, leg=0.7)
    reach = p.bounding_radius + q.bounding_radius
    k = 3000
    rot, tr = random_poses(rng, k, 1.5 * reach)
    toward = -tr / np.linalg.norm(tr, axis=1)[:, None]
    d = toward + 0.6 * rng.normal(size=(k, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    res = ENGINE.time_of_impact(p, q, rot, tr, d)
    s1, r1 = capsule_chain(p)
    s2, r2 = capsule_chain(q)
    posed = np.einsum("kij,mej->kmei", rot, s2) + tr[:, None, None, :]
    ref = np.array([reference_first_contact(s1, posed[i], d[i], r1 + r2, np.linalg.norm(tr[i]) + reach)
                    for i in range(k)])
    assert np.array_equal(np.isfinite(ref), res.hit)
    assert 0.2 < res.hit.mean() < 0.95 and (res.distance == 0).any()
    hit = res.hit
    assert np.abs(res.distance[hit] - ref[hit]).max() <= 1e-9 * reach
    # Contact geometry: at the contact pose the surfaces touch at the point.
    moved = tr[hit] + res.distance[hit, None] * d[hit]
    gap = ENGINE.overlap(p, q, rot[hit], moved).distance
    assert np.abs(gap[res.distance[hit] > 0]).max() < 1e-12
    assert np.allclose(np.linalg.norm(res.normal[hit], axis=1), 1.0)
    assert np.isnan(res.point[~hit]).all() and np.isinf(res.distance[~hit]).all()


def test_missed_contacts_are_caught():
    """Configurations that sampling, Newton or conservative-advancement steps get wrong."""
    r = rod(2.0, 0.02)
    rho = 0.02
    quarter = np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])
    x0 = 5.0
    cases = []
    # Grazing over the rounded end of A: B (along y) at height h passes A's end.
    for h, expect in ((rho * (1 - 1e-12), x0 - 1 - rho * math.sqrt(1 - (1 - 1e-12) ** 2)),
                      (rho * (1 + 1e-12), np.inf), (rho, x0 - 1.0)):
        cases.append((quarter, [x0, 0.0, h], [-1.0, 0, 0], expect))
    # Grazing along the interiors (crossed, perpendicular) at height rho -+ 1e-12.
    cases.append((quarter, [0.3, 5.0, rho * (1 - 1e-12)], [0, -1.0, 0], 5.0 - 1.0 - rho * math.sqrt(2e-12 - 1e-24)))
    cases.append((quarter, [0.3, 5.0, rho * (1 + 1e-12)], [0, -1.0, 0], np.inf))
    # Head on: one conservative-advancement step lands exactly on the contact.
    cases.append((quarter, [0.3, 3.0, 0.0], [0, -1.0, 0], 3.0 - 1.0 - rho))
    # Thin and fast: perpendicular crossing at a steep angle, contact window ~ rho.
    cases.append((quarter, [0.3, 0.0, 4.0], [0, 0, -1.0], 4.0 - rho))
    # Touching start moving away still starts in contact; overlap start.
    cases.append((np.eye(3), [0.0, rho, 0.0], [0, 1.0, 0], 0.0))
    cases.append((np.eye(3), [0.0, 0.5 * rho, 0.0], [0, 1.0, 0], 0.0))
    # Parallel rods sliding along the axis at offset rho -+ 1e-12: caps meet.
    off = rho * (1 - 1e-12)
    cases.append((np.eye(3), [5.0, off, 0.0], [-1.0, 0, 0], 5.0 - 2.0 - math.sqrt(rho * rho - off * off)))
    cases.append((np.eye(3), [5.0, rho * (1 + 1e-12), 0.0], [-1.0, 0, 0], np.inf))
    rot = np.array([c[0] for c in cases])
    tr = np.array([c[1] for c in cases], dtype=float)
    d = np.array([c[2] for c in cases], dtype=float)
    expect = np.array([c[3] for c in cases])
    res = ENGINE.time_of_impact(r, r, rot, tr, d)
    assert np.array_equal(np.isfinite(res.distance), np.isfinite(expect))
    fin = np.isfinite(expect)
    # rho^2 - h^2 cancels to 1e-12 relative in the grazing cases: 1e-10 is rounding there.
    assert np.abs(res.distance[fin] - expect[fin]).max() < 1e-10


def test_ball_time_of_impact_closed_form():
    b = sphere(0.3)
    rng = np.random.default_rng(5)
    k = 2000
    tr = rng.normal(size=(k, 3))
    d = rng.normal(size=(k, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    rot = uniform_rotations(rng.random((k, 3)))
    res = ENGINE.time_of_impact(b, b, rot, tr, d)
    bu = np.einsum("ij,ij->i", tr, d)
    disc = bu * bu - np.einsum("ij,ij->i", tr, tr) + 0.09
    inside = np.linalg.norm(tr, axis=1) <= 0.3
    expect = np.where(disc >= 0, -bu - np.sqrt(np.maximum(disc, 0)), np.inf)
    expect[(expect < 0) & ~inside] = np.inf
    expect[inside] = 0.0
    assert np.array_equal(res.hit, np.isfinite(expect))
    assert np.allclose(res.distance[res.hit], expect[res.hit], rtol=0, atol=1e-12)
    hit = res.hit & ~inside
    contact = tr[hit] + res.distance[hit, None] * d[hit]
    assert np.allclose(res.normal[hit], contact / 0.3, atol=1e-9)
    assert np.allclose(res.point[hit], contact / 2, atol=1e-12)


# -- scale invariance -------------------------------------------------------------------


@pytest.mark.parametrize("scale", [1e-6, 1e6])
def test_scale_invariance(scale):
    rng = np.random.default_rng(6)
    p = staple(angle=60)
    q = zshape(twist=45)
    reach = p.bounding_radius + q.bounding_radius
    rot, tr = random_poses(rng, 4000, 1.5 * reach)
    d = rng.normal(size=(4000, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    base_o = ENGINE.overlap(p, q, rot, tr)
    base_t = ENGINE.time_of_impact(p, q, rot, tr, d)
    base_n = ENGINE.net_crossings(p, q, rot, tr)
    ps, qs = p.scaled(scale), q.scaled(scale)
    o = ENGINE.overlap(ps, qs, rot, tr * scale)
    t = ENGINE.time_of_impact(ps, qs, rot, tr * scale, d)
    n = ENGINE.net_crossings(ps, qs, rot, tr * scale)
    clear = np.abs(base_o.distance) > 1e-12
    assert np.array_equal(o.overlap[clear], base_o.overlap[clear])
    assert np.allclose(o.distance / scale, base_o.distance, rtol=1e-12, atol=1e-14)
    assert np.array_equal(t.hit, base_t.hit)
    assert np.allclose(t.distance[t.hit] / scale, base_t.distance[t.hit], rtol=1e-11, atol=1e-13)
    assert np.allclose(t.normal[t.hit], base_t.normal[t.hit], atol=1e-8)
    assert np.allclose(t.point[t.hit] / scale, base_t.point[t.hit], atol=1e-11)
    assert np.array_equal(n.forward, base_n.forward) and np.array_equal(n.backward, base_n.backward)


def test_capsule_engine_rejects_non_round():
    square = staple(section="square")
    with pytest.raises(InputError):
        ENGINE.overlap(square, staple(), np.eye(3), np.zeros(3))
