"""A chunked Monte Carlo driver: reproducible streams, stopping rules, progress.

Samples are drawn in chunks of a fixed size; chunk c uses the key of the
SeedSequence child (stream, c) of the run's seed. A run therefore gives the
same numbers for the same seed, chunk size and sample count on any number of
threads or processes. Runs stop at a fixed sample count, at a target relative
standard error, or when a time budget is spent, whichever comes first
(checked between chunks).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from meshstaple._kernels.sampling import chunk_key
from meshstaple.model.estimate import RunStats

__all__ = ["Budget", "Accumulator", "run_chunks"]

MIN_CHUNKS_FOR_TARGET = 4


@dataclass(frozen=True)
class Budget:
    """When to stop sampling.

    Attributes
    ----------
    samples : int
        Sample count when no ``target_rse`` is set.
    target_rse : float, optional
        Stop once every tracked estimate has this relative standard error.
    time_budget : float, optional
        Stop when this many seconds are spent [s].
    chunk : int
        Samples per chunk (part of what makes a run reproducible).
    """

    samples: int = 200000
    target_rse: float | None = None
    time_budget: float | None = None
    chunk: int = 65536


class Accumulator:
    """Running sums of per-sample vectors: means, covariances, counts."""

    def __init__(self, width: int):
        self.n = 0
        self.s1 = np.zeros(width)
        self.s2 = np.zeros((width, width))

    def add(self, values: np.ndarray) -> None:
        values = np.asarray(values, dtype=np.float64).reshape(len(values), -1)
        self.n += len(values)
        self.s1 += values.sum(axis=0)
        self.s2 += values.T @ values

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
        Called after each chunk with (samples done, current rse).
    observer : callable, optional
        Called after each chunk with (accumulator, seconds elapsed), to trace
        the estimate against run time.
    """
    acc = Accumulator(width)
    t0 = time.perf_counter()
    chunk = 0
    stop = "samples"
    target_met = None
    while True:
        if budget.target_rse is None:
            n = min(budget.chunk, budget.samples - acc.n)
            if n <= 0:
                break
        else:
            n = budget.chunk
        acc.add(kernel(chunk_key(seed, chunk, stream), n))
        chunk += 1
        current = rse(acc) if rse is not None else math.nan
        if progress is not None:
            progress(acc.n, current)
        if observer is not None:
            observer(acc, time.perf_counter() - t0)
        if budget.target_rse is not None and chunk >= MIN_CHUNKS_FOR_TARGET and current <= budget.target_rse:
            stop, target_met = "target_rse", True
            break
        if budget.time_budget is not None and time.perf_counter() - t0 >= budget.time_budget:
            stop = "time_budget"
            target_met = False if budget.target_rse is not None else None
            break
    return acc, RunStats(acc.n, seed, time.perf_counter() - t0, stop, target_met)
