"""Particle designs: backbone, cross-section, catch nets and body frame."""

from meshstaple.particle.particle import CrossSection, Particle
from meshstaple.particle.factories import backbone, barbed_staple, sphere, staple, star, zshape

__all__ = [
    "CrossSection",
    "Particle",
    "backbone",
    "barbed_staple",
    "sphere",
    "staple",
    "star",
    "zshape",
]
