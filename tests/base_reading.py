"""The first implementation's definitions of Eqs. 5-7 (``base`` in docs/readings.md), named explicitly.

Tests written for those definitions keep their meaning whatever the defaults are.
"""

from meshstaple.model.tbt import ThrowBounceTangle

BASE = {"bounce": "hemisphere", "trap": "blocked", "placement_centre": "centroid"}


def base_model(**options) -> ThrowBounceTangle:
    """``ThrowBounceTangle`` with the base reading, ``options`` on top."""
    return ThrowBounceTangle(**{**BASE, **options})
