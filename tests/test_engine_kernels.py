"""Compiled primitives and the fused kernels other stages call directly."""

import math
from fractions import Fraction

import numba as nb
import numpy as np
import pytest

from meshstaple._kernels import geometry as g
from meshstaple._kernels import overlap as ov
from meshstaple._kernels import rotations as rt
from meshstaple._kernels import sampling, toi
from meshstaple.particle import staple, zshape

# -- references: the package's per-pose primitives, looped over poses given explicitly ---------------


@nb.njit
def quats_to_matrices(quats):
    """(k, 4) quaternions (w, x, y, z) -> (k, 3, 3) rotation matrices."""
    out = np.empty((quats.shape[0], 3, 3))
    for i in range(quats.shape[0]):
        rt.store_matrix(rt.quat_to_matrix(quats[i, 0], quats[i, 1], quats[i, 2], quats[i, 3]), out[i])
    return out


@nb.njit
def capsule_overlaps(segs1, segs2, rho, reach, rotations, translations):
    """(k,) bool: overlap for poses given as matrices (k, 3, 3) and translations (k, 3)."""
    out = np.empty(rotations.shape[0], dtype=np.bool_)
    sph1 = ov.segment_spheres(segs1)
    sph2 = ov.segment_spheres(segs2)
    for p in range(rotations.shape[0]):
        t = translations[p]
        out[p] = ov.chains_overlap(segs1, sph1, segs2, sph2, ov.matrix9(rotations[p]), t[0], t[1], t[2], rho, reach)
    return out


@nb.njit
def capsule_min_distance(segs1, segs2, rot, t):
    """Centreline distance between chain 1 and chain 2 posed by (rot (3, 3), t (3,)) [length]."""
    return math.sqrt(ov.chain_min_dist2(segs1, segs2, ov.matrix9(rot), t[0], t[1], t[2], -1.0)[0])


@nb.njit
def capsule_impacts_fan(segs1, segs2, rho, reach, rotation, translation, directions):
    """(k,) times of impact of one pose (rotation (3, 3), translation (3,)) along k unit directions."""
    sph1, sph2, tau2 = toi.impact_setup(segs1, segs2, rho)
    r = ov.matrix9(rotation)
    t = translation
    dist = np.empty(directions.shape[0])
    for p in range(directions.shape[0]):
        u = directions[p]
        dist[p] = toi.chain_impact(segs1, sph1, segs2, sph2, tau2, r, t[0], t[1], t[2], u[0], u[1], u[2], rho,
                                   reach)[0]
    return dist


def _exact_orient(a, b, c, d):
    m = [[Fraction(x) - Fraction(y) for x, y in zip(row, d)] for row in (a, b, c)]
    det = (m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
           + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]))
    return (det > 0) - (det < 0)


def test_orient3d_is_exact_near_degeneracy():
    rng = np.random.default_rng(8)
    wrong_float = 0
    for k in range(3000):
        a, b, c = rng.normal(size=(3, 3)) * 10 ** rng.uniform(-6, 6)
        w = rng.random(2)
        d = a + w[0] * (b - a) + w[1] * (c - a)  # on the plane up to rounding
        if k % 3 == 0:
            d = np.nextafter(d, d + 1)
        if k % 5 == 0:
            d = a.copy()  # a repeated point: exactly zero
        args = (*a, *b, *c, *d)
        det, sign = g.orient3d(*args)
        expect = _exact_orient(a, b, c, d)
        assert sign == expect
        wrong_float += ((det > 0) - (det < 0)) != expect
    assert wrong_float > 100  # the plain float determinant really is wrong here


def test_segment_crosses_triangle_cases():
    tri = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0)
    cases = [
        ((0.2, 0.2, -1.0), (0.2, 0.2, 1.0), True),  # interior
        ((0.5, 0.0, -1.0), (0.5, 0.0, 1.0), True),  # through an edge (closed triangle)
        ((0.0, 0.0, -1.0), (0.0, 0.0, 1.0), True),  # through a vertex
        ((0.6, 0.6, -1.0), (0.6, 0.6, 1.0), False),  # beside
        ((0.2, 0.2, 0.0), (0.2, 0.2, 1.0), False),  # end point on the triangle
        ((-1.0, 0.2, 0.0), (2.0, 0.2, 0.0), False),  # in the plane, across
        ((0.2, 0.2, 0.5), (0.2, 0.2, 1.0), False),  # above
        ((0.2, 0.2, 0.5), (0.2, 0.2, 0.5), False),  # zero length
    ]
    for p, q, expect in cases:
        hit, tau = g.segment_crosses_triangle(*p, *q, *tri)
        assert hit == expect, (p, q)
        if hit:
            assert tau == pytest.approx(0.5)
    flat = (0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 2.0, 2.0, 0.0)  # zero area
    assert not g.segment_crosses_triangle(0.5, 0.5, -1.0, 0.5, 0.5, 1.0, *flat)[0]


def test_triangle_distances_against_sampling():
    rng = np.random.default_rng(9)
    bary = rng.dirichlet([1, 1, 1], size=20000)
    for _ in range(40):
        tri = rng.normal(size=(3, 3))
        p = rng.normal(size=3) * 2
        q = rng.normal(size=3) * 2
        pts = bary @ tri
        d_pt = np.sqrt(g.point_triangle_dist2(*p, *tri.ravel()))
        assert d_pt <= np.linalg.norm(pts - p, axis=1).min() + 1e-12
        assert d_pt >= np.linalg.norm(pts - p, axis=1).min() - 0.05
        d_seg = np.sqrt(g.segment_triangle_dist2(*p, *q, *tri.ravel()))
        line = p + np.linspace(0, 1, 400)[:, None] * (q - p)
        sampled = min(np.sqrt(g.point_triangle_dist2(*x, *tri.ravel())) for x in line)
        assert d_seg <= sampled + 1e-12 and d_seg >= sampled - 0.02
    # Foot inside: plane distance; through the triangle: zero.
    unit = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0)
    assert g.point_triangle_dist2(0.2, 0.2, 0.7, *unit) == pytest.approx(0.49)
    assert g.segment_triangle_dist2(0.2, 0.2, -1.0, 0.2, 0.2, 1.0, *unit) == 0.0


def test_ray_primitives_bound_the_sets():
    rng = np.random.default_rng(10)
    for _ in range(300):
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        c = rng.normal(size=3)
        e = rng.normal(size=3)
        r = rng.uniform(0.1, 1.0)
        s = np.linspace(-5, 5, 20001)
        x = s[:, None] * u
        inside = np.linalg.norm(x - c, axis=1) <= r
        lo, hi = g.ray_sphere(*u, *c, r)
        if inside.any():
            assert lo == pytest.approx(s[inside].min(), abs=1e-3) and hi == pytest.approx(s[inside].max(), abs=1e-3)
            assert np.linalg.norm(lo * u - c) == pytest.approx(r)
        else:
            assert lo > hi or hi - lo < 1e-3
        lam = (x - c) @ e / (e @ e)
        perp = np.linalg.norm(x - c - lam[:, None] * e, axis=1)
        inside = (perp <= r) & (lam >= 0) & (lam <= 1)
        lo, hi = g.ray_cylinder(*u, *c, *e, r)
        if inside.any():
            assert lo == pytest.approx(s[inside].min(), abs=1e-3) and hi == pytest.approx(s[inside].max(), abs=1e-3)
        else:
            assert lo > hi or hi - lo < 1e-3


def test_winding_numbers():
    trimesh = pytest.importorskip("trimesh")
    m = trimesh.creation.icosphere(3)
    tris = np.ascontiguousarray(m.vertices[m.faces])
    pts = np.array([[0.0, 0, 0], [0.5, 0.3, 0.1], [1.5, 0, 0], [0.0, 3.0, 0.0]])
    assert np.allclose(ov.winding_numbers(pts, tris), [1, 1, 0, 0], atol=1e-9)


def test_rotations():
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(11)
    q = rng.normal(size=(1000, 4))
    mats = quats_to_matrices(q)
    ref = Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_matrix()  # scipy is scalar-last
    assert np.abs(mats - ref).max() < 1e-14
    assert rt.rotation_errors(mats).max() < 1e-14
    # Haar: E tr R = 0 and E (tr R)^2 = 1; R e_z uniform on the sphere.
    n = 200_000
    rots = rt.uniform_rotations(rng.random((n, 3)))
    tr = np.trace(rots, axis1=1, axis2=2)
    assert abs(tr.mean()) < 5 / np.sqrt(n) and abs((tr ** 2).mean() - 1) < 5 * np.sqrt(2) / np.sqrt(n)
    assert np.abs(rots[:, :, 2].mean(axis=0)).max() < 5 / np.sqrt(3 * n)
    assert abs(np.mean(rots[:, 2, 2] ** 2) - 1 / 3) < 5 * 0.3 / np.sqrt(n)
    pts = np.array([rt.ball_point(*v, 2.0) for v in rng.random((20000, 3))])
    assert np.linalg.norm(pts, axis=1).max() <= 2.0
    assert abs((np.linalg.norm(pts, axis=1) ** 3).mean() / 8 - 0.5) < 5 * 0.29 / np.sqrt(20000)


def test_fused_overlap_kernels_agree():
    p = staple()
    q = zshape(angle=60)
    s1 = np.ascontiguousarray(p.body_segments)
    s2 = np.ascontiguousarray(q.body_segments)
    rho = 0.5 * (p.cross_section.a + q.cross_section.a)
    reach = p.bounding_radius + q.bounding_radius
    key = sampling.chunk_key(3, 0)
    n = 50_000
    u = sampling.uniforms(key, n, 6)
    rots = rt.uniform_rotations(np.ascontiguousarray(u[:, :3]))
    trs = np.array([rt.ball_point(*v, reach) for v in u[:, 3:]])
    by_matrix = capsule_overlaps(s1, s2, rho, reach, rots, trs)
    dist = ov.capsule_distances(s1, s2, rots, trs)
    assert 0.01 < by_matrix.mean() < 0.2
    assert np.array_equal(by_matrix, dist < rho)
    assert np.array_equal(ov.capsule_overlaps_keyed(s1, s2, rho, reach, reach, key, n), by_matrix)
    quats = np.array([rt.uniform_quaternion(*v) for v in u[:, :3]])
    assert np.abs(quats_to_matrices(quats) - rots).max() < 1e-15
    assert capsule_min_distance(s1, s2, rots[7], trs[7]) == dist[7]
    # Time of impact: full, distances only, and one pose with many directions.
    d = rng_dirs(n)
    full = toi.capsule_impacts(s1, s2, rho / 2, rho / 2, reach, rots, 2 * trs, d)[0]
    assert np.array_equal(toi.capsule_impact_distances(s1, s2, rho, reach, rots, 2 * trs, d), full)
    fan = capsule_impacts_fan(s1, s2, rho, reach, rots[0], 2 * trs[0], d)
    one = toi.capsule_impact_distances(s1, s2, rho, reach, np.repeat(rots[:1], n, 0), np.repeat(2 * trs[:1], n, 0), d)
    assert np.array_equal(fan, one) and np.isfinite(fan).any()


def rng_dirs(n):
    d = np.random.default_rng(12).normal(size=(n, 3))
    return d / np.linalg.norm(d, axis=1)[:, None]
