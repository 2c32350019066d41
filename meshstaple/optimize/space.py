"""From a point of the design space to a design that runs: constraints, seed, outputs.

A point is a mapping of the space's dotted keys to values. Its design is the
config's base design with those values set and validated again
(:func:`meshstaple.sweep.grid.design_config`), exactly as a sweep builds a
grid point. It is *infeasible*, and never evaluated, when

* a constraint of ``optimize.constraints`` (a sweep skip rule,
  :data:`meshstaple.config.sweep.FILTERS`) drops it, or
* the particle factory rejects it (a barb that does not fit).

A feasible design runs with the sweep's seed policy: its seed is
:func:`meshstaple.sweep.grid.design_seed` of the base seed
(``sampling.seed``) and the design's particle and model sections. The seed
therefore depends on the design alone, never on the trial number, the
sampler or the worker, so a trial's numbers equal those of
``meshstaple run`` on the design (written out by
:func:`Space.design`'s config).

Only the outputs the objective's stage produces are computed: the config's
outputs up to that stage, plus the objective (an objective ``v_ex`` runs no
throw-bounce-tangle model).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from meshstaple.config import FILTERS, Config, build_particle
from meshstaple.errors import InputError
from meshstaple.model.outputs import REGISTRY, STAGES
from meshstaple.sweep.grid import Design, design_config, design_seed

__all__ = ["Infeasible", "Space"]


@dataclass(frozen=True)
class Infeasible:
    """A point that is not evaluated.

    Attributes
    ----------
    rule : str
        The constraint that dropped it, or ``particle`` (rejected by the
        particle factory).
    reason : str
    """

    rule: str
    reason: str


class Space:
    """The design space of a config's ``optimize:`` section.

    Parameters
    ----------
    config : Config
        With an ``optimize`` section; its other sections are the base design,
        and its ``sampling`` section sets the exploration's (cheap) precision.
    """

    def __init__(self, config: Config):
        if config.optimize is None:
            raise InputError("optimize", "the config has no optimize section (optimize: {objective: phi_t, space: ...})")
        self.config = config
        self.spec = config.optimize
        self.dims = self.spec.space
        objective = self.spec.objective
        last = STAGES.index(REGISTRY[objective].stage)
        asked = [o for o in config.model.outputs
                 if REGISTRY[o].stage in STAGES and STAGES.index(REGISTRY[o].stage) <= last]
        self.outputs = tuple(dict.fromkeys([*asked, objective]))

    def distributions(self) -> dict:
        """Optuna distributions of the space, keyed by dotted key."""
        from optuna.distributions import FloatDistribution, IntDistribution

        return {d.key: (IntDistribution(int(d.low), int(d.high), log=d.log) if d.integer
                        else FloatDistribution(d.low, d.high, log=d.log)) for d in self.dims}

    def violates(self, values: dict) -> str | None:
        """The first constraint a point breaks, or None (no validation, no particle: fast)."""
        if not self.spec.constraints:
            return None
        sections = {"particle": {}, "model": {}}
        for key, value in values.items():
            section, _, leaf = key.partition(".")
            sections[section][leaf] = value
        changed = {name: replace(getattr(self.config, name), **body) for name, body in sections.items() if body}
        plain = replace(self.config, **changed)
        return next((name for name in self.spec.constraints if FILTERS[name](plain)), None)

    def design(self, values: dict, samples: int | None = None) -> Design | Infeasible:
        """The design of a point, ready to run, or why it is infeasible.

        Parameters
        ----------
        values : dict
            Dotted key -> value, one per dimension.
        samples : int, optional
            ``sampling.samples`` of the run, at a fixed count (no
            ``target_rse``, no ``time_budget``); default: the config's
            sampling section as it is.

        Returns
        -------
        Design or Infeasible
            The design's ``config`` has its derived seed and the outputs the
            objective needs; ``key`` is its config hash.
        """
        plain = design_config(self.config, values)
        rule = next((name for name in self.spec.constraints if FILTERS[name](plain)), None)
        if rule is not None:
            return Infeasible(rule, f"{rule}: dropped by the constraint")
        try:
            build_particle(plain.particle, plain.base_dir)
        except InputError as exc:
            return Infeasible("particle", str(exc))
        seed = design_seed(self.config.sampling.seed, plain)
        sampling = replace(plain.sampling, seed=seed)
        if samples is not None:
            sampling = replace(sampling, samples=int(samples), target_rse=None, time_budget=None)
        final = replace(plain, sampling=sampling, model=replace(plain.model, outputs=self.outputs))
        return Design(-1, tuple(values.items()), final, seed, final.hash())

    def to_unit(self, values: dict) -> list[float]:
        return [d.to_unit(values[d.key]) for d in self.dims]

    def from_unit(self, u) -> dict:
        out = {}
        for d, x in zip(self.dims, u):
            v = d.from_unit(min(max(float(x), 0.0), 1.0))
            out[d.key] = int(round(v)) if d.integer else min(max(v, d.low), d.high)
        return out
