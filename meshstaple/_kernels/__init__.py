"""Compiled (numba) kernels: arrays in, arrays out; no objects, no I/O.

All numba code of meshstaple lives in this package.
"""
