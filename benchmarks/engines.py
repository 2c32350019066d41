"""Throughput of the collision engines for the standard staple.

Run: ``python benchmarks/engines.py [--quick]``. Prints one Markdown table
(the one in docs/performance.md, "Engines") and the machine it ran on.

Poses: Haar-uniform rotations; translations uniform in the ball of radius
R_1 + R_2 (sum of bounding radii, the smallest ball holding every
overlapping pose, so bounding-sphere early-outs help least) for overlap and
net crossings, and of radius 2 (R_1 + R_2) with isotropic directions for
the time of impact (the throw step). Every time is the best of three runs
after a warm-up (compilation excluded).
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numba
import numpy as np

from meshstaple._kernels import nets as nets_kernels
from meshstaple._kernels import overlap as overlap_kernels
from meshstaple._kernels import sampling
from meshstaple._kernels.rotations import uniform_rotations
from meshstaple._kernels.toi import capsule_impacts
from meshstaple.engine.backend import net_kernel_arrays
from meshstaple.engine.capsule import CapsuleBackend, capsule_chain
from meshstaple.engine.fcl import MeshBackend
from meshstaple.particle import staple


def best_of(fn, repeats=3):
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def poses(rng, k, radius):
    rot = uniform_rotations(rng.random((k, 3)))
    v = rng.normal(size=(k, 3))
    v *= (radius * rng.random(k) ** (1 / 3) / np.linalg.norm(v, axis=1))[:, None]
    d = rng.normal(size=(k, 3))
    return rot, v, d / np.linalg.norm(d, axis=1)[:, None]


def _fcl_capsules(fcl, segs, r):
    out = []
    for a, b in segs:
        e = b - a
        length = np.linalg.norm(e)
        z = e / length
        x = np.cross(z, [1.0, 0, 0] if abs(z[0]) < 0.9 else [0, 1.0, 0])
        x /= np.linalg.norm(x)
        out.append((fcl.CollisionObject(fcl.Capsule(r, length)), np.stack([x, np.cross(z, x), z], axis=1), (a + b) / 2))
    return out


def naive_fcl(p, rot, tr, d, reach):
    """Per-pose python loops over python-fcl Capsule primitives: collide, and distance-based CA."""
    import fcl

    segs, r = capsule_chain(p)
    caps1 = _fcl_capsules(fcl, segs, r)
    caps2 = _fcl_capsules(fcl, segs, r)
    for obj, local, centre in caps1:
        obj.setTransform(fcl.Transform(local, centre))
    creq, dreq = fcl.CollisionRequest(), fcl.DistanceRequest()

    def place(k, t):
        for obj, local, centre in caps2:
            obj.setTransform(fcl.Transform(rot[k] @ local, rot[k] @ centre + t))

    def collide():
        for k in range(len(rot)):
            place(k, tr[k])
            any(fcl.collide(o1, o2, creq, fcl.CollisionResult()) for o1, _, _ in caps1 for o2, _, _ in caps2)

    def advance():
        tol = 1e-9 * reach
        for k in range(len(rot)):
            b = tr[k] @ d[k]
            disc = b * b - tr[k] @ tr[k] + reach * reach
            if disc < 0 or -b + np.sqrt(disc) < 0:
                continue
            s, end = max(-b - np.sqrt(disc), 0.0), -b + np.sqrt(disc)
            while s <= end:
                place(k, tr[k] + s * d[k])
                gap = min(fcl.distance(o1, o2, dreq, fcl.DistanceResult()) for o1, _, _ in caps1 for o2, _, _ in caps2)
                if gap < tol:
                    break
                s += gap

    return best_of(collide, 1), best_of(advance, 1)


def main(quick: bool = False):
    p = staple()
    rng = np.random.default_rng(0)
    segs, r = capsule_chain(p)
    reach = 2 * p.bounding_radius
    scale = 0.1 if quick else 1.0
    rows = []

    n = int(8_000_000 * scale)
    key = sampling.chunk_key(0, 0)
    dt = best_of(lambda: overlap_kernels.capsule_overlaps_keyed(segs, segs, 2 * r, reach, reach, key, n))
    rows.append(("capsule", "overlap, poses drawn in the kernel", n / dt, "poses/s", ">= 5e6"))
    k = int(1_000_000 * scale)
    rot, tr, d = poses(rng, k, reach)
    capsule = CapsuleBackend()
    dt = best_of(lambda: capsule.overlap(p, p, rot, tr))
    rows.append(("capsule", "overlap + exact distance, CapsuleBackend.overlap", k / dt, "poses/s", ""))
    net_args = net_kernel_arrays(p, p)
    dt = best_of(lambda: nets_kernels.net_crossing_flags(*net_args, rot, tr))
    rows.append(("capsule", "net crossings (summary kernel)", k / dt, "poses/s", ""))
    dt = best_of(lambda: capsule.net_crossings(p, p, rot, tr))
    rows.append(("capsule", "net crossings, CapsuleBackend.net_crossings", k / dt, "poses/s", ""))
    rot_t, tr_t, d_t = poses(rng, k, 2 * reach)
    dt = best_of(lambda: capsule_impacts(segs, segs, r, r, reach, rot_t, tr_t, d_t))
    toi_rate = k / dt
    rows.append(("capsule", "time of impact + point + normal (kernel)", toi_rate, "directions/s", ">= 1e6"))
    aim = -tr_t / np.linalg.norm(tr_t, axis=1)[:, None]
    dt = best_of(lambda: capsule_impacts(segs, segs, r, r, reach, rot_t, tr_t, aim))
    hits = np.isfinite(capsule_impacts(segs, segs, r, r, reach, rot_t, tr_t, aim)[0]).mean()
    rows.append(("capsule", f"time of impact, aimed at the centre ({hits:.0%} hit)", k / dt, "directions/s", ""))
    dt = best_of(lambda: capsule.time_of_impact(p, p, rot_t, tr_t, d_t))
    rows.append(("capsule", "time of impact, CapsuleBackend.time_of_impact", k / dt, "directions/s", ""))

    mesh = MeshBackend(segments=32)
    mesh.prepare(p)
    km = int(200_000 * scale)
    dt = best_of(lambda: mesh.overlap(p, p, rot[:km], tr[:km], with_distance=False))
    rows.append(("mesh n=32", "overlap (filters + fcl.collide)", km / dt, "poses/s", ">= 1e5"))
    kd = int(2000 * scale)
    dt = best_of(lambda: mesh.overlap(p, p, rot[:kd], tr[:kd]), 1)
    rows.append(("mesh n=32", "overlap + exact distance (fcl.distance each)", kd / dt, "poses/s", ""))
    kt = int(20_000 * scale)
    dt = best_of(lambda: mesh.time_of_impact(p, p, rot_t[:kt], tr_t[:kt], d_t[:kt]), 1)
    rows.append(("mesh n=32", "time of impact (conservative advancement)", kt / dt, "directions/s", ""))
    dt = best_of(lambda: mesh.net_crossings(p, p, rot, tr))
    rows.append(("mesh n=32", "net crossings, MeshBackend.net_crossings", k / dt, "poses/s", ""))

    kn = int(2000 * scale)
    t_collide, t_advance = naive_fcl(p, rot[:kn], tr[:kn], d[:kn], reach)
    rows.append(("naive fcl", "python loop, fcl.collide on 3x3 Capsule pairs", kn / t_collide, "poses/s", ""))
    t_collide, t_advance = naive_fcl(p, rot_t[:kn], tr_t[:kn], d_t[:kn], reach)
    naive_toi = kn / t_advance
    rows.append(("naive fcl", "python loop, CA on fcl.distance over Capsule pairs", naive_toi, "directions/s", ""))

    cpu = "unknown"
    if os.path.exists("/proc/cpuinfo"):
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    print(f"Machine: {cpu}; nproc {os.cpu_count()}; numba {numba.__version__} with {numba.config.NUMBA_NUM_THREADS} "
          f"threads; numpy {np.__version__}; Python {platform.python_version()}\n")
    print("| engine | query | throughput | unit | target |")
    print("| --- | --- | ---: | --- | --- |")
    for engine, query, rate, unit, target in rows:
        print(f"| {engine} | {query} | {rate:,.0f} | {unit} | {target} |")
    print(f"\nCapsule time of impact / naive fcl CA: {toi_rate / naive_toi:,.0f}x (target >= 100x)")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a tenth of the work, for a smoke test")
    main(parser.parse_args().quick)
