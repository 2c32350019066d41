"""Collision engines: exact capsule-chain kernels and a python-fcl mesh backend."""
