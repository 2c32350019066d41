"""The ``model`` and ``sampling`` sections: one declared field per key.

Each key is one line: its default, its rule and what it means (see
:func:`meshstaple.schema.key`); docs/config.md is generated from these
lines. Adding a model option is adding one line to :class:`ModelSpec`.

Keys marked ``stream=True`` change the random numbers a run draws without
changing the model (see docs/config.md, "Random streams").

``APPLIES``, beside each section's keys, is the one table of the keys that
act only under some estimators, engines or orientations: a run that sets
one in vain says so in a note (:meth:`~meshstaple.schema.Section.unused`,
docs/config.md, "Keys that act only in some runs").
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from meshstaple.model.outputs import MODEL_OUTPUTS, OUTPUTS
from meshstaple.schema import (CHUNK, MAX_SEED, SAMPLES, SEGMENTS, TARGET_RSE, TIME_BUDGET, Angle, Choice, Choices,
                               Count, Length, Maybe, PowerOfTwo, Section, key, only)

__all__ = ["ModelSpec", "SamplingSpec", "MAX_DIRECTIONS"]

MAX_DIRECTIONS = 1024


@dataclass(frozen=True)
class ModelSpec(Section):
    """Model options. See docs/model.md for the choices behind each."""

    SECTION = "model"

    orientation: str = key("isotropic", Choice(("isotropic", "pancake", "euler")),
                           "orientations of both particles: uniform, or resting flat (Sec. 6); euler: uniform "
                           "Euler angles (an implementation hypothesis, V_ex and placements alike)")
    pancake_rule: str = key("symmetric", Choice(("symmetric", "minimum")),
                            "which rests pancaking allows (meshstaple.particle.orient)")
    packing_constant: float = key(11.5, Length(unit="1"), "C of Eqs. 2-3")
    outputs: tuple[str, ...] = key(MODEL_OUTPUTS, Choices(OUTPUTS), "what to estimate; only what these need runs "
                                   "(default every model output; pickup_*, the pick-up test of the pickup: "
                                   "section, only when named)")
    sampling_radius: float | None = key(None, Maybe(Length()),
                                        "placement ball of the plain V_ex estimator; default the sum of "
                                        "bounding radii")
    placement_centre: str = key("box", Choice(("centroid", "box", "crown", "vertex_mean")),
                                "the point of each particle the R_ex sphere joins (Eq. 4)")
    placement: str = key("area", Choice(("area", "polar")),
                         "placement point area-uniform on the R_ex sphere, or uniform in its angles (hypothesis)")
    weighting: str = key("throw", Choice(("throw", "placement")),
                         "Eq. 6 averaged over throws, or over placements as printed")
    crossing: str = key("centreline", Choice(("centreline", "surface")),
                        "a branch crosses a net with its centreline, or as the solid wire (Eq. 6)")
    throw_limit: str = key("none", Choice(("none", "r_ex")), "a throw hits only within this distance (Eq. 5)")
    bounce: str = key("normal_cone", Choice(("hemisphere", "reflection_cone", "normal_cone")),
                      "Omega_b, the bounce sector (Eq. 7)")
    bounce_cone: float = key(45.0, Angle(), "half-angle of the reflection and normal cones")
    trap: str = key("sector", Choice(("blocked", "corner", "wedged", "sector")), "Omega_t, the trap rule (Eq. 7)")

    APPLIES: ClassVar[dict] = {
        "pancake_rule": only("with orientation pancake", orientation=("pancake",)),
        "sampling_radius": only("by the plain estimator", estimator=("plain",)),
    }


@dataclass(frozen=True)
class SamplingSpec(Section):
    """How many samples, from which seed, on which engine."""

    SECTION = "sampling"

    samples: int = key(200000, SAMPLES, "samples per stage, the cap when a target is set")
    seed: int = key(1, Count(0, MAX_SEED, "seeds are stored as 64-bit integers"), "the run's only source of "
                    "randomness", stream=True)
    backend: str = key("auto", Choice(("auto", "capsule", "mesh")),
                       "geometry engine; auto is capsule for round sections, mesh otherwise")
    estimator: str = key("auto", Choice(("auto", "rqmc", "union", "plain")),
                         "V_ex estimator; auto is rqmc on the capsule engine, plain otherwise")
    scrambles: int = key(16, Count(16, 4096, "independent scrambles of the rqmc estimator"),
                         "R, the rqmc estimator's independent scrambles (its error bar)", stream=True)
    rotation_points: int = key(16, PowerOfTwo(1, 1024), "P, rqmc points per rotation", stream=True)
    target_rse: float | None = key(None, Maybe(TARGET_RSE), "stop once every estimate has this relative standard error")
    time_budget: float | None = key(None, Maybe(TIME_BUDGET), "stop after this many seconds")
    directions: int = key(1, Count(1, MAX_DIRECTIONS, "throw directions per placement"),
                          "K throw directions per placement (1: one uniform direction)")
    segments: int = key(32, SEGMENTS, "circular segments of the meshes of the mesh engine")
    mesh_normals: str = key("wire", Choice(("wire", "facets")), "mesh engine's contact normal on a round design: "
                            "the round wire's or the facet's")
    chunk: int = key(65536, CHUNK, "V_ex samples per chunk", stream=True)
    tbt_chunk: int = key(4096, CHUNK, "throw-bounce-tangle placements per chunk", stream=True)

    APPLIES: ClassVar[dict] = {
        "scrambles": only("by the rqmc estimator", estimator=("rqmc",)),
        "rotation_points": only("by the rqmc estimator", estimator=("rqmc",)),
        "segments": only("by the mesh engine", engine=("mesh",)),
        "mesh_normals": only("by the mesh engine on a round design", engine=("mesh",), section=("round",)),
        "chunk": only("by the plain and union estimators", estimator=("plain", "union")),
    }
