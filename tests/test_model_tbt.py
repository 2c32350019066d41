"""The throw-bounce-tangle model (Eqs. 4-9): stage checks against known answers,
estimator consistency, and the paper's trends at moderate samples.

Monte Carlo assertions use fixed seeds and state their tolerance in standard
errors.
"""

import math

import numba
import numpy as np
import pytest

from meshstaple._kernels import tbt as kt
from meshstaple._kernels.sampling import chunk_key
from meshstaple.errors import InputError
from meshstaple.model.montecarlo import Budget
from meshstaple.model.tbt import bounce, engaged, throw
from meshstaple.particle import sphere, staple
from tests.base_reading import base_model

Z = 3.0
LINKED_R = np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])
LINKED_T = np.array([0.4, 0.0, 0.0])
ONE_NET_R = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
ONE_NET_T = np.array([0.4, 0.25, 0.0])


def budget(n, chunk=4096):
    return Budget(samples=n, chunk=chunk)


@pytest.mark.parametrize("distance", [1.5, 3.0])
@pytest.mark.parametrize("directions", [1, 16])
def test_sphere_visibility_is_the_cone_solid_angle(distance, directions):
    # two unit spheres: R = (d1 + d2) / 2 = 1, Omega = 2 pi (1 - sqrt(1 - (R/r)^2))
    exact = 0.5 * (1.0 - math.sqrt(1.0 - (1.0 / distance) ** 2))
    res = base_model(directions=directions).run(sphere(1.0), distance, seed=3, budget=budget(100000),
                                                       outputs=("p_v",))
    assert abs(res.probabilities["p_v"].z(exact)) < Z
    assert res.rejection_rate == 0.0


def test_throw_stage_known_distance():
    p = sphere(1.0)
    d = throw(p, np.eye(3), [3.0, 0, 0], [[-1, 0, 0], [1, 0, 0], [-0.8, 0.6, 0]])
    assert d[0] == pytest.approx(2.0, rel=1e-12)
    assert d[1] == math.inf
    # grazing: the line from (3, 0, 0) along (-0.8, 0.6) passes at 1.8 from the origin
    assert d[2] == math.inf


@pytest.mark.parametrize("kwargs", [dict(angle=180), dict(angle=0, leg=0.4), dict(angle=0, leg=0.5)])
def test_rods_never_engage(kwargs):
    p = staple(**kwargs)
    res = base_model().run(p, 0.4, seed=1, budget=budget(40000))
    assert res.probabilities["p_v"].value > 0.1
    assert res.probabilities["p_e"].value == 0.0 and res.probabilities["p_t"].value == 0.0


def test_hand_built_interlock_is_engaged():
    p = staple()
    assert engaged(p, LINKED_R, LINKED_T)
    assert not engaged(p, ONE_NET_R, ONE_NET_T)
    assert not engaged(p, LINKED_R, LINKED_T + [0, 0, 2.0])


def test_hand_built_bounces():
    p = staple()
    dirs = np.array([[1.0, 0, 0], [0, -1.0, 0], [0, 0, 1.0], [0, 1.0, 0]])
    traps = bounce(p, LINKED_R, LINKED_T, dirs, trap="blocked")
    # into leg 1, into crown 1, sliding along its crown until its leg hits crown 1: trapped;
    # out through the open side of net 1: free
    assert traps.tolist() == [True, True, True, False]
    assert not bounce(p, ONE_NET_R, ONE_NET_T, dirs).any()


def test_stages_run_only_when_needed():
    p = staple()
    model = base_model()
    only_throw = kt.tbt_samples(*model.kernel_arguments(p, 0.38, ("p_v",)), chunk_key(1, 0), 5000)
    full = kt.tbt_samples(*model.kernel_arguments(p, 0.38, ("p_t",)), chunk_key(1, 0), 5000)
    hit, engaged, trapped = (kt.COLUMNS.index(c) for c in ("hit", "engaged", "trapped"))
    assert only_throw[:, hit].sum() > 0 and only_throw[:, engaged].sum() == 0 and only_throw[:, trapped].sum() == 0
    np.testing.assert_array_equal(full[:, :hit + 1], only_throw[:, :hit + 1])
    assert (full[:, trapped] <= full[:, engaged]).all() and (full[:, engaged] <= full[:, hit]).all()


def test_one_and_many_directions_agree():
    p = staple(angle=60)
    one = base_model(directions=1).run(p, 0.37, seed=1, budget=budget(120000)).probabilities
    many = base_model(directions=8).run(p, 0.37, seed=2, budget=budget(30000)).probabilities
    for key in ("p_v", "p_e", "p_et", "p_t"):
        assert abs(one[key].value - many[key].value) < Z * math.hypot(one[key].stderr, many[key].stderr), key


def test_standard_errors_match_the_spread_over_seeds():
    p = staple(angle=60)
    runs = [base_model().run(p, 0.37, seed=s, budget=budget(8192)).probabilities for s in range(24)]
    for key in ("p_v", "p_e", "p_et", "p_t"):
        values = np.array([r[key].value for r in runs])
        reported = np.mean([r[key].stderr for r in runs])
        # the sample std of 24 runs has a relative error of ~15%: 3 sigma is [0.55, 1.45]
        assert 0.55 < values.std(ddof=1) / reported < 1.45, key


def test_same_seed_same_numbers_whatever_the_threads():
    p = staple(angle=45)
    threads = numba.get_num_threads()
    out = []
    try:
        for n in (1, threads):
            numba.set_num_threads(n)
            out.append(base_model().run(p, 0.36, seed=5, budget=budget(9000)).probabilities)
    finally:
        numba.set_num_threads(threads)
    assert out[0] == out[1]


def test_pancaked_flat_staples_cannot_engage():
    # beta = 0 and 180: every branch lies in a horizontal plane, parallel to every net
    for twist in (0.0, 180.0):
        p = staple(angle=60, twist=twist)
        res = base_model(orientation="pancake").run(p, 0.37, seed=1, budget=budget(30000))
        assert res.probabilities["p_e"].value == 0.0


def test_target_rse_holds_for_each_output():
    p = staple(angle=60)
    res = base_model().run(p, 0.37, seed=1, budget=Budget(target_rse=0.02, chunk=2048),
                                  outputs=("p_v", "p_t"))
    assert res.stats.stop == "target_rse"
    assert all(e.rse <= 0.02 for e in res.probabilities.values())


@pytest.mark.parametrize("scale", [1e-6, 1e6])
def test_scale_invariance(scale):
    p = staple(angle=60)
    a = base_model().run(p, 0.37, seed=2, budget=budget(6000)).probabilities
    b = base_model().run(p.scaled(scale), 0.37 * scale, seed=2, budget=budget(6000)).probabilities
    for key in a:
        assert b[key].value == pytest.approx(a[key].value, rel=1e-9, abs=1e-12), key


def test_pipeline_target_holds_for_every_requested_output():
    from meshstaple.config import Config, ModelSpec, SamplingSpec
    from meshstaple.model.pipeline import run_particle

    outputs = ("v_ex", "phi", "r_ex", "p_v", "p_e", "p_et", "p_t", "phi_t")
    cfg = Config(model=ModelSpec(outputs=outputs), sampling=SamplingSpec(target_rse=0.03, seed=2, tbt_chunk=2048))
    seen = []
    res = run_particle(staple(angle=60), cfg, progress=lambda *report: seen.append(report))
    assert all(e.rse <= 0.03 for e in res.results.values()), {k: e.rse for k, e in res.results.items()}
    assert res.stages["v_ex"].stop == "target_rse" and res.stages["tbt"].stop == "target_rse"
    # each chunk's report carries the samples the stage expects to draw (its ETA); met, that is what it drew
    for stage in ("v_ex", "tbt"):
        reports = [r for r in seen if r[0] == stage]
        assert reports[0][1] == 0 and math.isnan(reports[0][2])  # the stage's start
        assert all(total is None or total >= n for _, n, _, total in reports)
        assert reports[-1][3] == reports[-1][1] == res.stages[stage].samples


def test_expected_samples_of_a_stage():
    from meshstaple.model.pipeline import expected_samples

    assert expected_samples(100, 0.1, Budget(samples=1000)) == 1000  # a cap alone
    assert expected_samples(100, 0.1, Budget(target_rse=0.05)) == 400  # rse falls as 1/sqrt(n)
    assert expected_samples(100, 0.1, Budget(samples=300, target_rse=0.05)) == 300  # within the cap
    assert expected_samples(100, 0.01, Budget(target_rse=0.05)) == 100  # met: no more than drawn
    assert expected_samples(100, math.nan, Budget(target_rse=0.05)) is None  # nothing to say yet


@pytest.mark.parametrize("kwargs", [dict(angle=0.5, leg=0.4), dict(angle=179.9), dict(leg=1e-3), dict(leg=3.0, angle=100),
                                    dict(diameter=1e-4), dict(diameter=0.3), dict(twist=360)])
def test_extreme_designs_run_the_full_model(kwargs):
    from meshstaple.config import Config, ModelSpec, SamplingSpec
    from meshstaple.model.pipeline import run_particle

    outputs = ("v_ex", "phi", "pf", "r_ex", "p_v", "p_e", "p_et", "p_t", "phi_t")
    cfg = Config(model=ModelSpec(outputs=outputs), sampling=SamplingSpec(samples=20000, seed=3, tbt_chunk=4096))
    res = run_particle(staple(**kwargs), cfg)
    for key, e in res.results.items():
        if key == "p_et" and res.results["p_e"].value == 0:
            # undefined: nothing engaged; the run says so
            assert math.isnan(e.value) and any("p_et is undefined" in n for n in res.notes)
            continue
        assert math.isfinite(e.value) and math.isfinite(e.stderr) and e.value >= 0, key
        assert e.stderr > 0 or e.value == 0 or key in ("pf",), key


def test_placement_centre_box_equals_centroid_for_a_symmetric_rod():
    rod = staple(angle=180)
    a = base_model().run(rod, 0.5, seed=4, budget=budget(8192)).probabilities
    b = base_model(placement_centre="box").run(rod, 0.5, seed=4, budget=budget(8192)).probabilities
    assert a["p_v"].value == pytest.approx(b["p_v"].value, abs=1e-12)
    p = staple(angle=60)
    c = base_model(placement_centre="box").run(p, 0.37, seed=4, budget=budget(8192)).probabilities
    d = base_model().run(p, 0.37, seed=4, budget=budget(8192)).probabilities
    assert c["p_v"].value != d["p_v"].value


@pytest.mark.parametrize("r_ex,rule", [(math.nan, "must be finite"), (math.inf, "must be finite"),
                                       (-1.0, r"must be in \[0, inf\]")])
def test_a_placement_sphere_that_is_not_finite_or_negative_is_refused(r_ex, rule):
    with pytest.raises(InputError, match=f"^r_ex: {rule}"):
        base_model().run(staple(), r_ex, seed=1, budget=budget(64))
