"""Run the models a config asks for, computing only what its outputs need.

Dependencies between outputs (paper equation in brackets):

    v_ex (1) -> phi (3), pf (2), r_ex (4)
    r_ex -> p_v (5) -> p_e (6) -> p_et (7) -> p_t (8)
    phi, p_t -> phi_t (9)

Asking for p_v runs no engagement and no bounce; asking for v_ex alone runs
no throw at all, and a capsule run builds no mesh.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from meshstaple import __version__
from meshstaple.errors import InputError
from meshstaple.model.estimate import Estimate, RunStats
from meshstaple.model.excluded_volume import (
    ExcludedVolume,
    excluded_radius,
    packing_density,
    packing_fraction,
)
from meshstaple.model.montecarlo import Budget
from meshstaple.model.notes import explain
from meshstaple.model.outputs import PICKUP_OUTPUTS, needed_stages
from meshstaple.particle.kinds import build_particle
from meshstaple.particle.particle import Particle
from meshstaple.schema import TARGET_RSE

if TYPE_CHECKING:
    from meshstaple.config import Config

__all__ = ["RunResult", "run_config", "run_particle", "expected_samples"]


@dataclass(frozen=True)
class RunResult:
    """Estimates of one design, with how they were obtained.

    Attributes
    ----------
    results : dict of str to Estimate
        The requested outputs, in the order asked.
    samples : int
        Monte Carlo samples over all stages.
    seed : int
    wall_s : float
        Wall time of the whole run [s].
    backend : str
    stages : dict of str to RunStats
        Per-stage bookkeeping (``v_ex``, ``tbt``).
    notes : tuple of str
        Anything the user must know (a time budget that ran out before the
        target precision, the placement rejection rate).
    extra : dict
        Diagnostics that are not outputs (rejection rate, estimator).
    """

    results: dict
    samples: int
    seed: int
    wall_s: float
    backend: str
    stages: dict
    notes: tuple = ()
    extra: dict = field(default_factory=dict)
    version: str = __version__

    def to_dict(self) -> dict:
        return {
            "results": {k: _json_estimate(e) for k, e in self.results.items()},
            "samples": self.samples,
            "seed": self.seed,
            "wall_s": self.wall_s,
            "backend": self.backend,
            "version": self.version,
            "stages": {k: {"samples": s.samples, "wall_s": s.wall_s, "stop": s.stop, "target_met": s.target_met}
                       for k, s in self.stages.items()},
            "notes": list(self.notes),
            "extra": self.extra,
        }


def _json_estimate(e: Estimate) -> dict:
    """An estimate as JSON; a value or stderr that is not finite is null (the run's notes say why)."""
    def number(x):
        return x if math.isfinite(x) else None

    return {"value": number(e.value), "stderr": number(e.stderr), "n_samples": e.n_samples}


def _stop_note(stage: str, stats, sampling) -> list[str]:
    """Why a stage stopped before its target, if it did."""
    if stats.target_met is not False:
        return []
    target = f"target_rse {sampling.target_rse:g}"
    if stats.stop == "time_budget":
        return [f"{stage}: time budget of {sampling.time_budget:g} s ended before {target}"]
    if stats.stop == "unreachable":
        return [f"{stage}: stopped after {stats.samples} samples: {target} cannot be met (no placement was "
                "accepted)"]
    return [f"{stage}: stopped at the cap sampling.samples = {sampling.samples} before {target} "
            "(raise sampling.samples to go further)"]


def _unused_notes(config: Config, vex, particle: Particle) -> list[str]:
    """Notes on keys the run sets but does not read, after ``auto`` has chosen the estimator and engine.

    The keys and where they act are declared once, in the ``APPLIES`` tables
    of :mod:`meshstaple.config.sections`; and the rqmc estimator draws at least
    one rotation per scramble, R x P points, whatever ``sampling.samples`` asks.
    """
    run = {"estimator": vex.estimator, "engine": vex.backend, "orientation": config.model.orientation,
           "section": "round" if particle.is_round else "not round"}
    notes = config.model.unused(run) + config.sampling.unused(run)
    sampling = config.sampling
    if vex.estimator == "rqmc" and vex.stats.samples > sampling.samples:  # the floor of run_scrambles
        floor = sampling.scrambles * sampling.rotation_points
        notes.append(f"sampling.samples: {sampling.samples} is below the rqmc estimator's smallest run, one "
                     f"rotation per scramble (R x P = {sampling.scrambles} x {sampling.rotation_points} = {floor}, "
                     f"sampling.scrambles x sampling.rotation_points); V_ex drew {vex.stats.samples} samples")
    return notes


def expected_samples(samples: int, rse: float, budget: Budget) -> int | None:
    """The samples a stage is expected to draw, for its ETA: the cap, or fewer where a target will stop it.

    With ``budget.target_rse``, the rse so far falls as 1/sqrt(n), so the
    target needs about n (rse / target)^2 samples (never fewer than drawn);
    None when neither a cap nor the rse says (a time budget alone).
    """
    total = budget.cap
    if budget.target_rse is not None and math.isfinite(rse) and rse > 0:
        total = min(total, max(samples, math.ceil(samples * (rse / budget.target_rse) ** 2)))
    return None if math.isinf(total) else int(total)


def _stage_progress(progress, stage: str, budget: Budget):
    """The (samples, rse) callback of one sampling stage, as ``progress(stage, samples, rse, total)``."""
    if progress is None:
        return None
    return lambda n, rse: progress(stage, n, rse, expected_samples(n, rse, budget))


def run_config(config: Config, progress=None) -> RunResult:
    """Build the config's particle and run :func:`run_particle` on it."""
    particle = build_particle(config.particle, config.base_dir)
    return run_particle(particle, config, progress=progress)


def run_particle(particle: Particle, config: Config, progress=None) -> RunResult:
    """Run the excluded-volume and throw-bounce-tangle models on a particle.

    Parameters
    ----------
    particle : Particle
    config : Config
        Model and sampling settings (the particle section is not read).
    progress : callable, optional
        ``progress(stage, samples, rse, total)`` after each chunk of the
        stages ``v_ex`` and ``tbt`` (``total``: :func:`expected_samples`), and
        ``progress("mesh pair", done, nan, total)``
        in triangles while the TBT stage's mesh pair is built
        (:func:`meshstaple.model.tbt.mesh_pair`; nothing on capsules or for
        a pair already built).

    Returns
    -------
    RunResult
    """
    t0 = time.perf_counter()
    model, sampling = config.model, config.sampling
    outputs = model.outputs
    picked = [o for o in outputs if o in PICKUP_OUTPUTS]
    if picked:
        raise InputError("model.outputs", f"{picked[0]} is made by the pick-up test: meshstaple pickup, or a "
                                          "meshstaple sweep")
    stages = needed_stages(outputs)
    helper = None
    if stages["throw"]:
        from meshstaple.model.aside import CompileAside
        from meshstaple.model.tbt import ThrowBounceTangle

        tbt = ThrowBounceTangle.from_spec(model, sampling)
        tbt.check(particle)  # bad readings fail before V_ex runs
        # on a first run, a second process compiles the stages aside_stages names while V_ex and the rest compile here
        helper = CompileAside(tbt.compile, particle, outputs, tbt.aside_stages(outputs))
    try:
        return _run_stages(particle, config, stages, helper, t0, progress)
    finally:
        if helper is not None:
            helper.close()


def _run_stages(particle: Particle, config: Config, stages: dict, helper, t0: float, progress) -> RunResult:
    """The stages of :func:`run_particle` (its checks done; ``t0``: its start, for the wall time)."""
    model, sampling = config.model, config.sampling
    outputs = model.outputs
    budget = Budget(sampling.samples, sampling.target_rse, sampling.time_budget, sampling.chunk)
    notes = []
    vex_model = ExcludedVolume(
        estimator=sampling.estimator,
        orientation=model.orientation,
        pancake_rule=model.pancake_rule,
        sampling_radius=model.sampling_radius,
        backend=sampling.backend,
        segments=sampling.segments,
        scrambles=sampling.scrambles,
        rotation_points=sampling.rotation_points,
    )
    vex = vex_model.run(particle, seed=sampling.seed, budget=budget, progress=_stage_progress(progress, "v_ex", budget))
    values: dict[str, Estimate] = {"v_ex": vex.v_ex}
    values["phi"] = packing_density(vex.v_ex, model.packing_constant, particle.reference_length)
    values["pf"] = packing_fraction(vex.v_ex, model.packing_constant, particle.volume) if "pf" in outputs else None
    values["r_ex"] = excluded_radius(vex.v_ex)
    run_stages: dict[str, RunStats] = {"v_ex": vex.stats}
    extra = {"v_ex_estimator": vex.estimator, "sampling_radius": vex.sampling_radius}
    samples = vex.stats.samples
    notes += _stop_note("v_ex", vex.stats, sampling)
    notes += _unused_notes(config, vex, particle)
    accepted = placements = None
    if stages["throw"]:
        from meshstaple.model.tbt import DIRECTOR_DRAWS, ThrowBounceTangle

        tbt = ThrowBounceTangle.from_spec(model, sampling)
        build_progress = (lambda done, total: progress("mesh pair", done, math.nan, total)) if progress else None
        # a spent time budget leaves the smallest one: the stage stops after its first chunk
        remaining = (None if sampling.time_budget is None
                     else max(sampling.time_budget - vex.stats.wall_s, math.ulp(0.0)))
        target = sampling.target_rse
        if target is not None and "phi_t" in outputs:
            # phi_t = phi p_t: leave room for phi's own error, so phi_t meets the target too
            target = max(math.sqrt(max(target**2 - values["phi"].rse ** 2, 0.25 * target**2)), TARGET_RSE.lo)
        tbt_budget = Budget(sampling.samples, target, remaining, sampling.tbt_chunk)
        res = tbt.run(
            particle,
            r_ex=values["r_ex"].value,
            seed=sampling.seed,
            budget=tbt_budget,
            outputs=outputs,
            progress=_stage_progress(progress, "tbt", tbt_budget),
            build_progress=build_progress,
            helper=helper,
        )
        values.update(res.probabilities)
        if "phi_t" in outputs:
            values["phi_t"] = res.density(values["phi"])
        run_stages["tbt"] = res.stats
        samples += res.stats.samples
        extra["rejection_rate"] = res.rejection_rate
        extra["placements_accepted"] = res.accepted
        if model.weighting == "placement":
            extra["undirected_fraction"] = res.undirected
            if res.undirected > 0:
                notes.append(f"weighting placement: {res.undirected:.2g} of accepted placements found no director "
                             f"in {DIRECTOR_DRAWS} draws (counted with Omega_e/Omega_v = 0; this bounds the bias "
                             f"of <Omega_e/Omega_v>)")
        notes += _stop_note("tbt", res.stats, sampling)
        accepted, placements = res.accepted, res.stats.samples
    results = {k: values[k] for k in outputs}
    notes += explain(results, values, accepted=accepted, placements=placements or 0, r_ex=values["r_ex"].value,
                     backend=vex.backend, segments=sampling.segments, has_nets=bool(particle.nets))
    return RunResult(
        results=results,
        samples=samples,
        seed=sampling.seed,
        wall_s=time.perf_counter() - t0,
        backend=vex.backend,
        stages=run_stages,
        notes=tuple(notes),
        extra=extra,
    )
