"""Error against run time: the convergence report of ``meshstaple convergence``.

For each estimator, backend and mesh resolution that applies to a design, the
excluded volume is traced chunk by chunk: estimate and standard error against
wall time. Derived outputs (phi, pf, r_ex, Eqs. 2-4) are exact transforms of
V_ex and share its relative error. Where the design has a closed form (a
single straight rod: Onsager's isotropic value) |estimate - exact| is shown;
otherwise the most precise capsule-backend curve is the reference, and a
mesh curve's distance to it shows the mesh bias.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from meshstaple.errors import InputError
from meshstaple.model.excluded_volume import ExcludedVolume
from meshstaple.model.montecarlo import Budget
from meshstaple.particle.kinds import build_particle
from meshstaple.particle.particle import Particle
from meshstaple.schema import TARGET_RSE, TIME_BUDGET

if TYPE_CHECKING:
    from meshstaple.config import Config

__all__ = ["Curve", "ConvergenceReport", "convergence_report", "exact_v_ex"]


@dataclass
class Curve:
    """One traced run: (seconds, value, stderr, samples) after each chunk."""

    estimator: str
    backend: str
    segments: int | None
    times: list = field(default_factory=list)
    values: list = field(default_factory=list)
    stderrs: list = field(default_factory=list)
    samples: list = field(default_factory=list)

    @property
    def label(self) -> str:
        mesh = f", n={self.segments}" if self.backend == "mesh" else ""
        return f"{self.estimator}/{self.backend}{mesh}"


@dataclass
class ConvergenceReport:
    """Curves of V_ex against wall time, with an exact or reference value; every curve runs from ``seed``."""

    design: str
    curves: list
    exact: float | None
    reference: float | None
    reference_label: str
    seed: int | None = None

    def mesh_bias(self, curve: Curve) -> float | None:
        """Mesh minus capsule plain estimate at the same sample count.

        Both curves use the same seed and chunks, so their first samples are
        the same placements (common random numbers): the difference isolates
        the mesh's geometric bias from sampling noise.
        """
        plain = next((c for c in self.curves if c.estimator == "plain" and c.backend == "capsule"), None)
        if curve.backend != "mesh" or plain is None:
            return None
        common = sorted(set(curve.samples) & set(plain.samples))
        if not common:
            return None
        n = common[-1]
        return curve.values[curve.samples.index(n)] - plain.values[plain.samples.index(n)]

    def table(self) -> str:
        """The last point of every curve: seed, wall time, samples, V_ex, stderr, rse, |err|, figure of merit
        1/(rse^2 t) and mesh bias, one line each."""
        target = self.exact if self.exact is not None else self.reference
        name = "exact" if self.exact is not None else f"ref ({self.reference_label})"
        lines = [f"convergence of v_ex for {self.design}; |err| against {name} = {target:.8g}",
                 f"{'curve':<24} {'seed':>6} {'wall s':>8} {'samples':>10} {'v_ex':>12} {'stderr':>10} {'rse':>9} "
                 f"{'|err|':>10} {'FOM':>10} {'mesh bias':>10}"]
        for c in self.curves:
            if not c.times:
                continue
            t, v, s, n = c.times[-1], c.values[-1], c.stderrs[-1], c.samples[-1]
            rse = s / v if v else math.inf
            fom = 1.0 / (rse * rse * t) if rse > 0 and t > 0 else math.inf
            bias = self.mesh_bias(c)
            bias_text = "" if bias is None else f"{bias:+.2e}"
            lines.append(f"{c.label:<24} {self.seed!s:>6} {t:>8.2f} {n:>10} {v:>12.6g} {s:>10.2g} {rse:>9.2e} "
                         f"{abs(v - target):>10.2g} {fom:>10.3g} {bias_text:>10}")
        lines.append("mesh bias: mesh minus capsule plain estimate on the same placements (common random numbers)")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """The report as JSON-ready data: the design, seed, exact and reference values, and every curve's
        points (wall time, value, stderr, samples) with its seed and mesh bias."""
        return {
            "design": self.design,
            "seed": self.seed,
            "exact": self.exact,
            "reference": self.reference,
            "reference_label": self.reference_label,
            "curves": [
                {"estimator": c.estimator, "backend": c.backend, "segments": c.segments, "seed": self.seed,
                 "wall_s": c.times, "value": c.values, "stderr": c.stderrs, "samples": c.samples,
                 "mesh_bias": self.mesh_bias(c)}
                for c in self.curves
            ],
        }


def exact_v_ex(particle: Particle, orientation: str) -> float | None:
    """Closed-form isotropic V_ex where one exists (a single straight segment)."""
    if orientation != "isotropic" or not particle.is_round or len(particle.segments) != 1:
        return None
    length = float(particle.segment_lengths[0])
    d = particle.cross_section.a
    return 4 * math.pi / 3 * d**3 + 2 * math.pi * d * d * length + math.pi / 2 * d * length * length


def convergence_report(
    config: Config,
    estimators: list[str] = ("rqmc", "union", "plain"),
    backends: list[str] = ("capsule",),
    segments: list[int] = (16, 32, 64),
    budget: float = 20.0,
) -> ConvergenceReport:
    """Trace V_ex against wall time for each applicable combination.

    Parameters
    ----------
    config : Config
    estimators : list of {"rqmc", "union", "plain"}
    backends : list of {"capsule", "mesh"}
    segments : list of int
        Mesh resolutions (mesh backend only).
    budget : float
        Seconds per curve [s], in (0, 1e9] (the rule of ``sampling.time_budget``).
    """
    budget = TIME_BUDGET("--budget", budget)
    particle = build_particle(config.particle, config.base_dir)
    model, sampling = config.model, config.sampling
    combos = []
    for backend in backends:
        if backend == "capsule" and not particle.is_round:
            continue
        for est in estimators:
            if est in ("rqmc", "union") and backend != "capsule":
                continue
            for n in (segments if backend == "mesh" else [None]):
                combos.append((est, backend, n))
    if not combos:
        raise InputError("--backends", "no estimator and backend combination applies to this particle")
    curves = []
    for est, backend, n in combos:
        curve = Curve(est, backend, n)

        def observe(e, t, c=curve):
            c.times.append(t)
            c.values.append(e.value)
            c.stderrs.append(e.stderr)
            c.samples.append(e.n_samples)

        ev = ExcludedVolume(estimator=est, orientation=model.orientation, pancake_rule=model.pancake_rule,
                            sampling_radius=model.sampling_radius, backend=backend, segments=n or 32)
        ev.run(particle, seed=sampling.seed, budget=Budget(samples=1024, chunk=1024))  # compile outside the trace
        never_met = TARGET_RSE.lo  # the curve runs for its whole time budget
        ev.run(particle, seed=sampling.seed, budget=Budget(target_rse=never_met, time_budget=budget,
                                                           chunk=min(sampling.chunk, 8192)), observer=observe)
        curves.append(curve)
    exact = exact_v_ex(particle, model.orientation)
    capsule = [c for c in curves if c.backend == "capsule" and c.values]
    best = min(capsule or curves, key=lambda c: c.stderrs[-1])
    return ConvergenceReport(config.name, curves, exact, best.values[-1], best.label, seed=sampling.seed)
