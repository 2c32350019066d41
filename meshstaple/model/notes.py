"""Why an output is not finite: the notes a run prints beside every infinite or undefined estimate.

No estimate leaves a run as a bare ``inf`` or ``NaN``. :func:`explain`
names each non-finite value or standard error and gives its cause:

* fewer than two samples: a standard error needs a spread;
* V_ex estimated 0 (no sample hit): phi and pf (Eqs. 2-3) are infinite and
  R_ex (Eq. 4) is 0, so every placement overlaps;
* every placement at R_ex overlapped: nothing was thrown, so p_v (Eq. 5)
  and what follows are undefined. This happens when R_ex is below the
  closest approach of two particles, which is the case of a sphere whose
  V_ex comes from the mesh engine: the mesh engine's polygonal sections
  are inscribed in the round ones, so its V_ex, and the R_ex of Eq. 4, are
  low, while the throw stage poses the exact capsules. For a sphere R_ex
  equals the contact distance d exactly, so any underestimate rejects every
  placement (the capsule engine's V_ex of a sphere is exact);
* nothing engaged: p_et (Eq. 7) is a ratio over engaged placements, and a
  particle without catch nets never engages.
"""

from __future__ import annotations

import math

__all__ = ["explain"]

TBT = ("p_v", "p_e", "p_et", "p_t", "phi_t")


def _finite(est) -> bool:
    return math.isfinite(est.value) and math.isfinite(est.stderr)


def _names(names) -> str:
    return ", ".join(names) + (" is" if len(names) == 1 else " are")


def explain(results: dict, values: dict, *, accepted: int | None, placements: int, r_ex: float,
            backend: str, segments: int, has_nets: bool) -> list[str]:
    """Notes for every output of ``results`` whose value or standard error is not finite.

    Parameters
    ----------
    results : dict of str to Estimate
        The requested outputs.
    values : dict of str to Estimate
        Every estimate the run made (``v_ex`` among them).
    accepted, placements : int
        Placements of the throw stage that did not overlap, and drawn
        (``accepted`` None when the stage did not run).
    r_ex : float
        The placement radius [length].
    backend : str
        The V_ex engine.
    segments : int
        Circular segments of the mesh engine.
    has_nets : bool
        Whether the particle has catch nets.
    """
    left = [name for name, est in results.items() if not _finite(est)]
    notes = []

    def take(names, why):
        names = [n for n in names if n in left]
        if names:
            notes.append(f"{_names(names)} {why}")
            for n in names:
                left.remove(n)

    v_ex = values["v_ex"]
    if v_ex.value <= 0:
        take(["phi", "pf"], f"infinite: V_ex is estimated 0 (no sample of {v_ex.n_samples} hit; raise "
                            "sampling.samples)")
        take(["phi_t"], "undefined: phi_t = phi p_t (Eq. 9) and phi is infinite (V_ex is estimated 0)")
    if accepted == 0:
        why = (f"undefined: every one of {placements} placements at R_ex = {r_ex:.6g} overlapped the first "
               "particle, so nothing was thrown")
        if backend == "mesh":
            why += (f" (the mesh engine's {segments}-segment sections are inscribed in the round ones, so its "
                    "V_ex and R_ex are low, while the throw stage poses the exact capsules: R_ex fell inside "
                    "their closest approach; use sampling.backend: capsule or more segments)")
        take(list(TBT), why)
    if "p_et" in left and math.isnan(results["p_et"].value):
        engaged = "a particle without catch nets never engages" if not has_nets else "no placement engaged"
        take(["p_et"], f"undefined: it is a ratio over engaged placements, and {engaged}")
    few = [n for n in left if results[n].n_samples < 2 and math.isfinite(results[n].value)]
    take(few, "given without a standard error: it needs at least two samples (raise sampling.samples)")
    for name in list(left):
        est = results[name]
        take([name], f"not finite ({est.value:g} +- {est.stderr:g}) after {est.n_samples} samples")
    return notes
