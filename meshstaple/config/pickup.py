"""The ``pickup:`` section of a config: the virtual pick-up test (``meshstaple pickup``).

.. code-block:: yaml

    pickup:
      particles: 1000          # N poured into the container (the paper's bundles)
      bundles: 3               # independent bundles: the error bar of the fraction
      seed: 1
      container_diameter: 6.3  # cylinder diameter in units of l (the paper's cone base)
      tool: three_staples      # three_staples | none (a pour only, for densities)
      tool_height: 0.1         # lowest tool crown above the floor [l]
      handle_radius: 0.1       # the tool's handle [l]
      settle: 1000             # downward moves of each particle after it lands
      sweeps: 50               # sedimentation Monte Carlo sweeps of the whole bundle
      temperature: 0.02        # start of the annealing [weight x l]
      step: 0.2                # largest translation of one move [l]

Lengths are in units of the particle's reference length l. The section is
not part of a design's identity (it leaves :meth:`Config.hash` alone). See
docs/pickup.md for what each choice means.
"""

from __future__ import annotations

from dataclasses import dataclass

from meshstaple.schema import MAX_SEED, Choice, Count, Length, Real, Section, key

__all__ = ["PickupSpec", "TOOLS", "MAX_PARTICLES"]

TOOLS = ("three_staples", "none")
MAX_PARTICLES = 100_000


@dataclass(frozen=True)
class PickupSpec(Section):
    """The virtual pick-up test: pour, link, lift (docs/pickup.md)."""

    SECTION = "pickup"

    particles: int = key(1000, Count(1, MAX_PARTICLES, "particles held in one bundle's arrays"),
                         "N, particles poured per bundle")
    bundles: int = key(3, Count(1, 1000, "bundles per run"), "independent bundles (the fraction's error bar)")
    seed: int = key(1, Count(0, MAX_SEED, "seeds are stored as 64-bit integers"), "seed of bundle 0; bundle k "
                    "uses stream k of it", stream=True)
    container_diameter: float = key(6.3, Length(unit="l"), "diameter of the cylindrical container [l]")
    tool: str = key("three_staples", Choice(TOOLS), "the pick-up tool, or none (a pour only)")
    tool_height: float = key(0.1, Real(0.0, 1e6, unit="l"), "lowest tool crown above the floor [l]")
    handle_radius: float = key(0.1, Length(unit="l"), "radius of the tool's handle [l]")
    settle: int = key(1000, Count(0, 10**7, "moves of one particle"), "downward moves of each particle after it "
                      "lands")
    sweeps: int = key(50, Count(0, 10**7, "sweeps of one pour"), "sedimentation Monte Carlo sweeps of the bundle")
    temperature: float = key(0.02, Real(0.0, 1e6, unit="weight x l"), "annealing start temperature")
    step: float = key(0.2, Real(0.0, 1.0, open_lo=True, unit="l"), "largest translation of one move [l]")
