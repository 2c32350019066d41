"""meshstaple: entanglement of staple-like particles from geometry alone.

Implements the excluded-volume and throw-bounce-tangle Monte Carlo models of
Sohn, Pezeshki and Barthelat (Eqs. 1-9) on exact capsule-chain geometry and
on watertight meshes.

>>> import meshstaple as ms
>>> p = ms.staple(crown=1.0, leg=0.5, angle=60, diameter=0.035)
>>> round(p.length, 6)
2.0
"""

__version__ = "0.1.0"

from meshstaple.config import Config, load_config
from meshstaple.errors import InputError
from meshstaple.model.estimate import Estimate
from meshstaple.particle import CrossSection, Particle, backbone, barbed_staple, sphere, staple, star, zshape

__all__ = [
    "__version__",
    "Config",
    "CrossSection",
    "Estimate",
    "InputError",
    "Particle",
    "backbone",
    "barbed_staple",
    "load_config",
    "sphere",
    "staple",
    "star",
    "zshape",
]
