"""Compiled (numba) kernels: arrays in, arrays out; no objects, no I/O.

All numba code of meshstaple lives in this package. Its kernels are cached
on disk, and a change to any of its files recompiles all of them
(:mod:`meshstaple._kernels.cache`).
"""

from pathlib import Path

from meshstaple._kernels.cache import stamp_package

stamp_package(Path(__file__).parent)
