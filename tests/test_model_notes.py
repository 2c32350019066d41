"""Targets that cannot be met stop with a note, and every non-finite output is named by a note that says why."""

import math

import pytest

from meshstaple.config import parse_config
from meshstaple.model.pipeline import run_config

SPHERE = {"kind": "sphere", "diameter": 0.2}


def run(particle, **sampling):
    return run_config(parse_config({"particle": particle, "sampling": {"seed": 1, **sampling}}))


def unexplained(result):
    notes = " ".join(result.notes)
    return [k for k, e in result.results.items()
            if not (math.isfinite(e.value) and math.isfinite(e.stderr)) and k not in notes]


def test_sphere_target_stops_on_what_it_can_have():
    """A sphere has no net: p_e = p_t = 0 and p_et is undefined, so the target applies to p_v alone."""
    res = run(SPHERE, samples=10**8, target_rse=0.05)
    assert res.stages["tbt"].stop == "target_rse" and res.stages["tbt"].samples < 10**6
    assert res.results["p_v"].rse <= 0.05
    assert res.results["p_e"].value == 0 and res.results["p_t"].value == 0
    assert math.isnan(res.results["p_et"].value)
    assert any(n.startswith("p_et is undefined") and "without catch nets" in n for n in res.notes)
    assert not unexplained(res)


def test_sphere_on_the_mesh_engine_places_on_its_own_inscribed_solid():
    """The mesh engine's inscribed sphere has a smaller V_ex, so R_ex < d. Since the throw stage runs on
    the same meshes (issue 11), placements at that R_ex overlap only in part: p_v is defined and meets
    its target, and only p_et, which needs catch nets, is undefined, with its note."""
    res = run(SPHERE, samples=10**8, target_rse=0.05, backend="mesh", segments=8, chunk=4096)
    assert res.results["r_ex"].value < 0.2
    assert 0.0 < res.extra["rejection_rate"] < 1.0
    tbt = res.stages["tbt"]
    assert tbt.stop == "target_rse" and tbt.target_met and tbt.samples < 10**5
    assert any(n.startswith("p_et is undefined") and "catch nets" in n for n in res.notes)
    assert not unexplained(res)


def test_samples_stay_a_cap_with_a_target():
    res = run({"kind": "staple"}, samples=4096, target_rse=1e-6, chunk=1024, tbt_chunk=1024,
              estimator="plain")
    for stage in ("v_ex", "tbt"):
        assert res.stages[stage].samples == 4096 and res.stages[stage].stop == "samples"
        assert res.stages[stage].target_met is False
    assert sum("stopped at the cap sampling.samples = 4096" in n for n in res.notes) == 2


@pytest.mark.parametrize("estimator", ["plain", "rqmc"])
def test_one_sample_names_every_undefined_error(estimator):
    res = run({"kind": "staple"}, samples=1, estimator=estimator)
    assert not unexplained(res)
    bad = [k for k, e in res.results.items() if not math.isfinite(e.stderr)]
    assert bad  # one placement has no spread
    assert any("at least two samples" in n for n in res.notes)
    d = res.to_dict()
    assert all(v["stderr"] is None or math.isfinite(v["stderr"]) for v in d["results"].values())
