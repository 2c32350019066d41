"""The randomised quasi-Monte Carlo (rqmc) union estimator of V_ex (Eq. 1).

Exact answers where the union is a single piece (a spherocylinder: every
scramble gives the closed form, so the estimate equals it and the error bar
is zero); agreement with the plain and union estimators within 3 combined
standard errors at fixed seeds; the error bar calibrated against the spread
of independent runs; the stopping rules; the same numbers for any thread
count. The rqmc standard error has R - 1 = 15 degrees of freedom, so a 3
standard-error check fails with probability about 1% (t distribution) for a
true agreement.
"""

import math
import os
import subprocess
import sys

import numba
import numpy as np
import pytest
from scipy import stats
from scipy.stats import qmc

from meshstaple._kernels import sobol
from meshstaple.cli import main
from meshstaple.model.excluded_volume import ExcludedVolume
from meshstaple.model.montecarlo import Budget, scramble_set
from meshstaple.particle import backbone, sphere, staple

Z = 3.0
R, P = 16, 16


def rod(length, diameter=1.0):
    return backbone([[0, 0, 0], [length, 0, 0]], [[0, 1]], diameter=diameter) if length else sphere(diameter)


def onsager(length, diameter):
    return 4 * math.pi / 3 * diameter**3 + 2 * math.pi * diameter**2 * length + math.pi / 2 * diameter * length**2


def rotation_z(gamma):
    c, s = math.cos(gamma), math.sin(gamma)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def agree(a, b):
    return abs(a.value - b.value) < Z * math.hypot(a.stderr, b.stderr)


# -- the Sobol points ------------------------------------------------------------


def test_sobol_matches_scipy():
    cols = sobol.generator_columns(sobol.MAX_DIMS)
    zero = np.zeros(sobol.MAX_DIMS, dtype=np.int64)
    ref = qmc.Sobol(sobol.MAX_DIMS, scramble=False).random(4096) * 2**sobol.DIGITS
    assert np.array_equal(sobol.digit_block(cols, zero, 0, 4096), ref.astype(np.int64))
    assert np.array_equal(sobol.digit_block(cols, zero, 1000, 96), ref[1000:1096].astype(np.int64))


def test_scrambles_are_nets_fixed_by_the_seed():
    cols, shifts = scramble_set(seed=4, stream=1, scrambles=3, dims=sobol.MAX_DIMS)
    again, _ = scramble_set(seed=4, stream=1, scrambles=3, dims=sobol.MAX_DIMS)
    other, _ = scramble_set(seed=5, stream=1, scrambles=3, dims=sobol.MAX_DIMS)
    assert np.array_equal(cols, again) and not np.array_equal(cols, other)
    assert not np.array_equal(cols[0], cols[1])
    for r in range(3):
        x = sobol.digit_block(cols[r], shifts[r], 0, 1024) >> (sobol.DIGITS - 10)
        for d in range(sobol.MAX_DIMS):  # every coordinate: one point in each cell of side 1/1024
            assert len(np.unique(x[:, d])) == 1024
        pair = (x[:, 0] >> 5) * 32 + (x[:, 1] >> 5)  # first two coordinates: one point per 1/32 x 1/32 cell
        assert len(np.unique(pair)) == 1024


# -- exact answers ---------------------------------------------------------------


@pytest.mark.parametrize("aspect", [0, 1, 5, 20, 50])
def test_spherocylinder_is_exact(aspect):
    r = ExcludedVolume(estimator="rqmc").run(rod(float(aspect)), seed=3, budget=Budget(samples=20000))
    assert r.estimator == "rqmc" and r.scrambles == R and r.rotation_points == P
    assert r.v_ex.value == pytest.approx(onsager(aspect, 1.0), rel=1e-12)
    assert r.v_ex.stderr <= 1e-12 * r.v_ex.value


@pytest.mark.parametrize("gamma_deg", [0, 30, 90])
def test_spherocylinder_fixed_angle_is_exact(gamma_deg):
    gamma = math.radians(gamma_deg)
    ev = ExcludedVolume(estimator="rqmc", relative_rotation=rotation_z(gamma))
    r = ev.run(rod(10.0), seed=5, budget=Budget(samples=20000))
    exact = 4 * math.pi / 3 + 2 * math.pi * 10 + 2 * 100 * abs(math.sin(gamma))
    assert r.v_ex.value == pytest.approx(exact, rel=1e-12)


LIMITS = [
    ("theta=180 is a rod of l + 2w", dict(angle=180, leg=0.5), 2.0),
    ("w -> 0 is a rod of l", dict(angle=90, leg=1e-6), 1.0),
    ("theta=0, w <= l/2 folds onto the crown", dict(angle=0, leg=0.4), 1.0),
]


@pytest.mark.parametrize("name,kwargs,length", LIMITS, ids=[x[0] for x in LIMITS])
def test_staple_analytic_limits(name, kwargs, length):
    r = ExcludedVolume(estimator="rqmc").run(staple(diameter=0.035, **kwargs), seed=7,
                                             budget=Budget(samples=400000))
    assert r.v_ex.stderr > 0
    assert abs(r.v_ex.z(onsager(length, 0.035))) < Z


# -- agreement with the other estimators -------------------------------------------


def test_standard_staple_agrees_with_plain_and_union():
    p = staple()
    q = ExcludedVolume(estimator="rqmc").run(p, seed=1, budget=Budget(samples=500000)).v_ex
    plain = ExcludedVolume(estimator="plain").run(p, seed=2, budget=Budget(samples=3000000)).v_ex
    union = ExcludedVolume(estimator="union").run(p, seed=3, budget=Budget(samples=500000)).v_ex
    assert agree(q, plain) and agree(q, union)
    # per sample, the rqmc error is smaller than the union estimator's
    assert q.stderr * math.sqrt(q.n_samples) < 0.8 * union.stderr * math.sqrt(union.n_samples)


@pytest.mark.parametrize("kwargs", [dict(angle=60, twist=40), dict(diameter=1e-4), dict(leg=3.0, angle=100),
                                    dict(angle=179.9), dict(diameter=0.3)])
def test_designs_agree_with_union(kwargs):
    p = staple(**kwargs)
    q = ExcludedVolume(estimator="rqmc").run(p, seed=4, budget=Budget(samples=100000)).v_ex
    u = ExcludedVolume(estimator="union").run(p, seed=5, budget=Budget(samples=200000)).v_ex
    assert np.isfinite(q.value) and q.value > 0 and np.isfinite(q.stderr) and q.stderr > 0
    assert agree(q, u)


def test_pancake_rqmc_agrees_with_union():
    p = staple(angle=60, twist=40)
    q = ExcludedVolume(estimator="rqmc", orientation="pancake").run(p, seed=1, budget=Budget(samples=200000))
    u = ExcludedVolume(estimator="union", orientation="pancake").run(p, seed=2, budget=Budget(samples=300000))
    assert agree(q.v_ex, u.v_ex)


@pytest.mark.parametrize("kwargs", [dict(angle=90), dict(angle=60, diameter=0.3)])
def test_error_bar_matches_the_spread_of_runs(kwargs):
    """K = 24 seeds: the variance of the estimates over the mean squared stderr is F(K-1, 15K) distributed.

    The band is its central 99.73% (a two-sided 3 sigma band).
    """
    k = 24
    p = staple(**kwargs)
    runs = [ExcludedVolume(estimator="rqmc").run(p, seed=300 + s, budget=Budget(samples=R * P * 64)).v_ex
            for s in range(k)]
    values = np.array([r.value for r in runs])
    ratio = values.var(ddof=1) / np.mean([r.stderr**2 for r in runs])
    lo, hi = stats.f.ppf([0.00135, 0.99865], k - 1, (R - 1) * k)
    assert lo < ratio < hi, (ratio, lo, hi)


# -- counts, stopping rules, reproducibility ----------------------------------------


def test_samples_count_points():
    p = staple()
    r = ExcludedVolume(estimator="rqmc").run(p, seed=1, budget=Budget(samples=100000))
    assert r.v_ex.n_samples == r.stats.samples == R * P * (100000 // (R * P))
    r = ExcludedVolume(estimator="rqmc", scrambles=20, rotation_points=4).run(p, seed=1, budget=Budget(samples=10))
    assert r.v_ex.n_samples == 20 * 4


def test_target_rse_and_time_budget():
    p = staple()
    r = ExcludedVolume(estimator="rqmc").run(p, seed=1, budget=Budget(target_rse=5e-4))
    assert r.stats.stop == "target_rse" and r.stats.target_met and r.v_ex.rse <= 5e-4
    assert r.v_ex.n_samples % (R * P) == 0
    r = ExcludedVolume(estimator="rqmc").run(p, seed=1, budget=Budget(target_rse=1e-7, time_budget=0.3))
    assert r.stats.stop == "time_budget" and r.stats.target_met is False
    assert r.v_ex.rse > 1e-7 and np.isfinite(r.v_ex.value) and r.v_ex.stderr > 0
    assert r.stats.wall_s < 3


def test_same_seed_same_numbers_whatever_the_threads():
    p = staple(angle=45)
    budget = Budget(samples=200000)
    runs = []
    threads = numba.get_num_threads()
    try:
        for n in (1, 2):
            numba.set_num_threads(min(n, numba.config.NUMBA_NUM_THREADS))
            runs.append(ExcludedVolume(estimator="rqmc").run(p, seed=9, budget=budget).v_ex)
    finally:
        numba.set_num_threads(threads)
    assert runs[0] == runs[1]
    assert ExcludedVolume(estimator="rqmc").run(p, seed=10, budget=budget).v_ex.value != runs[0].value


def test_same_numbers_in_a_process_with_one_thread():
    code = ("from meshstaple.model.excluded_volume import ExcludedVolume; from meshstaple.model.montecarlo import "
            "Budget; from meshstaple.particle import staple; "
            "e = ExcludedVolume().run(staple(angle=45), seed=9, budget=Budget(samples=50000)).v_ex; "
            "print(repr(e.value), repr(e.stderr))")
    out = subprocess.run([sys.executable, "-c", code], env={**os.environ, "NUMBA_NUM_THREADS": "1"},
                         capture_output=True, text=True, check=True).stdout.split()
    here = ExcludedVolume().run(staple(angle=45), seed=9, budget=Budget(samples=50000)).v_ex
    assert (float(out[0]), float(out[1])) == (here.value, here.stderr)


def test_auto_picks_rqmc_for_round_backbones():
    p = staple()
    for orientation in ("isotropic", "pancake"):
        r = ExcludedVolume(orientation=orientation).run(p, seed=1, budget=Budget(samples=1000))
        assert r.estimator == "rqmc"
    assert ExcludedVolume(backend="mesh").run(p, seed=1, budget=Budget(samples=1000)).estimator == "plain"
    with pytest.raises(ValueError, match="sampling.estimator"):
        ExcludedVolume(estimator="rqmc", backend="mesh").run(p, budget=Budget(samples=10))


@pytest.mark.parametrize("key,value,rule", [
    ("scrambles", 8, "must be >= 16"),
    ("scrambles", 16.5, "whole number"),
    ("rotation_points", 12, "power of two"),
    ("rotation_points", 2048, "power of two"),
    ("estimator", "rqmcc", "did you mean 'rqmc'"),
])
def test_bad_rqmc_keys_exit_2_naming_the_key(tmp_path, capsys, key, value, rule):
    path = tmp_path / "bad.yaml"
    path.write_text(f"sampling:\n  {key}: {value}\n")
    assert main(["run", str(path)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and f"sampling.{key}" in lines[0] and rule in lines[0], lines
