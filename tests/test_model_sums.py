"""Same samples, same bits: the Monte Carlo sums do not depend on the BLAS thread count (Dask = local)."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from meshstaple._kernels.sums import moment_sums

ROOT = Path(__file__).resolve().parents[1]

PROBE = """
import numpy as np
from meshstaple.model.montecarlo import Accumulator
rng = np.random.default_rng(7)
acc = Accumulator(12)
for _ in range(3):
    acc.add((rng.random((40000, 12)) < 0.3) * rng.random((40000, 12)))
print(acc.s1.tobytes().hex(), acc.covariance_of_mean.tobytes().hex())
"""


def test_moment_sums_run_in_sample_order():
    rng = np.random.default_rng(3)
    v = rng.random((50, 3)) * (rng.random((50, 3)) < 0.5)
    s1, s2 = moment_sums(v)

    def neumaier(terms):
        total = comp = 0.0
        for x in terms:
            if x == 0.0:
                continue
            t = total + x
            comp += (total - t) + x if abs(total) >= abs(x) else (x - t) + total
            total = t
        return total + comp

    e1 = np.array([neumaier(v[:, j]) for j in range(3)])
    e2 = np.array([[neumaier(v[:, j] * v[:, k]) for k in range(3)] for j in range(3)])
    assert s1.tobytes() == e1.tobytes() and s2.tobytes() == e2.tobytes()


def test_moment_sums_do_not_drift_with_the_sample_count():
    """2e6 equal samples sum to 2e6 times the sample (a naive running sum is off by ~1e-11 of it)."""
    x = 74.87462512345
    s1, s2 = moment_sums(np.full((2_000_000, 1), x))
    assert abs(s1[0] - 2_000_000 * x) <= 2e-16 * 2_000_000 * x
    assert abs(s2[0, 0] - 2_000_000 * x * x) <= 2e-16 * 2_000_000 * x * x


def test_covariance_is_the_same_on_one_and_four_blas_threads():
    """The cause of the Dask sweep's last-digit stderrs: BLAS split values.T @ values over its threads."""
    out = []
    for threads in ("1", "4"):
        env = dict(os.environ, OPENBLAS_NUM_THREADS=threads, OMP_NUM_THREADS=threads, MKL_NUM_THREADS=threads,
                   PYTHONPATH=str(ROOT))
        out.append(subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True,
                                  check=True, timeout=120).stdout)
    assert out[0] == out[1]
    v = (np.random.default_rng(7).random((40000, 12)) < 0.3) * 1.0
    s1, s2 = moment_sums(v)
    assert np.allclose(s2, v.T @ v, rtol=1e-12)  # the same sums as the matrix product, in a fixed order
