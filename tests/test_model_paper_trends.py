"""The paper's findings that the model's default reading reproduces from geometry alone.

The default reading (placement on the bounding-box centre, 45° normal-cone
bounce, sector trap) is the one the reading study chose (docs/readings.md);
the labels F1-F8 and E1-E3 are that study's. Moderate samples at fixed seeds;
every comparison demands a separation of more than Z combined standard
errors. F7 (isotropic twist modest) and F9 (map maximum near 43°, 0.43) are
not reproduced by any reading; their measured values are in docs/model.md.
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


def test_f1_engagement_peaks_between_60_and_90_degrees():
    p_e = {t: measure(angle=t)["p_e"] for t in (30, 45, 60, 75, 90, 120, 150)}
    best = max(p_e, key=lambda t: p_e[t].value)
    assert best in (60, 75, 90)
    assert clearly_greater(p_e[75], p_e[45]) and clearly_greater(p_e[75], p_e[120])


def test_f2_trapping_rises_as_the_angle_closes():
    p_et = [measure(angle=t)["p_et"] for t in (150, 120, 90, 60, 30)]
    assert all(clearly_greater(b, a) for a, b in zip(p_et, p_et[1:]))


def test_entanglement_vanishes_for_rods():
    for t in (180.0,):
        assert measure(angle=t)["p_t"].value == 0.0


def test_f5_leg_length_has_an_interior_optimum():
    phi_t = {w: measure(angle=90, leg=w)["phi_t"] for w in (0.1, 0.5, 1.5)}
    assert clearly_greater(phi_t[0.5], phi_t[0.1]) and clearly_greater(phi_t[0.5], phi_t[1.5])


def test_e2_pick_up_legs_peak_inside_the_experiments_range():
    """The experiments' legs run from 1.5 to 12.7 mm on a 12.7 mm crown; the pick-up peak is at w/l = 0.4."""
    phi_t = {w: measure(angle=90, leg=w)["phi_t"] for w in (round(1.5 / 12.7, 4), 0.4016, 1.0)}
    assert clearly_greater(phi_t[0.4016], phi_t[0.1181]) and clearly_greater(phi_t[0.4016], phi_t[1.0])


def test_f6_e3_density_of_entanglement_falls_sharply_with_thickness():
    thin = measure(angle=60, diameter=0.035)["phi_t"]
    thick = measure(angle=60, diameter=0.065)["phi_t"]
    # F6: more than half of phi_t is lost, by Z standard errors (measured: about 70%)
    assert thin.value * 0.5 - thick.value > Z * math.hypot(0.5 * thin.stderr, thick.stderr)
    # E3: the experiments' -75% within the study's band, a drop of 65-85%, by Z standard errors
    for bound, sign in ((0.15, 1), (0.35, -1)):
        assert sign * (thick.value - bound * thin.value) > Z * math.hypot(thick.stderr, bound * thin.stderr)


ANGLES = (30, 40, 50, 60, 75, 90)


def test_f3_entanglement_probability_peaks_near_50_degrees():
    p_t = {t: measure(angle=t)["p_t"] for t in ANGLES}
    assert max(p_t, key=lambda t: p_t[t].value) in (40, 50, 60)
    assert clearly_greater(p_t[50], p_t[30]) and clearly_greater(p_t[50], p_t[75])


def test_f4_density_of_entanglement_peaks_in_35_to_55_degrees():
    phi_t = {t: measure(angle=t)["phi_t"] for t in ANGLES}
    assert max(phi_t, key=lambda t: phi_t[t].value) in (40, 50)
    assert clearly_greater(phi_t[50], phi_t[30]) and clearly_greater(phi_t[50], phi_t[75])


def test_e1_order_of_the_pick_up_experiments():
    """Measured pick-up fractions: 60° ≈ 45° (0.8) ≫ 90° (0.03) > 120°, 20° (< 0.03)."""
    phi_t = {t: measure(angle=t)["phi_t"] for t in (20, 45, 60, 90, 120)}
    for high in (45, 60):
        assert clearly_greater(phi_t[high], phi_t[90])
    assert clearly_greater(phi_t[90], phi_t[120]) and clearly_greater(phi_t[90], phi_t[20])


@pytest.mark.parametrize("angle", [60, 90])
def test_f8_pancaked_twist_peaks_at_90_and_vanishes_flat(angle):
    phi_t = {b: measure("pancake", angle=angle, twist=b)["phi_t"] for b in (0, 30, 90, 150, 180)}
    assert phi_t[0].value == 0.0 and phi_t[180].value == 0.0
    assert clearly_greater(phi_t[90], phi_t[30]) and clearly_greater(phi_t[90], phi_t[150])
    # "the sharp drop in entanglement predicted for β > 90°": the fall over 90-105° is steeper
    # than the rise over 75-90°, i.e. phi_t(75°) > phi_t(105°) (more samples: the gap is a few percent)
    near = {b: measure("pancake", samples=150000, angle=angle, twist=b)["phi_t"] for b in (75, 105)}
    assert clearly_greater(near[75], near[105])
