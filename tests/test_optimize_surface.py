"""The local quadratic fit of the optimum: known surfaces, with noise, inside and on a constraint."""

import math

import numpy as np
import pytest

from meshstaple.config import parse_config
from meshstaple.optimize.space import Space
from meshstaple.optimize.surface import local_fit

SPACE = {"particle.angle": [20, 120], "particle.leg": [0.1, 1.5]}


def space(constraints=()):
    return Space(parse_config({"model": {"outputs": ["phi_t"]}, "sampling": {"samples": 1000},
                               "optimize": {"objective": "phi_t", "space": SPACE, "constraints": list(constraints)}}))


def surface(u, c, curvature=8.0):
    return 10.0 - curvature * ((u - c) ** 2).sum(axis=1)


def noisy(c, n, seed, sign=1.0, noise=0.05):
    """n uniform points of the unit square with sign * surface + N(0, noise^2)."""
    rng = np.random.default_rng(seed)
    u = rng.uniform(0, 1, (n, 2))
    s = np.full(n, noise)
    return u, sign * surface(u, np.asarray(c)) + s * rng.standard_normal(n), s


def test_interior_optimum_within_its_errors():
    sp = space()
    c = np.array([0.4, 0.6])
    u, v, s = noisy(c, 300, 5)
    fit = local_fit(sp, u, v, s, u[np.argmax(v)], seed=1)
    assert fit.interior
    truth = sp.from_unit(c)
    for key in truth:
        assert fit.location_err[key] > 0
        assert abs(fit.location[key] - truth[key]) < 4 * fit.location_err[key], (key, fit.location, fit.location_err)
    assert abs(fit.value - 10.0) < 4 * fit.value_err
    # the error of the location is small against the space: 0.05 noise on a curvature of 8 per unit^2
    assert fit.location_err["particle.angle"] < 2.0 and fit.location_err["particle.leg"] < 0.03


def test_minimum_is_found_with_the_sign():
    sp = space()
    c = np.array([0.7, 0.3])
    u, v, s = noisy(c, 250, 6, sign=-1.0)
    fit = local_fit(sp, u, v, s, u[np.argmin(v)], sign=-1.0, seed=2)
    truth = sp.from_unit(c)
    assert fit.interior and fit.value == pytest.approx(-10.0, abs=4 * fit.value_err)
    assert abs(fit.location["particle.angle"] - truth["particle.angle"]) < 4 * fit.location_err["particle.angle"]


def test_optimum_on_the_crossing_legs_boundary():
    """The peak lies where legs cross: the fit's maximum is on the boundary 2 w cos(theta) = l,
    where the true surface is highest along it."""
    sp = space(["crossing_legs"])
    rng = np.random.default_rng(7)
    c = np.array([0.3, 0.7])  # theta 50, w/l 1.08: legs cross there
    assert sp.violates(sp.from_unit(c)) == "crossing_legs"
    u = rng.uniform(0, 1, (1200, 2))
    u = u[[sp.violates(sp.from_unit(p)) is None for p in u]][:400]
    s = np.full(len(u), 0.05)
    v = surface(u, c) + s * rng.standard_normal(len(u))
    fit = local_fit(sp, u, v, s, u[np.argmax(v)], seed=3)
    assert not fit.interior
    theta, leg = fit.location["particle.angle"], fit.location["particle.leg"]
    assert 2 * leg * math.cos(math.radians(theta)) <= 1.0 + 1e-12
    assert 2 * leg * math.cos(math.radians(theta)) > 0.98  # on the edge, not inside
    # the true constrained maximum, by a dense search along the boundary
    t = np.linspace(20, 89, 200001)
    w = 1 / (2 * np.cos(np.radians(t)))
    ok = w <= 1.5
    ub = np.column_stack([(t[ok] - 20) / 100, (w[ok] - 0.1) / 1.4])
    best = ub[np.argmax(surface(ub, c))]
    truth = sp.from_unit(best)
    assert abs(theta - truth["particle.angle"]) < 4 * max(fit.location_err["particle.angle"], 0.05)
    assert abs(fit.value - surface(best[None, :], c)[0]) < 4 * fit.value_err


def test_too_few_trials_give_no_fit():
    sp = space()
    u = np.random.default_rng(0).uniform(0, 1, (10, 2))
    assert local_fit(sp, u, np.ones(10), np.ones(10), u[0]) is None
