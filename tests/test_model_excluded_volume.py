"""Excluded volume (Eq. 1), packing (Eqs. 2-3) and excluded radius (Eq. 4).

Monte Carlo checks use fixed seeds and assert agreement within 3 standard
errors; the union estimator is exact (zero variance) for a single segment
pair, which is asserted to rounding.
"""

import math

import numba
import numpy as np
import pytest

from meshstaple.config import parse_config
from meshstaple.errors import InputError
from meshstaple.model.estimate import Estimate
from meshstaple.model.excluded_volume import ExcludedVolume, excluded_radius, packing_density, packing_fraction
from meshstaple.model.montecarlo import Budget
from meshstaple.particle import backbone, sphere, staple

Z = 3.0


def rod(length, diameter):
    return backbone([[0, 0, 0], [length, 0, 0]], [[0, 1]], diameter=diameter, reference_length=max(length, diameter))


def onsager(length, diameter):
    """Isotropic excluded volume of two spherocylinders."""
    return 4 * math.pi / 3 * diameter**3 + 2 * math.pi * diameter**2 * length + math.pi / 2 * diameter * length**2


def fixed_angle(length, diameter, gamma):
    return 4 * math.pi / 3 * diameter**3 + 2 * math.pi * diameter**2 * length + 2 * diameter * length**2 * abs(math.sin(gamma))


def rotation_z(gamma):
    c, s = math.cos(gamma), math.sin(gamma)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


@pytest.mark.parametrize("aspect", [0, 1, 5, 20, 50])
def test_spherocylinder_plain_within_3se(aspect):
    p = rod(float(aspect), 1.0) if aspect else sphere(1.0)
    r = ExcludedVolume(estimator="plain").run(p, seed=11 + aspect, budget=Budget(samples=300000))
    assert abs(r.v_ex.z(onsager(aspect, 1.0))) < Z


@pytest.mark.parametrize("aspect", [0, 1, 5, 20, 50])
def test_spherocylinder_union_is_exact(aspect):
    p = rod(float(aspect), 1.0) if aspect else sphere(1.0)
    r = ExcludedVolume(estimator="union").run(p, seed=3, budget=Budget(samples=20000))
    assert r.v_ex.value == pytest.approx(onsager(aspect, 1.0), rel=1e-12)


@pytest.mark.parametrize("gamma_deg", [0, 30, 90])
@pytest.mark.parametrize("estimator", ["plain", "union"])
def test_spherocylinder_fixed_angle(gamma_deg, estimator):
    gamma = math.radians(gamma_deg)
    ev = ExcludedVolume(estimator=estimator, relative_rotation=rotation_z(gamma))
    r = ev.run(rod(10.0, 1.0), seed=5, budget=Budget(samples=300000))
    exact = fixed_angle(10.0, 1.0, gamma)
    if estimator == "union":
        assert r.v_ex.value == pytest.approx(exact, rel=1e-12)
    else:
        assert abs(r.v_ex.z(exact)) < Z


LIMITS = [
    ("theta=180 is a rod of l + 2w", dict(angle=180, leg=0.5), 2.0),
    ("w -> 0 is a rod of l", dict(angle=90, leg=1e-6), 1.0),
    ("theta=0, w <= l/2 folds onto the crown", dict(angle=0, leg=0.4), 1.0),
]


@pytest.mark.parametrize("name,kwargs,length", LIMITS, ids=[x[0] for x in LIMITS])
@pytest.mark.parametrize("estimator", ["union", "plain"])
def test_staple_analytic_limits(name, kwargs, length, estimator):
    p = staple(diameter=0.035, **kwargs)
    samples = 400000 if estimator == "union" else 1000000
    r = ExcludedVolume(estimator=estimator).run(p, seed=7, budget=Budget(samples=samples))
    assert r.v_ex.stderr > 0
    assert abs(r.v_ex.z(onsager(length, 0.035))) < Z


@pytest.mark.parametrize("orientation", ["isotropic", "pancake"])
def test_union_and_plain_agree(orientation):
    p = staple(angle=60, twist=40)
    u = ExcludedVolume(estimator="union", orientation=orientation).run(p, seed=1, budget=Budget(samples=300000))
    q = ExcludedVolume(estimator="plain", orientation=orientation).run(p, seed=2, budget=Budget(samples=1500000))
    assert abs(u.v_ex.value - q.v_ex.value) < Z * math.hypot(u.v_ex.stderr, q.v_ex.stderr)
    # the union estimator is far more efficient per sample
    assert u.v_ex.stderr * math.sqrt(u.v_ex.n_samples) < 0.2 * q.v_ex.stderr * math.sqrt(q.v_ex.n_samples)


def test_sampling_radius_does_not_change_the_estimate():
    p = staple()
    base = p.bounding_radius * 2
    a = ExcludedVolume(estimator="plain").run(p, seed=1, budget=Budget(samples=1000000))
    b = ExcludedVolume(estimator="plain", sampling_radius=1.5 * base).run(p, seed=2, budget=Budget(samples=1000000))
    assert abs(a.v_ex.value - b.v_ex.value) < Z * math.hypot(a.v_ex.stderr, b.v_ex.stderr)
    with pytest.raises(ValueError, match="model.sampling_radius"):
        ExcludedVolume(estimator="plain", sampling_radius=0.5 * base).run(p, budget=Budget(samples=10))


@pytest.mark.parametrize("estimator", ["union", "plain"])
def test_same_seed_same_numbers_whatever_the_threads(estimator):
    p = staple(angle=45)
    budget = Budget(samples=70000, chunk=8192)
    runs = []
    threads = numba.get_num_threads()
    try:
        for n in (1, threads):
            numba.set_num_threads(n)
            runs.append(ExcludedVolume(estimator=estimator).run(p, seed=9, budget=budget).v_ex)
    finally:
        numba.set_num_threads(threads)
    assert runs[0] == runs[1]
    other = ExcludedVolume(estimator=estimator).run(p, seed=10, budget=budget).v_ex
    assert other.value != runs[0].value


def test_target_rse_and_time_budget():
    p = staple()
    r = ExcludedVolume().run(p, seed=1, budget=Budget(target_rse=1e-3, chunk=8192))
    assert r.stats.stop == "target_rse" and r.stats.target_met and r.v_ex.rse <= 1e-3
    r = ExcludedVolume(estimator="plain").run(p, seed=1, budget=Budget(target_rse=1e-6, time_budget=0.5, chunk=8192))
    assert r.stats.stop == "time_budget" and r.stats.target_met is False
    assert r.stats.wall_s < 5


@pytest.mark.parametrize("kwargs", [dict(diameter=1e-4), dict(leg=3.0, angle=100), dict(angle=0.5, leg=0.4),
                                    dict(angle=179.9), dict(diameter=0.3)])
def test_extreme_designs_finite_with_honest_errors(kwargs):
    p = staple(**kwargs)
    u = ExcludedVolume(estimator="union").run(p, seed=4, budget=Budget(samples=100000))
    q = ExcludedVolume(estimator="plain").run(p, seed=5, budget=Budget(samples=400000))
    for r in (u, q):
        assert np.isfinite(r.v_ex.value) and r.v_ex.value > 0
        assert np.isfinite(r.v_ex.stderr) and r.v_ex.stderr > 0
    assert abs(u.v_ex.value - q.v_ex.value) < Z * math.hypot(u.v_ex.stderr, q.v_ex.stderr)


@pytest.mark.parametrize("scale", [1e-6, 1e6])
def test_scale_invariance(scale):
    p = staple(angle=60)
    a = ExcludedVolume().run(p, seed=3, budget=Budget(samples=30000)).v_ex
    b = ExcludedVolume().run(p.scaled(scale), seed=3, budget=Budget(samples=30000)).v_ex
    assert b.value == pytest.approx(a.value * scale**3, rel=1e-9)
    assert b.stderr == pytest.approx(a.stderr * scale**3, rel=1e-6)


def test_derived_quantities_propagate_errors():
    v = Estimate(0.2, 0.002, 1000)
    phi = packing_density(v, 11.5, 1.0)
    assert phi.value == pytest.approx(57.5) and phi.rse == pytest.approx(0.01)
    pf = packing_fraction(v, 11.5, 0.002)
    assert pf.value == pytest.approx(0.115) and pf.rse == pytest.approx(0.01)
    r = excluded_radius(v)
    assert r.value == pytest.approx((3 * 0.2 / (4 * math.pi)) ** (1 / 3)) and r.rse == pytest.approx(0.01 / 3)


@pytest.mark.parametrize("name,value", [("samples", 0), ("samples", -5), ("samples", 2.5), ("samples", True),
                                        ("target_rse", math.nan), ("target_rse", 0.0), ("target_rse", 2.0),
                                        ("time_budget", math.inf), ("time_budget", 0.0), ("time_budget", -1.0),
                                        ("chunk", 0), ("chunk", 2**21)])
def test_budget_refuses_what_its_sampling_key_refuses_with_the_same_words(name, value):
    with pytest.raises(InputError) as api:
        Budget(**{name: value})
    with pytest.raises(InputError) as config:
        parse_config({"sampling": {name: value}})
    assert api.value.key == f"Budget.{name}" and config.value.key == f"sampling.{name}"
    assert api.value.message == config.value.message


def test_budget_values_are_normalised_like_the_config_s():
    b = Budget(samples=1000.0, target_rse=1, time_budget=2)
    assert (b.samples, b.target_rse, b.time_budget) == (1000, 1.0, 2.0) and type(b.samples) is int
    assert Budget().cap == 200000 and Budget(target_rse=0.1).cap == math.inf
