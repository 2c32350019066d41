"""Estimates with standard errors, and the bookkeeping of a Monte Carlo run."""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["Estimate", "RunStats"]


@dataclass(frozen=True)
class Estimate:
    """A Monte Carlo estimate.

    Attributes
    ----------
    value : float
    stderr : float
        Standard error of ``value`` (one standard deviation of its sampling
        distribution).
    n_samples : int
        Number of Monte Carlo samples behind it.
    """

    value: float
    stderr: float
    n_samples: int

    @property
    def rse(self) -> float:
        """Relative standard error, stderr / |value| (inf when value is 0)."""
        return self.stderr / abs(self.value) if self.value != 0 else math.inf

    def z(self, exact: float) -> float:
        """z-score of ``exact`` against this estimate."""
        if self.stderr == 0:
            return 0.0 if self.value == exact else math.copysign(math.inf, self.value - exact)
        return (self.value - exact) / self.stderr

    def to_dict(self) -> dict:
        return {"value": self.value, "stderr": self.stderr, "n_samples": self.n_samples}

    def __format__(self, spec: str) -> str:
        spec = spec or ".6g"
        return f"{self.value:{spec}} ± {self.stderr:.2g}"


@dataclass(frozen=True)
class RunStats:
    """How a Monte Carlo stage was run.

    Attributes
    ----------
    samples : int
    seed : int
    wall_s : float
        Wall time [s].
    stop : str
        Why it stopped: ``samples``, ``target_rse``, ``time_budget`` or
        ``unreachable`` (the target cannot be met, see the run's notes).
    target_met : bool or None
        Whether ``target_rse`` was reached (None when no target was set).
    """

    samples: int
    seed: int
    wall_s: float
    stop: str
    target_met: bool | None = None

    @property
    def rate(self) -> float:
        """Samples per second."""
        return self.samples / self.wall_s if self.wall_s > 0 else math.inf
