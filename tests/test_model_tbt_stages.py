"""The throw-bounce-tangle stages against the engine's queries, pose by pose, and
the interval kernels against the exact static tests they extend.

* Placement overlap, first contact (distance, point, normal) and engagement of
  the TBT kernels equal the capsule engine's ``overlap``, ``time_of_impact``
  and ``net_crossings`` on random, grazing and touching poses, and on the
  model's own sampled placements.
* ``crossing_interval`` holds s = 0 exactly when the exact
  ``segment_crosses_triangle`` says so at the pose (up to rounding of an end
  point), and inside / outside it the posed exact test agrees; likewise
  ``surface_interval`` against the segment-triangle distance and
  ``pair_interval`` against the segment-segment distance.
* Renewed contact and loss of engagement along a bounce (the events of the
  trap rules) against stepping the engine's static queries.
"""

import math

import numpy as np
import pytest

from meshstaple._kernels import geometry as g
from meshstaple._kernels import intervals as iv
from meshstaple._kernels import tbt as kt
from meshstaple._kernels import capsules
from meshstaple._kernels.overlap import matrix9
from meshstaple._kernels.rotations import uniform_rotations
from meshstaple.engine.capsule import CapsuleBackend
from meshstaple.model.tbt import capsule_pair, overlapping
from meshstaple.particle import barbed_staple, staple, zshape
from tests.base_reading import base_model

ENGINE = CapsuleBackend()
DESIGNS = {
    "standard": staple(),
    "hook_twisted": staple(angle=60, twist=90),
    "zshape": zshape(),
    "barbed": barbed_staple(),
}


def unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def random_poses(p, n, seed):
    rng = np.random.default_rng(seed)
    rot = uniform_rotations(rng.random((n, 3)))
    reach = 2 * p.bounding_radius
    tr = rng.normal(size=(n, 3))
    tr *= (reach * rng.random(n) ** (1 / 3) / np.linalg.norm(tr, axis=1))[:, None]
    return rot, tr, unit(rng.normal(size=(n, 3)))


def grazing_poses(p, n, seed):
    """Poses at first contact (touching), and pushed 1e-12 back and forward along the throw."""
    rot, tr, u = random_poses(p, 4 * n, seed)
    free = ~ENGINE.overlap(p, p, rot, tr).overlap
    rot, tr, u = rot[free], tr[free], u[free]
    s = ENGINE.time_of_impact(p, p, rot, tr, u).distance
    hit = np.isfinite(s)
    rot, tr, u, s = rot[hit][:n], tr[hit][:n], u[hit][:n], s[hit][:n]
    scale = p.bounding_radius * 1e-12
    out = [tr + s[:, None] * u + k * scale * u for k in (-1.0, 0.0, 1.0)]
    return np.concatenate([rot] * 3), np.concatenate(out), np.concatenate([u] * 3)


@pytest.mark.parametrize("name", list(DESIGNS))
def test_stages_equal_engine_queries_on_random_and_grazing_poses(name):
    p = DESIGNS[name]
    pair = capsule_pair(p)
    for rot, tr, u in (random_poses(p, 1500, 1), grazing_poses(p, 500, 2)):
        ov = ENGINE.overlap(p, p, rot, tr).overlap
        toi = ENGINE.time_of_impact(p, p, rot, tr, u)
        eng = ENGINE.net_crossings(p, p, rot, tr).engaged
        for k in range(len(rot)):
            assert kt.overlaps_at(pair, rot[k], tr[k]) == ov[k]
            s = kt.throw_distances(pair, rot[k], tr[k], u[k][None], math.inf)[0]
            assert s == toi.distance[k] or (math.isinf(s) and math.isinf(toi.distance[k]))
            assert kt.engaged_at(pair, rot[k], tr[k])[0] == eng[k]
        assert [overlapping(p, rot[k], tr[k]) for k in range(20)] == ov[:20].tolist()  # the public stage function
    # the grazing set really touches: half its poses sit within 1e-12 of contact
    rot, tr, u = grazing_poses(p, 500, 2)
    gap = ENGINE.overlap(p, p, rot, tr).distance
    assert np.mean(np.abs(gap) < 1e-11 * p.bounding_radius) > 0.6


@pytest.mark.parametrize("name", ["standard", "hook_twisted"])
@pytest.mark.parametrize("directions", [1, 4])
def test_sampled_placements_equal_engine_queries(name, directions):
    """The model's own placements: contact distance, point and normal and engagement, from the engine."""
    p = DESIGNS[name]
    model = base_model(directions=directions)
    pl = model.placements(p, 0.38, seed=3, chunk=4096, index=0, first=0, count=600)
    d = pl.detail
    rows = np.flatnonzero(d["hit"] == 1.0)
    assert len(rows) > 200
    rot = np.stack([pl.pose(k)[0] for k in rows])
    x = np.stack([pl.pose(k)[1] for k in rows])
    u = np.stack([pl.vector(k, "u") for k in rows])
    assert not ENGINE.overlap(p, p, rot, x).overlap.any()
    toi = ENGINE.time_of_impact(p, p, rot, x, u)
    np.testing.assert_array_equal(toi.distance, d["distance"][rows])
    np.testing.assert_array_equal(toi.point, np.stack([pl.vector(k, "p") for k in rows]))
    np.testing.assert_array_equal(toi.normal, np.stack([pl.vector(k, "n") for k in rows]))
    eng = ENGINE.net_crossings(p, p, rot, x + toi.distance[:, None] * u).engaged
    np.testing.assert_array_equal(eng, d["engaged"][rows] == 1.0)
    # misses miss for the engine too, and the rows add up to the run's columns
    miss = np.flatnonzero((d["hit"] == 0.0) & (d["accepted"] == 1.0))
    rot_m = np.stack([pl.pose(k)[0] for k in miss])
    x_m = np.stack([pl.pose(k)[1] for k in miss])
    u_m = np.stack([pl.vector(k, "u") for k in miss])
    assert not ENGINE.time_of_impact(p, p, rot_m, x_m, u_m).hit.any()
    hit = kt.COLUMNS.index("hit")
    assert pl.rows[:, hit].sum() == pytest.approx(d["hit"][d["accepted"] == 1.0].sum() / directions, abs=1e-9)


def _random_segment_triangle(rng, n):
    tri = rng.normal(size=(n, 3, 3))
    p = rng.normal(size=(n, 3)) * 1.5
    q = rng.normal(size=(n, 3)) * 1.5
    u = unit(rng.normal(size=(n, 3)))
    return tri, p, q, u


def _grazing_segment_triangle(rng, n):
    """Segments whose end point or interior passes through an edge or vertex of the triangle."""
    tri = rng.normal(size=(n, 3, 3))
    k = rng.integers(0, 3, n)
    w = rng.random(n)
    a = tri[np.arange(n), k]
    b = tri[np.arange(n), (k + 1) % 3]
    on_edge = a + w[:, None] * (b - a)
    d = unit(rng.normal(size=(n, 3)))
    lam = rng.random(n)
    p = on_edge - lam[:, None] * d
    q = on_edge + (1 - lam)[:, None] * d
    return tri, p, q, unit(rng.normal(size=(n, 3)))


def test_crossing_interval_agrees_with_the_exact_test():
    rng = np.random.default_rng(5)
    disagree_at_zero = 0
    checked = 0
    for tri, p, q, u in (_random_segment_triangle(rng, 3000), _grazing_segment_triangle(rng, 3000)):
        for k in range(len(p)):
            t = tri[k].ravel()
            lo, hi = iv.crossing_interval(*p[k], *q[k], *u[k], *t)
            exact0 = g.segment_crosses_triangle(*p[k], *q[k], *t)[0]
            near_end = min(abs(lo), abs(hi)) < 1e-12 if lo <= hi else False
            if (lo <= 0.0 <= hi) != exact0 and not near_end:
                disagree_at_zero += 1
            if lo > hi or not np.isfinite(hi - lo):
                continue
            width = hi - lo
            for f in (-0.5, 0.01, 0.5, 0.99, 1.5):
                s = lo + f * width
                inside = 0.0 <= f <= 1.0
                if min(abs(s - lo), abs(s - hi)) < 1e-9 * max(1.0, width):
                    continue
                ps, qs = p[k] + s * u[k], q[k] + s * u[k]
                assert g.segment_crosses_triangle(*ps, *qs, *t)[0] == inside, (k, f)
                checked += 1
    assert disagree_at_zero == 0
    assert checked > 5000


def test_surface_interval_agrees_with_the_distance():
    rng = np.random.default_rng(6)
    checked = 0
    for tri, p, q, u in (_random_segment_triangle(rng, 2000), _grazing_segment_triangle(rng, 2000)):
        r = 10 ** rng.uniform(-3, 0, len(p))
        for k in range(len(p)):
            t = tri[k].ravel()
            lo, hi = iv.surface_interval(*p[k], *q[k], *u[k], *t, r[k])
            d0 = math.sqrt(g.segment_triangle_dist2(*p[k], *q[k], *t))
            if lo > hi:
                # empty: the line never comes within r; the distance at s = 0 says so too
                assert d0 > r[k] * (1 - 1e-9)
                continue
            for f in (-0.25, 0.02, 0.5, 0.98, 1.25):
                s = lo + f * (hi - lo)
                ps, qs = p[k] + s * u[k], q[k] + s * u[k]
                d = math.sqrt(g.segment_triangle_dist2(*ps, *qs, *t))
                if 0.0 <= f <= 1.0:
                    assert d <= r[k] * (1 + 1e-9) + 1e-12, (k, f, d, r[k])
                else:
                    assert d >= r[k] * (1 - 1e-9) - 1e-12, (k, f, d, r[k])
                checked += 1
            # the ends touch at distance r
            for s in (lo, hi):
                d = math.sqrt(g.segment_triangle_dist2(*(p[k] + s * u[k]), *(q[k] + s * u[k]), *t))
                assert d == pytest.approx(r[k], rel=1e-6, abs=1e-9)
    assert checked > 5000


def test_pair_interval_agrees_with_the_segment_distance():
    rng = np.random.default_rng(7)
    for _ in range(3000):
        a0, a1, b0, b1 = rng.normal(size=(4, 3))
        if rng.random() < 0.3:  # nearly parallel
            b1 = b0 + (a1 - a0) * rng.uniform(0.2, 2) + rng.normal(size=3) * 1e-9
        u = unit(rng.normal(size=3))
        rho = 10 ** rng.uniform(-3, 0)
        tau2 = iv.prism_threshold(rho, float(np.linalg.norm(a1 - a0) + np.linalg.norm(b1 - b0)))
        lo, hi = iv.pair_interval(*a0, *a1, *b0, *b1, *u, rho, tau2)
        if lo > hi:
            continue
        for s in (lo, hi):
            d = math.sqrt(g.segment_segment_dist2(a0, a1, b0 + s * u, b1 + s * u))
            assert d == pytest.approx(rho, rel=1e-6, abs=1e-9)
        mid = 0.5 * (lo + hi)
        assert math.sqrt(g.segment_segment_dist2(a0, a1, b0 + mid * u, b1 + mid * u)) <= rho * (1 + 1e-9)


def test_trap_events_against_stepping_the_engine():
    """Renewed contact s_c and loss of engagement s_e, from intervals, against static queries on a fine grid."""
    p = staple(angle=60)
    pair = capsule_pair(p)
    model = base_model()
    pl = model.placements(p, 0.37, seed=11, chunk=4096, index=0, first=0, count=1500)
    d = pl.detail
    rows = np.flatnonzero(d["engaged"] == 1.0)[:60]
    assert len(rows) == 60
    h = 2e-3
    steps = np.arange(1, 600) * h
    los, his, start = (np.empty(64), np.empty(64), np.empty(64, dtype=np.bool_))
    close_c = close_e = compared = 0
    for k in rows:
        rot, x = pl.pose(k)
        u = pl.vector(k, "u")
        b = pl.vector(k, "b")
        t = x + d["distance"][k] * u
        r = matrix9(rot)
        s_c = capsules.recontact(pair, r, *t, *b)[0]
        s_e = capsules.crossing_escape(pair, r, *t, *b, los, his, start)
        assert s_e > 0.0
        # the sampled bounce traps (default rule: blocked) exactly when s_c < s_e
        assert (d["trapped"][k] == 1.0) == (s_c < s_e)
        moved = t + steps[:, None] * b
        rots = np.repeat(rot[None], len(steps), axis=0)
        touch = ENGINE.overlap(p, p, rots, moved).distance <= 0.0
        engaged = ENGINE.net_crossings(p, p, rots, moved).engaged
        ref_c = steps[np.argmax(touch)] if touch.any() else math.inf
        ref_e = steps[np.argmax(~engaged)] if (~engaged).any() else math.inf
        # the intervals never see an event later than the grid does ...
        assert s_c <= ref_c + 1e-12 and s_e <= ref_e + 1e-12, (k, s_c, ref_c, s_e, ref_e)
        # ... and, but for features thinner than a step, within one step of it
        close_c += ref_c - s_c <= h + 1e-12 or (math.isinf(ref_c) and s_c > steps[-1])
        close_e += ref_e - s_e <= h + 1e-12 or (math.isinf(ref_e) and s_e > steps[-1])
        if abs(min(s_c, steps[-1]) - min(s_e, steps[-1])) > 2 * h:
            assert (ref_c < ref_e) == (s_c < s_e)
            compared += 1
    assert close_c >= 0.9 * len(rows) and close_e >= 0.9 * len(rows)
    assert compared > 30
