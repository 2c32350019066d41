"""Noise-aware refinement: sample plans, the separation rule, the race's stopping reasons."""

import math
from dataclasses import dataclass

import numpy as np
import pytest

from meshstaple.optimize.refine import SAMPLE_STEP, plan_samples, race, separation
from meshstaple.config.optimize import RefineSpec


@dataclass(frozen=True)
class Eval:
    values: dict
    value: float
    stderr: float
    samples: int
    number: int = 0

    @property
    def physical(self):
        return tuple(sorted(self.values.items()))


def test_plan_samples_scales_as_inverse_square_of_the_target():
    # rse 2% at 20000 samples -> 0.5% needs 16x
    assert plan_samples(20000, 10.0, 0.2, 0.005, 10**9) == 320000
    assert plan_samples(20000, 10.0, 0.2, 0.005, 100000) == 100000            # capped
    assert plan_samples(20000, 10.0, 0.01, 0.005, 10**9) == 40000             # at least twice
    assert plan_samples(20000, 0.0, 0.0, 0.005, 10**9) == 80000               # undefined rse: 4x
    assert plan_samples(12345, 1.0, 0.03, 0.01, 10**9) % SAMPLE_STEP == 0


def test_separation():
    a, b = Eval({"x": 0}, 10.0, 0.3, 1), Eval({"x": 1}, 9.0, 0.4, 1)
    assert separation(a, b) == pytest.approx(2.0)
    assert separation(a, Eval({"x": 2}, 10.0, 0.0, 1)) == pytest.approx(0.0)


class Truth:
    """Candidates with known true values: a run at n samples gives truth +- sigma1 sqrt(n1/n)."""

    def __init__(self, truth, sigma_at_1000=0.5, seed=0):
        self.truth = truth
        self.s1 = sigma_at_1000
        self.rng = np.random.default_rng(seed)
        self.calls = []

    def run(self, values, samples):
        s = self.s1 * math.sqrt(1000 / samples)
        return Eval(values, self.truth[values["x"]] + s * self.rng.standard_normal(), s, samples)

    def evaluate(self, plan):
        self.calls.append(plan)
        return [self.run(v, n) for v, n in plan]


def start(truth: Truth):
    return [({"x": x}, truth.run({"x": x}, 1000)) for x in sorted(truth.truth)]


def test_race_separates_a_clear_winner():
    truth = Truth({0: 10.0, 1: 9.6, 2: 9.0, 3: 8.0})
    out = race(start(truth), truth.evaluate, RefineSpec(candidates=4, target_rse=0.01, rounds=4), 1.0, lambda n: True)
    assert out.stop == "separated"
    assert out.winner.values == {"x": 0}
    assert separation(out.winner, out.runner_up) > 2.0
    # the candidates clearly below dropped out after the first round
    assert len(truth.calls[0]) == 4 and all(len(c) <= 3 for c in truth.calls[1:])


def test_race_minimizes():
    truth = Truth({0: 10.0, 1: 9.6, 2: 9.0, 3: 8.0})
    out = race(start(truth), truth.evaluate, RefineSpec(target_rse=0.01, rounds=4), -1.0, lambda n: True)
    assert out.winner.values == {"x": 3} and out.stop == "separated"


def test_race_reports_a_tie_when_rounds_run_out():
    truth = Truth({0: 10.0, 1: 10.0, 2: 5.0})
    out = race(start(truth), truth.evaluate, RefineSpec(target_rse=0.01, rounds=2), 1.0, lambda n: True)
    assert out.stop == "rounds"
    assert len(out.rounds) == 2 and out.rounds[1][0] == pytest.approx(0.005)
    assert {e.values["x"] for e in [out.winner, *out.tied]} == {0, 1}
    assert "NOT separated" in out.describe()


def test_race_stops_on_the_budget_and_on_max_samples():
    truth = Truth({0: 10.0, 1: 10.0})
    out = race(start(truth), truth.evaluate, RefineSpec(target_rse=0.001, rounds=3), 1.0, lambda n: False)
    assert out.stop == "budget" and not out.rounds and not truth.calls
    truth = Truth({0: 10.0, 1: 10.0})
    out = race(start(truth), truth.evaluate, RefineSpec(target_rse=0.0001, rounds=5, max_samples=20000), 1.0,
               lambda n: True)
    assert out.stop == "max_samples"
    assert max(e.samples for e in out.ranking) == 20000


def test_a_candidate_never_run_is_planned_from_the_others():
    truth = Truth({0: 10.0, 1: 9.0, 2: 8.0})
    cands = start(truth)[1:] + [({"x": 0}, None)]
    out = race(cands, truth.evaluate, RefineSpec(target_rse=0.01, rounds=3), 1.0, lambda n: True)
    assert out.winner.values == {"x": 0}
    first = dict((v["x"], n) for v, n in truth.calls[0])
    assert first[0] == first[1] or first[0] == first[2]


def test_no_rounds_ranks_the_candidates_as_they_are():
    truth = Truth({0: 10.0, 1: 9.0})
    out = race(start(truth), truth.evaluate, RefineSpec(rounds=0), 1.0, lambda n: True)
    assert out.stop == "none" and not truth.calls and out.winner.values == {"x": 0}
