"""Net crossings: hand-built known answers, degenerate cases and a float reference."""

import numpy as np
import pytest

from meshstaple._kernels.rotations import uniform_rotations
from meshstaple.engine.backend import net_crossings
from meshstaple.particle import Particle, barbed_staple, staple, zshape
from meshstaple.particle.particle import CrossSection

# Body x -> world z, body y -> world -y (exact entries).
STAND_UP = np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])
# Body x -> world z.
VERTICAL = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])


def rod(length=1.0):
    return Particle(np.array([[-0.5 * length, 0, 0], [0.5 * length, 0, 0]]), np.array([[0, 1]]),
                    CrossSection.round(0.035), kind="rod")


def test_interlocked_staples():
    """Two standard staples linked like a chain: each crown through the other's net.

    Staple 1's net is z = 0, x in [-1/2, 1/2], y in [-1/8, 3/8] (body frame).
    Staple 2 stands up in the plane x = 0, crown along z at y = 0.225, legs
    toward -y: its crown crosses net 1 at (0, 0.225, 0) and crown 1 crosses
    its net at (0, -0.125, 0).
    """
    p = staple()
    res = net_crossings(p, p, STAND_UP, [0.0, 0.1, 0.0], detail=True)
    assert res.forward.tolist() == [True] and res.backward.tolist() == [True] and res.engaged.tolist() == [True]
    f, b = res.forward_hits, res.backward_hits
    assert len(f) == 1 and len(b) == 1
    assert (f.pose[0], f.segment[0], f.net[0]) == (0, 1, 0)
    assert (b.pose[0], b.segment[0], b.net[0]) == (0, 1, 0)
    assert np.allclose(f.point[0], [0.0, 0.225, 0.0], atol=1e-15)
    assert np.allclose(b.point[0], [0.0, -0.125, 0.0], atol=1e-15)
    # Slid along x within the nets both still cross; slid out along z or y, neither does.
    res = net_crossings(p, p, np.repeat(STAND_UP[None], 3, axis=0),
                        [[0.4, 0.1, 0.0], [0.0, 0.1, 0.6], [0.0, 0.6, 0.0]])
    assert res.forward.tolist() == [True, False, False]
    assert res.backward.tolist() == [True, False, False]


def test_branch_through_one_net_only():
    """A rod through net 0 of a z-shape, clear of net 1; a rod has no nets to cross back."""
    z = zshape()
    tri = z.body_net_triangles[z.net_ids == 0][0]
    centre = tri.mean(axis=0)
    res = net_crossings(z, rod(), VERTICAL, centre, detail=True)
    assert res.forward.tolist() == [True] and res.backward.tolist() == [False]
    assert res.forward_hits.net.tolist() == [0] and len(res.backward_hits) == 0
    assert np.allclose(res.forward_hits.point[0], centre, atol=1e-15)
    # Reverse roles: the rod's segment of particle 1 through the z-shape's net, posed.
    inv = VERTICAL.T
    res = net_crossings(rod(), z, inv, -inv @ centre, detail=True)
    assert res.forward.tolist() == [False] and res.backward.tolist() == [True]
    assert res.backward_hits.net.tolist() == [0]
    assert np.allclose(res.backward_hits.point[0], [0.0, 0.0, 0.0], atol=1e-15)


def test_barbed_nets_are_told_apart():
    b = barbed_staple()
    ids = b.net_ids
    for net in range(len(b.nets)):
        centre = b.body_net_triangles[ids == net].mean(axis=(0, 1))
        # The mean of a net's triangle vertices lies inside a convex planar net.
        res = net_crossings(b, rod(0.01), VERTICAL, centre, detail=True)
        assert sorted(set(res.forward_hits.net.tolist())) == [net]


def test_measure_zero_cases_never_cross():
    p = staple()
    tris = p.body_net_triangles
    z0 = tris[0, 0, 2]
    ident = np.eye(3)
    inside = tris[2].mean(axis=0)
    cases = [
        # A segment lying in the net's plane, across the net.
        (ident, inside + [0.0, 0.0, 0.0]),
        # A vertical rod ending exactly on the plane (end point on the net).
        (VERTICAL, inside + [0.0, 0.0, 0.5]),
        (VERTICAL, inside - [0.0, 0.0, 0.5]),
    ]
    rot = np.array([c[0] for c in cases])
    tr = np.array([c[1] for c in cases])
    res = net_crossings(p, rod(), rot, tr)
    assert not res.forward.any()
    assert z0 == 0.0
    # Control: the same rod through the net does cross.
    assert net_crossings(p, rod(), VERTICAL, inside).forward.tolist() == [True]
    # Degenerate nets: a staple at 180 degrees is a rod with a zero-area net
    # (up to the rounding of sin(pi)), which is dropped before posing.
    flat = staple(angle=180.0)
    assert flat.net_area < 1e-15
    through = flat.body_net_triangles[0].mean(axis=0)
    assert not net_crossings(flat, rod(), VERTICAL, through).forward.any()


def _moller_trumbore(p, q, tri):
    """Float segment-triangle test (independent reference); returns (hit, margin)."""
    d = q - p
    e1 = tri[..., 1, :] - tri[..., 0, :]
    e2 = tri[..., 2, :] - tri[..., 0, :]
    h = np.cross(d, e2)
    a = np.einsum("...i,...i->...", e1, h)
    with np.errstate(divide="ignore", invalid="ignore"):
        f = 1.0 / a
        s = p - tri[..., 0, :]
        u = f * np.einsum("...i,...i->...", s, h)
        qv = np.cross(s, e1)
        v = f * np.einsum("...i,...i->...", d, qv)
        t = f * np.einsum("...i,...i->...", e2, qv)
    margin = np.minimum.reduce([np.abs(u), np.abs(v), np.abs(1 - u - v), np.abs(t), np.abs(1 - t)])
    hit = (u >= 0) & (v >= 0) & (u + v <= 1) & (t >= 0) & (t <= 1)
    return hit, margin


@pytest.mark.parametrize("twist", [0.0, 90.0])
def test_random_poses_match_float_reference(twist):
    rng = np.random.default_rng(7)
    p = staple(angle=60, twist=twist)
    q = zshape(angle=70)
    k = 20000
    rot = uniform_rotations(rng.random((k, 3)))
    tr = rng.uniform(-0.8, 0.8, size=(k, 3))
    res = net_crossings(p, q, rot, tr, detail=True)
    segs2 = np.einsum("kij,mej->kmei", rot, q.body_segments) + tr[:, None, None, :]
    tris2 = np.einsum("kij,tvj->ktvi", rot, q.body_net_triangles) + tr[:, None, None, :]
    fwd = np.zeros(k, bool)
    bwd = np.zeros(k, bool)
    unsure = np.zeros(k, bool)
    for j in range(segs2.shape[1]):
        hit, margin = _moller_trumbore(segs2[:, j, None, 0], segs2[:, j, None, 1], p.body_net_triangles[None])
        fwd |= hit.any(axis=1)
        unsure |= (margin < 1e-9).any(axis=1)
    for i in range(len(p.body_segments)):
        hit, margin = _moller_trumbore(p.body_segments[i, 0], p.body_segments[i, 1], tris2)
        bwd |= hit.any(axis=1)
        unsure |= (margin < 1e-9).any(axis=1)
    assert fwd.mean() > 0.05 and bwd.mean() > 0.05 and (fwd & bwd).any()
    assert np.array_equal(res.forward[~unsure], fwd[~unsure])
    assert np.array_equal(res.backward[~unsure], bwd[~unsure])
    # Summary and detail agree, and detail points lie on the nets' planes.
    assert np.array_equal(np.unique(res.forward_hits.pose), np.flatnonzero(res.forward))
    assert np.array_equal(np.unique(res.backward_hits.pose), np.flatnonzero(res.backward))
    tri = p.net_triangles[res.forward_hits.triangle] - p.centroid
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    assert np.abs(np.einsum("ni,ni->n", res.forward_hits.point - tri[:, 0], n)).max() < 1e-12


def test_particles_without_nets_or_backbone():
    trimesh = pytest.importorskip("trimesh")
    blob = Particle(np.zeros((0, 3)), np.zeros((0, 2), int), CrossSection.round(0.1),
                    nets=(np.array([[0.0, -0.3, -0.3], [0.0, 0.3, -0.3], [0.0, 0.0, 0.4]]),),
                    kind="mesh", surface=trimesh.creation.box((0.2, 1.0, 1.0)))
    res = net_crossings(blob, rod(), np.eye(3), [0.0, 0.0, 0.0], detail=True)
    assert res.forward.tolist() == [True] and res.backward.tolist() == [False]
    res = net_crossings(rod(), rod(), np.eye(3), [0.0, 0.0, 0.0])
    assert res.forward.tolist() == [False] and res.backward.tolist() == [False]
