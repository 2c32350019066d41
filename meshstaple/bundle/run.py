"""The whole virtual pick-up test of one design: K bundles poured, linked and lifted, with errors.

Each bundle k is independent (streams (101, k) and (102, k) of the seed);
its result is written to ``DIR/bundles/bundle_<k>.json`` (and its poses to
``.npz``) as soon as it is done, so an interrupted run resumes where it
stopped; a stored bundle is reused only when the design, the ``pickup:``
keys and the crossing rule it was made with are the same.

The picked-up fraction is the mean over bundles of lifted / N, its error the
standard error of that mean (K >= 2; one bundle has no error bar, reported
as null).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from meshstaple.bundle.density import densities
from meshstaple.bundle.network import find_links, lifted
from meshstaple.bundle.pour import MIN_DENSITY, Bundle, pour_bundle
from meshstaple.bundle.tool import three_staple_tool
from meshstaple.config.pickup import PickupSpec
from meshstaple.errors import InputError, counted
from meshstaple.model.estimate import Estimate
from meshstaple.particle.particle import Particle

__all__ = ["BundleResult", "PickupResult", "container", "make_bundle", "run_bundle", "run_pickup", "mean_with_error",
           "pickup_estimates"]


def mean_with_error(values) -> dict:
    """Mean, standard error of the mean (None for fewer than two values) and count."""
    v = np.asarray([x for x in values if x is not None], dtype=np.float64)
    if len(v) == 0:
        return {"value": None, "stderr": None, "n": 0}
    se = float(v.std(ddof=1) / math.sqrt(len(v))) if len(v) > 1 else None
    return {"value": float(v.mean()), "stderr": se, "n": int(len(v))}


@dataclass
class BundleResult:
    """One bundle's pick-up: what was lifted and what the bundle is like."""

    index: int
    n: int
    lifted: int
    densities: dict
    degrees: dict
    largest_cluster: dict
    min_gap: float
    links: int
    engaged_pairs: int
    pour_s: float
    links_s: float
    settling: float
    fingerprint: str = ""

    @property
    def fraction(self) -> float:
        return self.lifted / self.n

    def to_dict(self) -> dict:
        out = dict(self.__dict__)
        out["fraction"] = self.fraction
        return out


@dataclass
class PickupResult:
    """K bundles of one design, and the first bundle's poses and lifted set for pictures."""

    seed: int
    bundles: list
    wall_s: float
    first: Bundle | None = None
    first_lifted: np.ndarray | None = None
    extra: dict = field(default_factory=dict)

    def summary(self) -> dict:
        b = self.bundles
        n = b[0].n if b else 0
        return {
            "fraction": mean_with_error([x.fraction for x in b]),
            "phi_height": mean_with_error([x.densities["phi_height"] for x in b]),
            "phi_core": mean_with_error([x.densities["phi_core"] for x in b]),
            "height_l": mean_with_error([x.densities["height"] for x in b]),
            "mean_degree": {k: mean_with_error([x.degrees[k] for x in b]) for k in ("engaged", "hangs_from")},
            "largest_cluster_fraction": {k: mean_with_error([x.largest_cluster[k] / n for x in b])
                                         for k in ("engaged", "hangs")},
            "min_gap_l": min((x.min_gap for x in b), default=None),
            "bundle_wall_s": {"pour": sum(x.pour_s for x in b), "links_and_lift": sum(x.links_s for x in b)},
        }

    def to_dict(self) -> dict:
        return {**self.summary(), "seed": self.seed, "streams": [[101, x.index] for x in self.bundles],
                "bundles": [x.to_dict() for x in self.bundles], "wall_s": self.wall_s, **self.extra}

    def describe(self) -> str:
        s = self.summary()

        def fmt(e, spec=".4g"):
            if e["value"] is None:
                return "n/a"
            return f"{e['value']:{spec}}" + (f" ± {e['stderr']:.2g}" if e["stderr"] is not None else " (1 bundle)")

        return "\n".join([
            f"picked-up fraction   {fmt(s['fraction'])}   "
            f"({counted(len(self.bundles), 'bundle')} of {self.bundles[0].n})",
            f"phi (height)         {fmt(s['phi_height'])} per l^3",
            f"phi (core)           {fmt(s['phi_core'])} per l^3",
            f"mean degree engaged  {fmt(s['mean_degree']['engaged'])}",
            f"mean degree hangs    {fmt(s['mean_degree']['hangs_from'])}",
            f"largest cluster      {fmt(s['largest_cluster_fraction']['hangs'])} of N (hangs-from links)",
            f"wall time            {self.wall_s:.1f} s",
        ])


def fingerprint(particle: Particle, spec: PickupSpec, crossing: str) -> str:
    """Hash of what makes a bundle: the particle's geometry, the pick-up keys but ``bundles``, the crossing rule."""
    keys = {k: v for k, v in spec.values().items() if k != "bundles"}
    blob = json.dumps({"segments": np.round(particle.body_segments, 12).tolist(), "d": particle.cross_section.a,
                       "nets": [np.round(n, 12).tolist() for n in particle.nets], "l": particle.reference_length,
                       "pickup": keys, "crossing": crossing}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def container(particle: Particle, spec: PickupSpec):
    """The container's radius and the tool (None for ``tool: none``), its handle above any pile [length]."""
    l = particle.reference_length
    radius = 0.5 * spec.container_diameter * l
    if spec.tool == "none":
        return radius, None
    handle_top = (spec.tool_height + 2.0) * l + spec.particles * l / (MIN_DENSITY * math.pi * radius**2 / l**2)
    return radius, three_staple_tool(l, spec.tool_height * l, spec.handle_radius * l, handle_top)


def make_bundle(particle: Particle, spec: PickupSpec, index: int) -> Bundle:
    """Pour bundle ``index`` of ``spec`` (the tool, if any, in the container's centre)."""
    radius, tool = container(particle, spec)
    return pour_bundle(particle, spec.particles, radius, tool, seed=spec.seed, index=index, settle=spec.settle,
                       sweeps=spec.sweeps, temperature=spec.temperature, step=spec.step)


def run_bundle(particle: Particle, spec: PickupSpec, index: int, crossing: str = "centreline"):
    """Pour, link and lift bundle ``index``; returns (BundleResult, Bundle, lifted indices)."""
    bundle = make_bundle(particle, spec, index)
    t0 = time.perf_counter()
    links = find_links(bundle, crossing)
    up = lifted(links)
    deg = links.degrees()
    result = BundleResult(index, bundle.n, int(len(up)), densities(bundle),
                          {k: deg[k] for k in ("engaged", "hangs_from", "engaged_histogram", "hangs_from_histogram")},
                          links.largest_cluster(), links.min_gap / particle.reference_length, int(len(links.hangs)),
                          int(links.engaged.sum()), bundle.wall_s, time.perf_counter() - t0,
                          float(bundle.heights[-2] - bundle.heights[-1]) / particle.reference_length
                          if len(bundle.heights) > 1 else 0.0,
                          fingerprint(particle, spec, crossing))
    return result, bundle, up


def _load(folder: Path, index: int, key: str):
    path = folder / f"bundle_{index}.json"
    if not path.exists():
        return None
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if data.get("fingerprint") != key:
        return None
    data.pop("fraction", None)
    return BundleResult(**data)


def run_pickup(particle: Particle, spec: PickupSpec, *, bundles: int | None = None, crossing: str = "centreline",
               folder: str | Path | None = None, progress=None) -> PickupResult:
    """Run the pick-up test on ``bundles`` (default ``spec.bundles``) bundles.

    ``folder``: where finished bundles are kept (resume); ``progress(k, K)``
    is called after each bundle. The first bundle's poses are kept for the
    picture and the scene (loaded back from its ``.npz`` when resumed).
    """
    k_total = spec.bundles if bundles is None else bundles
    key = fingerprint(particle, spec, crossing)
    store = Path(folder) / "bundles" if folder is not None else None
    if store is not None:
        store.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    results, first, first_up = [], None, None
    for k in range(k_total):
        done = _load(store, k, key) if store is not None else None
        if done is None:
            done, bundle, up = run_bundle(particle, spec, k, crossing)
            if store is not None:
                np.savez(store / f"bundle_{k}.npz", rotations=bundle.rotations, positions=bundle.positions, lifted=up)
                (store / f"bundle_{k}.json").write_text(json.dumps(done.to_dict()))
            if k == 0:
                first, first_up = bundle, up
        results.append(done)
        if progress is not None:
            progress(k + 1, k_total)
    if first is None and store is not None and (store / "bundle_0.npz").exists():
        saved = np.load(store / "bundle_0.npz")
        radius, tool = container(particle, spec)
        first = Bundle(particle, saved["rotations"], saved["positions"], radius, tool, np.zeros(1), np.zeros(0),
                       spec.seed, 0, 0.0)
        first_up = saved["lifted"]
    return PickupResult(spec.seed, results, time.perf_counter() - t0, first, first_up,
                        {"load_average": list(os.getloadavg())})


def pickup_estimates(particle: Particle, spec: PickupSpec, outputs, crossing: str = "centreline") -> dict:
    """The ``pickup_*`` outputs of :mod:`meshstaple.model.outputs` as :class:`Estimate` s over the bundles.

    ``pickup_fraction``: lifted / N; ``pickup_phi``: phi by the bundle's
    height; ``pickup_degree``: the mean hangs-from degree; ``pickup_cluster``:
    the largest hangs-from cluster over N. Each is the mean over
    ``spec.bundles`` bundles with the standard error of that mean, n the
    number of bundles.

    Raises
    ------
    InputError
        Fewer than two bundles (no error bar).
    """
    if spec.bundles < 2:
        raise InputError("pickup.bundles", f"pickup outputs need at least 2 bundles for their standard error, "
                                           f"got {spec.bundles}")
    result = run_pickup(particle, spec, crossing=crossing)
    s = result.summary()
    table = {"pickup_fraction": s["fraction"], "pickup_phi": s["phi_height"],
             "pickup_degree": s["mean_degree"]["hangs_from"], "pickup_cluster": s["largest_cluster_fraction"]["hangs"]}
    return {o: Estimate(table[o]["value"], table[o]["stderr"], table[o]["n"]) for o in outputs}
