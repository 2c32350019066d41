"""The optimum of a design map: located on a smooth fit, errors from a bootstrap."""

import math

import numpy as np
import pytest

from meshstaple.errors import InputError
from meshstaple.analysis.optimum import map_optimum, surface_optimum

THETA, WL = np.meshgrid(np.linspace(20, 120, 51), np.linspace(0.03, 1.5, 50))
KEEP = ~(2 * WL * np.cos(np.radians(THETA)) > 1)
X, Y = THETA[KEEP], WL[KEEP]


def bump(x, y, x0=43.0, y0=0.43):
    return 6.0 * np.exp(-(((x - x0) / 30.0) ** 2) - ((y - y0) / 0.4) ** 2)


def noisy(truth, rng, rel=0.03):
    s = rel * truth + 0.01
    return truth + s * rng.standard_normal(truth.shape), s


def test_recovers_a_known_peak_with_calibrated_errors():
    truth = bump(X, Y)
    rng = np.random.default_rng(5)
    found = []
    for k in range(4):
        v, s = noisy(truth, rng)
        opt = surface_optimum(X, Y, v, s, bootstrap=40, seed=k)
        assert opt.interior and opt.bootstrap == 40
        assert abs(opt.x - 43.0) < 4 * opt.x_err + 0.5
        assert abs(opt.y - 0.43) < 4 * opt.y_err + 0.01
        assert abs(opt.value - 6.0) < 4 * opt.value_err + 0.05
        assert 0.3 < opt.chi2_dof < 3
        found.append((opt.x, opt.y, opt.x_err, opt.y_err))
    found = np.array(found)
    # the bootstrap errors are of the size of the scatter between noise draws
    for i in (0, 1):
        ratio = found[:, i].std(ddof=1) / found[:, i + 2].mean()
        assert 0.2 < ratio < 4, ratio


def test_fit_beats_the_argmax_of_noisy_cells():
    truth = bump(X, Y)
    rng = np.random.default_rng(9)
    v, s = noisy(truth, rng, rel=0.08)
    opt = surface_optimum(X, Y, v, s, bootstrap=0)
    ax, ay, av, _ = opt.argmax
    assert av > opt.value  # the best raw cell is biased upward
    assert math.hypot((opt.x - 43) / 100, (opt.y - 0.43) / 1.5) < math.hypot((ax - 43) / 100, (ay - 0.43) / 1.5)
    assert math.isnan(opt.x_err)


def test_maximum_on_the_edge_is_flagged():
    truth = 10.0 - 0.05 * X - Y
    opt = surface_optimum(X, Y, truth, np.full_like(truth, 0.01), bootstrap=5)
    assert not opt.interior
    # the plane's maximum is the grid's corner (20, 0.03): within half a grid step (2 and 0.03)
    assert opt.x == pytest.approx(20.0, abs=1.0) and opt.y == pytest.approx(0.03, abs=0.015)
    assert "on the edge" in opt.describe()


def test_bad_input():
    with pytest.raises(InputError, match="at least"):
        surface_optimum([1, 2, 3], [1, 2, 3], [1, 2, 3], [1, 1, 1])
    with pytest.raises(ValueError, match="same length"):
        surface_optimum([1, 2], [1], [1], [1])
    with pytest.raises(ValueError, match="bandwidth"):
        surface_optimum(X, Y, bump(X, Y), np.ones_like(X), bandwidth=0)


def rows_of(x, y, v, s, extra=None):
    return [{"particle.angle": float(a), "particle.leg": float(b), "particle.crown": 1.0, "design_index": i,
             "config_hash": str(i), "samples": 1, "finished_at": "", "phi_t": float(c), "phi_t_stderr": float(e),
             **(extra or {})} for i, (a, b, c, e) in enumerate(zip(x, y, v, s))]


def test_map_optimum_from_store_rows():
    truth = bump(X, Y)
    rows = rows_of(X, Y, truth, 0.01 + 0.0 * truth)
    rows[0]["phi_t"] = None  # an undefined cell is left out
    opt = map_optimum(rows, "phi_t", bootstrap=5)
    assert opt.x == pytest.approx(43.0, abs=0.5) and opt.y == pytest.approx(0.43, abs=0.01)
    with pytest.raises(InputError, match="not in the store"):
        map_optimum(rows, "p_t")
    line = [r for r in rows if r["particle.leg"] == rows[0]["particle.leg"]]
    with pytest.raises(InputError, match="not a theta - w/l map"):
        map_optimum(line, "phi_t")
    twisted = rows_of(X, Y, truth, 0.01 + 0.0 * truth)
    for k, r in enumerate(twisted):
        r["particle.twist"] = float(k % 2)
    with pytest.raises(InputError, match="particle.twist also vary"):
        map_optimum(twisted, "phi_t")

def test_the_last_fit_widens_its_window_like_the_others():
    """The fit about the final centre, like every fit before it, widens its window until it holds
    enough cells (a centre that moved to a sparse edge once left the last fit empty: TypeError)."""
    from meshstaple.analysis.optimum import MIN_CELLS, _widening_fit

    g = (np.arange(8) + 0.5) / 8
    u = np.column_stack([a.ravel() for a in np.meshgrid(g, g)])
    v = -((u - 0.5) ** 2).sum(axis=1)
    s = np.full(len(v), 0.01)
    corner = np.array([1.0, 1.0])
    assert ((np.linalg.norm(u - corner, axis=1) < 0.15).sum()) < MIN_CELLS
    fit, width = _widening_fit(u, v, s, corner, 0.15)
    assert width > 0.15 and fit[6] >= MIN_CELLS
    with pytest.raises(InputError, match="too few cells"):
        _widening_fit(u[:MIN_CELLS - 1], v[:MIN_CELLS - 1], s[:MIN_CELLS - 1], corner, 0.15)
