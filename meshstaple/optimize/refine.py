r"""Noise-aware refinement: re-evaluate the best candidates until the winner stands out.

Every objective value is a Monte Carlo estimate :math:`v \pm s`. The
exploration runs each trial cheaply (the config's ``sampling.samples``), so
the best trials are close in value and their order is partly noise (the best
of many noisy trials is biased toward a lucky draw). The refinement spends
precision where it matters:

1. The candidates are the ``refine.candidates`` best designs of the
   exploration, plus the optimum of the local fit
   (:mod:`meshstaple.optimize.surface`) when it is a new design.
2. Round :math:`r = 0, 1, \dots` re-runs each live candidate at the target
   relative standard error :math:`t_r = t_0 / 2^r` (``refine.target_rse``
   for :math:`t_0`). The sample count is planned from the candidate's last
   run, :math:`n' = n\,(\mathrm{rse}/t_r)^2` rounded up to a multiple of
   :data:`SAMPLE_STEP` (at least :math:`2n`, at most
   ``refine.max_samples``), so the plan depends on the data alone, not on
   the machine. The design keeps its seed: a re-run extends the same
   random streams.
3. After each round the candidates are ranked. The winner is *separated*
   when it beats the runner-up by more than two combined standard errors,
   :math:`|v_1 - v_2| > 2\sqrt{s_1^2 + s_2^2}`; the refinement then stops.
   Otherwise the candidates already separated from the winner drop out
   and the next round starts, until ``refine.rounds`` rounds are done, a
   candidate reaches ``refine.max_samples``, or the time budget ends.

The outcome says which of these ended it. A winner that is not separated
is reported with the candidates it could not be told from (a plateau of the
objective, within the noise of the final round).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from meshstaple.errors import counted

__all__ = ["RaceOutcome", "plan_samples", "separation", "race", "SAMPLE_STEP"]

SAMPLE_STEP = 10000
SEPARATION = 2.0


def plan_samples(samples: int, value: float, stderr: float, target: float, max_samples: int) -> int:
    """Sample count that brings a run of ``samples`` at ``stderr`` to the relative error ``target``."""
    rse = abs(stderr / value) if value else math.inf
    if not math.isfinite(rse):
        want = 4 * samples
    else:
        want = samples * (rse / target) ** 2
    want = max(want, 2 * samples)
    return int(min(max_samples, SAMPLE_STEP * math.ceil(want / SAMPLE_STEP)))


def separation(a, b) -> float:
    """How many combined standard errors separate two evaluations (|v_a - v_b| / sqrt(s_a^2 + s_b^2))."""
    se = math.hypot(a.stderr, b.stderr)
    return abs(a.value - b.value) / se if se > 0 else math.inf


@dataclass
class RaceOutcome:
    """What the refinement did.

    Attributes
    ----------
    ranking : list of TrialRecord
        The latest evaluation of every candidate: the candidates still in
        the race at the end, best first, then those that dropped out.
    rounds : list of (float, int)
        (target rse, candidates run) of each round.
    stop : str
        ``separated``, ``rounds`` (the last round ended with the winner not
        separated), ``max_samples``, ``budget`` (the time budget ended), or
        ``none`` (no refinement asked).
    tied : list of TrialRecord
        Candidates within two combined standard errors of the winner.
    """

    ranking: list = field(default_factory=list)
    rounds: list = field(default_factory=list)
    stop: str = "none"
    tied: list = field(default_factory=list)

    @property
    def winner(self):
        return self.ranking[0] if self.ranking else None

    @property
    def runner_up(self):
        return self.ranking[1] if len(self.ranking) > 1 else None

    def describe(self) -> str:
        if not self.rounds:
            if self.stop == "budget":
                return ("refinement: not run, the time budget ended before its first round; the optimum is the "
                        "best cheap trial (biased by the selection)")
            return "refinement: none (refine.rounds is 0, or fewer than 2 candidates)"
        runs = ", ".join(f"{n} at rse {t:.3g}" for t, n in self.rounds)
        w, r = self.winner, self.runner_up
        gap = f"{separation(w, r):.2f}" if r is not None else "inf"
        why = {"separated": "the winner is separated from the runner-up",
               "rounds": "all rounds done, the winner is NOT separated from the runner-up",
               "max_samples": "refine.max_samples reached, the winner is NOT separated from the runner-up",
               "budget": "the time budget ended, the winner is NOT separated from the runner-up"}[self.stop]
        return f"refinement: {counted(len(self.rounds), 'round')} ({runs}): {why} ({gap} combined s.e.)"


def _rank(evals: list, sign: float) -> list:
    return sorted(evals, key=lambda e: (-sign * e.value, e.physical))


def race(candidates: list, evaluate, refine, sign: float, affordable) -> RaceOutcome:
    """Re-evaluate candidates in rounds until the winner is separated (see the module docstring).

    Parameters
    ----------
    candidates : list of (values, TrialRecord or None)
        The designs, each with its latest evaluation (None: never run; it
        is planned from the median precision of the others).
    evaluate : callable
        ``evaluate([(values, samples), ...]) -> [TrialRecord, ...]`` runs
        the designs at those sample counts (in parallel), in order.
    refine : RefineSpec
    sign : float
        +1 to maximize, -1 to minimize.
    affordable : callable
        ``affordable(total_samples) -> bool``: whether the time budget
        allows a round of that many samples.

    Returns
    -------
    RaceOutcome
    """
    out = RaceOutcome()
    key = lambda values: tuple(sorted(values.items()))  # noqa: E731
    latest = {key(values): e for values, e in candidates}
    live = [values for values, _ in candidates]
    known = [e for e in latest.values() if e is not None]
    if refine.rounds > 0 and len(live) >= 2 and known:
        median = sorted(known, key=lambda e: abs(e.stderr / e.value) if e.value else math.inf)[len(known) // 2]
        for r in range(refine.rounds):
            target = refine.target_rse / 2 ** r
            plan = []
            for values in live:
                e = latest[key(values)]
                if e is not None and (e.samples >= refine.max_samples or (e.value and abs(e.stderr / e.value) <= target)):
                    continue
                ref = e if e is not None else median
                plan.append((values, plan_samples(ref.samples, ref.value, ref.stderr, target, refine.max_samples)))
            if not plan:
                out.stop = "max_samples"
                break
            if not affordable(sum(n for _, n in plan)):
                out.stop = "budget"
                break
            for e in evaluate(plan):
                latest[key(e.values)] = e
            out.rounds.append((target, len(plan)))
            ranked = _rank([latest[key(v)] for v in live if latest[key(v)] is not None], sign)
            if separation(ranked[0], ranked[1]) > SEPARATION:
                out.stop = "separated"
                break
            out.stop = "rounds"
            keep = {ranked[0].physical} | {e.physical for e in ranked[1:] if separation(ranked[0], e) <= SEPARATION}
            live = [v for v in live if key(v) in keep]
    survivors = {key(v) for v in live}
    out.ranking = (_rank([e for k, e in latest.items() if e is not None and k in survivors], sign)
                   + _rank([e for k, e in latest.items() if e is not None and k not in survivors], sign))
    if out.ranking:
        winner = out.ranking[0]
        out.tied = [e for e in out.ranking[1:] if separation(winner, e) <= SEPARATION]
    return out
