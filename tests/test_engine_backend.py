"""Engine selection, argument checks and result types."""

import numpy as np
import pytest

from meshstaple.engine.backend import Backend, ImpactResult, NetCrossings, OverlapResult, get_backend
from meshstaple.engine.capsule import CapsuleBackend
from meshstaple.errors import InputError
from meshstaple.particle import staple


def test_get_backend_picks_by_roundness():
    round_, square = staple(), staple(section="square")
    assert get_backend("auto", round_, round_).name == "capsule"
    assert get_backend("auto", round_, square, segments=8).name == "mesh"
    assert get_backend("mesh", round_, round_, segments=8).name == "mesh"
    for engine in (get_backend("capsule", round_, round_), get_backend("mesh", round_, round_, segments=8)):
        assert isinstance(engine, Backend)
    with pytest.raises(InputError, match="sampling.backend"):
        get_backend("bullet", round_, round_)
    with pytest.raises(InputError, match="round"):
        get_backend("capsule", round_, square)
    with pytest.raises(InputError, match="mesh.segments"):
        get_backend("mesh", round_, round_, segments=2)


@pytest.mark.parametrize("name", ["capsule", "mesh"])
def test_argument_checks(name):
    p = staple()
    engine = get_backend(name, p, p, segments=8)
    ok_r = np.eye(3)[None]
    ok_t = np.zeros((1, 3))
    bad = [
        (np.eye(3)[None, :2], ok_t),  # shape
        (ok_r, np.zeros((2, 3))),  # counts differ
        (2 * ok_r, ok_t),  # not a rotation
        (np.diag([1.0, 1.0, -1.0])[None], ok_t),  # a reflection
        (ok_r, np.full((1, 3), np.nan)),  # not finite
    ]
    for rot, tr in bad:
        with pytest.raises(InputError):
            engine.overlap(p, p, rot, tr)
    with pytest.raises(InputError, match="directions"):
        engine.time_of_impact(p, p, ok_r, ok_t + 2.0, np.array([[1.0, 1.0, 0.0]]))
    with pytest.raises(InputError, match="directions"):
        engine.time_of_impact(p, p, ok_r, ok_t + 2.0, np.zeros((2, 3)))


@pytest.mark.parametrize("name", ["capsule", "mesh"])
def test_results_are_frozen_and_shaped(name):
    p = staple()
    engine = get_backend(name, p, p, segments=8)
    # A single pose as (3, 3) and (3,), and an empty batch.
    o = engine.overlap(p, p, np.eye(3), [0.0, 0.0, 0.02])
    assert isinstance(o, OverlapResult) and o.overlap.shape == (1,) and o.overlap[0]
    t = engine.time_of_impact(p, p, np.eye(3), [0.0, 0.0, 1.0], [0.0, 0.0, -1.0])
    assert isinstance(t, ImpactResult) and t.distance.shape == (1,) and t.point.shape == (1, 3)
    assert t.hit[0] and t.normal[0, 2] > 0.99
    n = engine.net_crossings(p, p, np.eye(3), [0.0, 0.0, 1.0])
    assert isinstance(n, NetCrossings) and n.engaged.shape == (1,)
    with pytest.raises(ValueError):
        o.overlap[0] = False
    with pytest.raises(ValueError):
        t.distance[0] = 1.0
    empty = engine.overlap(p, p, np.zeros((0, 3, 3)), np.zeros((0, 3)))
    assert empty.overlap.shape == (0,) and empty.distance.shape == (0,)
    empty = engine.time_of_impact(p, p, np.zeros((0, 3, 3)), np.zeros((0, 3)), np.zeros((0, 3)))
    assert empty.distance.shape == (0,)


def test_capsule_and_mesh_agree_far_from_contact():
    p = staple()
    rng = np.random.default_rng(30)
    from meshstaple._kernels.rotations import uniform_rotations

    rot = uniform_rotations(rng.random((500, 3)))
    tr = rng.uniform(-1, 1, (500, 3))
    a = CapsuleBackend().overlap(p, p, rot, tr)
    b = get_backend("mesh", p, p, segments=16).overlap(p, p, rot, tr, with_distance=False)
    clear = np.abs(a.distance) > 1e-3
    assert np.array_equal(a.overlap[clear], b.overlap[clear])
