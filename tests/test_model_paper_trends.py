"""The paper's findings that the model reproduces from geometry alone.

Moderate samples at fixed seeds; every comparison demands a separation of
more than Z combined standard errors. Findings the model does not reproduce
are shown with their measured curves in docs/model.md, not tested here.
"""

import math
from functools import lru_cache

import pytest

from meshstaple.config import Config, ModelSpec, SamplingSpec
from meshstaple.model.pipeline import run_particle
from meshstaple.particle import staple

Z = 3.0
OUTPUTS = ("phi", "p_e", "p_et", "p_t", "phi_t")


@lru_cache(maxsize=None)
def measure(orientation="isotropic", samples=60000, **design):
    cfg = Config(model=ModelSpec(outputs=OUTPUTS, orientation=orientation),
                 sampling=SamplingSpec(samples=samples, seed=1, tbt_chunk=4096))
    return run_particle(staple(**design), cfg).results


def clearly_greater(a, b):
    return a.value - b.value > Z * math.hypot(a.stderr, b.stderr)


def test_engagement_peaks_between_60_and_90_degrees():
    p_e = {t: measure(angle=t)["p_e"] for t in (30, 45, 60, 75, 90, 120, 150)}
    best = max(p_e, key=lambda t: p_e[t].value)
    assert best in (60, 75, 90)
    assert clearly_greater(p_e[75], p_e[45]) and clearly_greater(p_e[75], p_e[120])


def test_trapping_rises_as_the_angle_closes():
    p_et = [measure(angle=t)["p_et"] for t in (150, 120, 90, 60, 30)]
    assert all(clearly_greater(b, a) for a, b in zip(p_et, p_et[1:]))


def test_entanglement_vanishes_for_rods():
    for t in (180.0,):
        assert measure(angle=t)["p_t"].value == 0.0


def test_leg_length_has_an_interior_optimum():
    phi_t = {w: measure(angle=90, leg=w)["phi_t"] for w in (0.1, 0.5, 1.5)}
    assert clearly_greater(phi_t[0.5], phi_t[0.1]) and clearly_greater(phi_t[0.5], phi_t[1.5])


def test_density_of_entanglement_falls_sharply_with_thickness():
    thin = measure(angle=60, diameter=0.035)["phi_t"]
    thick = measure(angle=60, diameter=0.065)["phi_t"]
    # measured drop about 79%; demand more than half, by Z standard errors
    assert thin.value * 0.5 - thick.value > Z * math.hypot(0.5 * thin.stderr, thick.stderr)


@pytest.mark.parametrize("angle", [60, 90])
def test_pancaked_twist_peaks_at_90_and_vanishes_flat(angle):
    phi_t = {b: measure("pancake", angle=angle, twist=b)["phi_t"] for b in (0, 30, 90, 150, 180)}
    assert phi_t[0].value == 0.0 and phi_t[180].value == 0.0
    assert clearly_greater(phi_t[90], phi_t[30]) and clearly_greater(phi_t[90], phi_t[150])
