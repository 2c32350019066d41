"""Particle model and factories: conventions, exact volumes, frames, poses."""

import math

import numpy as np
import pytest

from meshstaple.errors import InputError
from meshstaple.particle import backbone, barbed_staple, sphere, staple, star, zshape
from meshstaple.particle.volume import analytic_chain_volume, quadrature_volume, round_volume


def capsule_volume(length, r):
    return math.pi * r * r * length + 4.0 / 3.0 * math.pi * r**3


def test_staple_conventions():
    p = staple(crown=1.0, leg=0.5, angle=90, diameter=0.035)
    tip_a, a, b, tip_b = p.nodes
    np.testing.assert_allclose(a, [-0.5, 0, 0])
    np.testing.assert_allclose(b, [0.5, 0, 0])
    np.testing.assert_allclose(tip_a, [-0.5, 0.5, 0], atol=1e-15)
    np.testing.assert_allclose(tip_b, [0.5, 0.5, 0], atol=1e-15)
    assert p.length == pytest.approx(2.0)
    # the reference point is the length-weighted centroid
    np.testing.assert_allclose(p.centroid, [0, 0.125, 0], atol=1e-15)
    assert p.net_area == pytest.approx(0.5)


def test_hook_leans_inward_and_rod_limit():
    p = staple(angle=60)
    assert p.nodes[0, 0] > -0.5 and p.nodes[3, 0] < 0.5
    rod = staple(angle=180, leg=0.5)
    assert np.allclose(rod.nodes[:, 1:], 0) and rod.nodes[:, 0].max() - rod.nodes[:, 0].min() == pytest.approx(2.0)
    assert rod.net_area == pytest.approx(0.0, abs=1e-15)


def test_twist_turns_legs_about_crown():
    p = staple(angle=90, twist=90)
    left = p.nodes[0] - p.nodes[1]
    right = p.nodes[3] - p.nodes[2]
    # +beta/2 and -beta/2 about x: legs at +45 and -45 degrees out of plane
    assert math.degrees(math.atan2(left[2], left[1])) == pytest.approx(45)
    assert math.degrees(math.atan2(right[2], right[1])) == pytest.approx(-45)
    assert np.dot(left, right) == pytest.approx(0.0, abs=1e-12)
    # the net is non-planar: its fan triangles have different normals
    t = p.net_triangles
    n = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    n = n / np.linalg.norm(n, axis=1)[:, None]
    assert np.abs(n @ n[0]).min() < 0.99


def test_crossing_legs_rejected_and_fold_back_valid():
    with pytest.raises(InputError, match="particle.leg"):
        staple(leg=0.6, angle=0)
    folded = staple(leg=0.4, angle=0)
    assert folded.net_area == pytest.approx(0.0, abs=1e-15)


@pytest.mark.parametrize("angle", [30, 60, 90, 120, 150])
@pytest.mark.parametrize("diameter", [0.0001, 0.035, 0.1])
def test_analytic_volume_matches_quadrature(angle, diameter):
    p = staple(angle=angle, diameter=diameter)
    exact = analytic_chain_volume(p.body_segments, diameter / 2)
    assert exact is not None
    quad, err = quadrature_volume(p.body_segments, diameter / 2)
    assert abs(quad - exact) <= 3 * err
    assert abs(quad - exact) / exact < 2e-6


def test_volume_counts_every_overlap():
    r = 0.0175
    # a leg folded back onto the crown adds nothing
    assert staple(angle=0, leg=0.4).volume == pytest.approx(capsule_volume(1.0, r), rel=1e-10)
    # a straight staple is a rod of length l + 2w
    assert staple(angle=180).volume == pytest.approx(capsule_volume(2.0, r), rel=1e-12)
    # a sphere
    assert sphere(1.0).volume == pytest.approx(math.pi / 6, rel=1e-14)
    # duplicated segment
    seg = np.array([[[0, 0, 0], [1, 0, 0]]], float)
    assert round_volume(np.concatenate([seg, seg]), r) == pytest.approx(capsule_volume(1, r), rel=1e-12)
    # thick staple: joints overlap strongly, volume below the naive sum
    thick = staple(diameter=0.3)
    naive = math.pi * 0.15**2 * 2.0 + 4 / 3 * math.pi * 0.15**3
    assert thick.volume < naive


def test_near_fold_volume_converges():
    # theta = 0.5 deg: legs almost on the crown, no closed form; the quadrature
    # is stated to converge to 1e-4 relative (far inside the 8/n^2 mesh band)
    p = staple(angle=0.5, leg=0.4)
    v, err = quadrature_volume(p.body_segments, 0.0175)
    assert err / v < 1e-4
    assert p.volume == v
    assert capsule_volume(1.0, 0.0175) < v < capsule_volume(1.8, 0.0175)


def test_frames_are_orthonormal_and_mitre_consistent():
    for p in (staple(twist=60), zshape(), barbed_staple(), star(5, layout="spatial")):
        f = p.frames
        d = p.segments[:, 1] - p.segments[:, 0]
        d = d / np.linalg.norm(d, axis=1)[:, None]
        np.testing.assert_allclose(np.einsum("mi,mi->m", f[:, 0], d), 0, atol=1e-12)
        np.testing.assert_allclose(np.einsum("mi,mi->m", f[:, 1], d), 0, atol=1e-12)
        np.testing.assert_allclose(np.linalg.norm(f, axis=2), 1, atol=1e-12)


def test_factories_build_nets():
    assert len(zshape().nets) == 2
    assert len(barbed_staple().nets) == 3
    assert len(star(3).nets) == 3
    assert len(star(4, layout="spatial").nets) > 0
    b = backbone([[0, 0, 0], [1, 0, 0], [1, 1, 0]], [[0, 1], [1, 2]], [[0, 1, 2]])
    assert b.net_area == pytest.approx(0.5)


def test_pose_batch():
    p = staple()
    R = np.stack([np.eye(3), np.diag([-1.0, -1.0, 1.0])])
    t = np.array([[0, 0, 0], [1, 2, 3.0]])
    s = p.posed_segments(R, t)
    assert s.shape == (2, 3, 2, 3)
    np.testing.assert_allclose(s[0], p.body_segments)
    np.testing.assert_allclose(s[1], p.body_segments * [-1, -1, 1] + [1, 2, 3])


@pytest.mark.parametrize("scale", [1e-6, 1e-3, 1e3, 1e6])
def test_scale_invariance(scale):
    p = staple(angle=60)
    q = p.scaled(scale)
    assert q.volume == pytest.approx(p.volume * scale**3, rel=1e-12)
    assert q.bounding_radius == pytest.approx(p.bounding_radius * scale, rel=1e-12)
    assert q.net_area == pytest.approx(p.net_area * scale**2, rel=1e-12)


@pytest.mark.parametrize("kwargs", [dict(angle=179.9), dict(leg=1e-3), dict(leg=3.0),
                                    dict(diameter=1e-4), dict(diameter=0.3), dict(twist=360), dict(twist=180)])
def test_extreme_staples_have_finite_geometry(kwargs):
    p = staple(**kwargs)
    assert np.isfinite(p.volume) and p.volume > 0
    assert np.isfinite(p.bounding_radius)


def test_leg_nets_stay_planar_under_twist():
    p = staple(twist=90, catch_net="legs")
    assert len(p.nets) == 2 and all(len(n) == 3 for n in p.nets)
    flat = staple(catch_net="legs")
    # two triangles over the untwisted quadrilateral, each half its area
    assert flat.net_area == pytest.approx(0.5)
    with pytest.raises(InputError, match="particle.catch_net"):
        staple(catch_net="both")


@pytest.mark.parametrize("crown,leg", [(1.0, 0.5), (2.0, 1.5)])
@pytest.mark.parametrize("twist", [10.0, 45.0, 90.0, 150.0, 179.0])
def test_planar_net_known_area_and_planarity(crown, leg, twist):
    # theta = 90: A, B = (-+l/2, 0, 0), tips B + w (0, c, -s) and A + w (0, c, s), c, s = cos, sin(beta/2);
    # the quadrilateral's vector area is (w^2 sin(beta) / 2, 0, l w c), and its projection onto the plane
    # normal to it has exactly that length as area
    p = staple(crown=crown, leg=leg, twist=twist, catch_net="planar")
    b = math.radians(twist)
    area = math.hypot(leg**2 * math.sin(b) / 2, crown * leg * math.cos(b / 2))
    assert p.net_area == pytest.approx(area, rel=1e-12)
    (quad,) = p.nets
    normal = np.array([leg**2 * math.sin(b) / 2, 0.0, crown * leg * math.cos(b / 2)]) / area
    assert np.abs((quad - quad.mean(axis=0)) @ normal).max() <= 1e-15 * crown
    # the projection moves each vertex along the normal only, by the same amount (+ - + -)
    span = staple(crown=crown, leg=leg, twist=twist).nets[0]
    moved = quad - span
    assert np.allclose(np.cross(moved, normal), 0.0, atol=1e-15 * crown)
    assert np.allclose(np.abs(moved @ normal), np.abs(moved @ normal)[0], rtol=1e-12)
    assert len(p.net_triangles) == 4 and p.net_area < staple(crown=crown, leg=leg, twist=twist).net_area


def test_planar_net_is_the_span_when_untwisted_or_already_planar():
    for angle in (30.0, 90.0, 150.0):
        assert np.array_equal(staple(angle=angle, catch_net="planar").nets[0], staple(angle=angle).nets[0])
    # a half turn lays the quadrilateral in the plane of crown and legs: kept as it is
    assert np.array_equal(staple(twist=180, catch_net="planar").nets[0], staple(twist=180).nets[0])
    barbed = barbed_staple(twist=90, catch_net="planar")
    assert barbed.net_area == pytest.approx(staple(twist=90, catch_net="planar").net_area
                                            + sum(0.5 * np.linalg.norm(np.cross(n[1] - n[0], n[2] - n[0]))
                                                  for n in barbed.nets[1:]), rel=1e-12)
