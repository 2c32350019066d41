"""Monte Carlo drivers: reproducible streams, stopping rules, progress.

:func:`run_chunks` (pseudo-random Monte Carlo): samples are drawn in chunks
of a fixed size; chunk c uses the key of the SeedSequence child (stream, c)
of the run's seed. A run therefore gives the same numbers for the same seed,
chunk size and sample count on any number of threads or processes. Runs stop
at a fixed sample count, at a target relative standard error, or when a time
budget is spent, whichever comes first (checked between chunks).

:func:`run_scrambles` (randomised quasi-Monte Carlo): R independently
scrambled Sobol sequences, scramble r drawn from the SeedSequence child
(stream, SCRAMBLES, r) of the seed. Each scramble's estimate is the mean of
its values; the run's estimate is the mean of the R replicate estimates and
its standard error their standard deviation over sqrt(R). Every scramble is
extended in rounds that double its length, under the same stopping rules
(checked between rounds). Prefixes of a Sobol sequence whose length is not
a power of two are still unbiased, only less balanced.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numba
import numpy as np

from meshstaple._kernels import sobol
from meshstaple._kernels.sampling import chunk_key
from meshstaple._kernels.sums import moment_sums
from meshstaple.model.estimate import RunStats
from meshstaple.schema import CHUNK, SAMPLES, TARGET_RSE, TIME_BUDGET, Maybe

__all__ = ["Budget", "Accumulator", "run_chunks", "Replicates", "run_scrambles"]

MIN_CHUNKS_FOR_TARGET = 4
DEFAULT_SAMPLES = 200000
SCRAMBLES = 0x5C  # spawn-key tag of the scrambles, apart from the chunk keys (stream, c)
FIRST_ROWS = 32  # points of each scramble in the first round of run_scrambles


# Budget's arguments and the rules of the sampling keys they mirror
_RULES = (("samples", Maybe(SAMPLES)), ("target_rse", Maybe(TARGET_RSE)), ("time_budget", Maybe(TIME_BUDGET)),
          ("chunk", CHUNK))


@dataclass(frozen=True)
class Budget:
    """When to stop sampling.

    Attributes
    ----------
    samples : int, optional
        Sample count; with ``target_rse`` or ``time_budget``, the cap (a run
        that reaches it before its target stops with ``target_met`` False).
        Unset: :data:`DEFAULT_SAMPLES` without a target, no cap with one.
    target_rse : float, optional
        Stop once every tracked estimate has this relative standard error.
    time_budget : float, optional
        Stop when this many seconds are spent [s].
    chunk : int
        Samples per chunk (part of what makes a run reproducible).

    Raises
    ------
    InputError
        Keyed by ``Budget.<argument>``: a value the rule of its ``sampling``
        key refuses (:data:`~meshstaple.schema.SAMPLES`,
        :data:`~meshstaple.schema.TARGET_RSE`,
        :data:`~meshstaple.schema.TIME_BUDGET`,
        :data:`~meshstaple.schema.CHUNK`).
    """

    samples: int | None = None
    target_rse: float | None = None
    time_budget: float | None = None
    chunk: int = 65536

    def __post_init__(self):
        for name, rule in _RULES:
            object.__setattr__(self, name, rule(f"Budget.{name}", getattr(self, name)))

    @property
    def cap(self) -> float:
        """The most samples the run may draw."""
        if self.samples is not None:
            return self.samples
        return math.inf if self.target_rse is not None else DEFAULT_SAMPLES

    @property
    def unmet(self) -> bool | None:
        """``target_met`` of a run that stops before its target: False with a target, None without one."""
        return False if self.target_rse is not None else None

    def spent(self, t0: float) -> bool:
        """Whether the time budget is spent since ``t0``, a :func:`time.perf_counter` reading."""
        return self.time_budget is not None and time.perf_counter() - t0 >= self.time_budget


def _tell(progress, observer, state, current: float, t0: float) -> None:
    """Report a finished chunk or round: ``progress(state.n, current)``, ``observer(state, seconds since t0)``."""
    if progress is not None:
        progress(state.n, current)
    if observer is not None:
        observer(state, time.perf_counter() - t0)


class Accumulator:
    """Running sums of per-sample vectors: means, covariances, counts."""

    def __init__(self, width: int):
        self.n = 0
        self.s1 = np.zeros(width)
        self.s2 = np.zeros((width, width))

    def add(self, values: np.ndarray) -> None:
        values = np.ascontiguousarray(values, dtype=np.float64).reshape(len(values), -1)
        s1, s2 = moment_sums(values)  # one order of summation on any machine (no BLAS threads)
        self.n += len(values)
        self.s1 += s1
        self.s2 += s2

    @property
    def mean(self) -> np.ndarray:
        return self.s1 / max(self.n, 1)

    @property
    def covariance_of_mean(self) -> np.ndarray:
        """Covariance matrix of the sample means."""
        if self.n < 2:
            return np.full_like(self.s2, math.inf)
        m = self.mean
        cov = (self.s2 - self.n * np.outer(m, m)) / (self.n - 1)
        return cov / self.n


def run_chunks(
    kernel: Callable[[np.uint64, int], np.ndarray],
    width: int,
    seed: int,
    budget: Budget,
    rse: Callable[[Accumulator], float] | None = None,
    stream: int = 0,
    progress: Callable[[int, float], None] | None = None,
    observer: Callable[[Accumulator, float], None] | None = None,
    unreachable: Callable[[Accumulator], bool] | None = None,
) -> tuple[Accumulator, RunStats]:
    """Run ``kernel(key, n) -> (n, width)`` over chunks until a stopping rule holds.

    Parameters
    ----------
    kernel : callable
        Computes the per-sample values of one chunk from its key.
    width : int
        Number of values per sample.
    seed : int
    budget : Budget
    rse : callable, optional
        The worst relative standard error of the run's estimates, from the
        accumulator; required with ``budget.target_rse``.
    stream : int
        Separates the random streams of different stages of one run.
    progress : callable, optional
        Called with (0, nan) before the first chunk (a stage's start) and
        after each chunk with (samples done, current rse).
    observer : callable, optional
        Called after each chunk with (accumulator, seconds elapsed), to trace
        the estimate against run time.
    unreachable : callable, optional
        With a target, asked after :data:`MIN_CHUNKS_FOR_TARGET` chunks:
        True when the samples so far show that the target cannot be met (the
        run then stops with ``stop="unreachable"``).
    """
    acc = Accumulator(width)
    t0 = time.perf_counter()
    if progress is not None:
        progress(0, math.nan)
    chunk = 0
    stop = "samples"
    target_met = None
    while True:
        n = int(min(budget.chunk, budget.cap - acc.n))
        if n <= 0:
            target_met = budget.unmet
            break
        acc.add(kernel(chunk_key(seed, chunk, stream), n))
        chunk += 1
        current = rse(acc) if rse is not None else math.nan
        _tell(progress, observer, acc, current, t0)
        if budget.target_rse is not None and chunk >= MIN_CHUNKS_FOR_TARGET:
            if current <= budget.target_rse:
                stop, target_met = "target_rse", True
                break
            if unreachable is not None and unreachable(acc):
                stop, target_met = "unreachable", False
                break
        if budget.spent(t0):
            stop, target_met = "time_budget", budget.unmet
            break
    return acc, RunStats(acc.n, seed, time.perf_counter() - t0, stop, target_met)


class Replicates:
    """Running per-scramble sums of a randomised quasi-Monte Carlo run.

    Attributes
    ----------
    sums : (R,) float
        Sum of each scramble's values.
    rows : int
        Points of every scramble so far (the same for all).
    samples_per_row : int
        Samples behind one value (points per rotation, for V_ex).
    """

    def __init__(self, scrambles: int, samples_per_row: int = 1):
        self.sums = np.zeros(scrambles)
        self.rows = 0
        self.samples_per_row = samples_per_row

    def add(self, values: np.ndarray) -> None:
        """Add one round: (R, n) values, n more points of every scramble."""
        self.sums += values.sum(axis=1)
        self.rows += values.shape[1]

    @property
    def n(self) -> int:
        """Samples: scrambles x rows x samples per row."""
        return len(self.sums) * self.rows * self.samples_per_row

    @property
    def means(self) -> np.ndarray:
        """(R,) replicate estimates."""
        return self.sums / max(self.rows, 1)

    @property
    def mean(self) -> float:
        return float(self.means.mean())

    @property
    def stderr(self) -> float:
        """Standard deviation of the replicate estimates over sqrt(R)."""
        return float(self.means.std(ddof=1) / math.sqrt(len(self.sums)))

    @property
    def rse(self) -> float:
        m = self.mean
        return self.stderr / abs(m) if m != 0 else math.inf


def scramble_set(seed: int, stream: int, scrambles: int, dims: int) -> tuple[np.ndarray, np.ndarray]:
    """Scrambled Sobol generators of a run: (R, dims, DIGITS) columns and (R, dims) shifts.

    Scramble r comes from the SeedSequence child (stream, SCRAMBLES, r) of ``seed``.
    """
    base = sobol.generator_columns(dims)
    parent = np.random.SeedSequence(int(seed), spawn_key=(int(stream), SCRAMBLES))
    pairs = [sobol.scramble(base, np.random.default_rng(child)) for child in parent.spawn(scrambles)]
    return np.stack([c for c, _ in pairs]), np.stack([s for _, s in pairs])


def run_scrambles(
    kernel: Callable[[np.ndarray, np.ndarray, int, int], np.ndarray],
    dims: int,
    seed: int,
    budget: Budget,
    scrambles: int = 16,
    samples_per_row: int = 1,
    stream: int = 0,
    progress: Callable[[int, float], None] | None = None,
    observer: Callable[[Replicates, float], None] | None = None,
) -> tuple[Replicates, RunStats]:
    """Run ``kernel(columns, shifts, start, count) -> (R, count)`` in doubling rounds.

    Parameters
    ----------
    kernel : callable
        Values at points start..start+count-1 of the scrambles whose
        generators (rows of :func:`scramble_set`) it is given. It must
        release the GIL: groups of scrambles run on ``numba.get_num_threads()``
        threads. Each value depends only on its scramble and index, so the
        numbers do not depend on the thread count.
    dims : int
        Dimensions of a point.
    seed : int
    budget : Budget
        ``samples`` caps the samples (with a target too), counted as
        R x points x ``samples_per_row`` and rounded down to a multiple of
        R x ``samples_per_row`` (at least one point per scramble).
        ``target_rse`` and ``time_budget`` stop the run between rounds. With a
        target, a round is shortened to the points that the target needs if
        the error falls as 1/sqrt(n) (at least an eighth of the length so
        far); a round that the time left cannot hold (at the last round's
        rate) is shortened to fit, or not started. ``chunk`` is not used.
    scrambles : int
        R, the number of independent scrambles (replicates).
    samples_per_row : int
        Samples behind one value, for the count.
    stream : int
    progress, observer : callable, optional
        Called after each round with (samples, rse) (and with (0, nan)
        before the first), and with (replicates, seconds elapsed).
    """
    columns, shifts = scramble_set(seed, stream, scrambles, dims)
    reps = Replicates(scrambles, samples_per_row)
    threads = max(1, min(numba.get_num_threads(), scrambles))
    groups = np.array_split(np.arange(scrambles), threads)
    pool = ThreadPoolExecutor(threads) if threads > 1 else None

    def evaluate(start, count):
        if pool is None:
            return kernel(columns, shifts, start, count)
        parts = pool.map(lambda g: kernel(columns[g[0]:g[-1] + 1], shifts[g[0]:g[-1] + 1], start, count), groups)
        return np.concatenate(list(parts))

    cap = int(min(2**sobol.DIGITS, max(budget.cap // (scrambles * samples_per_row), 1)))
    t0 = time.perf_counter()
    if progress is not None:
        progress(0, math.nan)
    stop = "samples"
    target_met = None
    per_row = None
    try:
        while True:
            n = min(reps.rows or FIRST_ROWS, cap - reps.rows)
            if reps.rows and budget.target_rse is not None and math.isfinite(reps.rse):
                # the points the target needs at the 1/n rate of Monte Carlo (quasi-Monte Carlo does no worse)
                need = math.ceil(reps.rows * (1.05 * (reps.rse / budget.target_rse) ** 2 - 1.0))
                n = min(n, max(need, reps.rows // 8, 1))
            if n <= 0:
                break
            if budget.time_budget is not None and per_row is not None:
                n = min(n, int((budget.time_budget - (time.perf_counter() - t0)) / per_row))
                if n < 1:
                    stop, target_met = "time_budget", budget.unmet
                    break
            t_round = time.perf_counter()
            reps.add(evaluate(reps.rows, n))
            per_row = (time.perf_counter() - t_round) / n
            current = reps.rse
            _tell(progress, observer, reps, current, t0)
            if budget.target_rse is not None and current <= budget.target_rse:
                stop, target_met = "target_rse", True
                break
            if budget.spent(t0):
                stop, target_met = "time_budget", budget.unmet
                break
    finally:
        if pool is not None:
            pool.shutdown()
    if stop == "samples" and budget.target_rse is not None:
        target_met = False  # the sample cap (or the sequences' 2^DIGITS points) came first
    return reps, RunStats(reps.n, seed, time.perf_counter() - t0, stop, target_met)
