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


# Keys that act only in some runs (the APPLIES tables of meshstaple/config/sections.py): set where the run
# does not read them, they give one note naming the key and why, and change no number.

STAPLE = {"kind": "staple"}
SQUARE = {"kind": "staple", "cross_section": "square"}


def v_ex_run(particle=STAPLE, model=None, **sampling):
    return run_config(parse_config({"particle": particle, "model": {"outputs": ["v_ex"], **(model or {})},
                                    "sampling": {"seed": 3, "samples": 512, **sampling}}))


def key_notes(result, key):
    return [n for n in result.notes if n.startswith(f"{key}:")]


# (dotted key, value, the run where it is not read and its note's reason, runs where it is read)
UNUSED = [
    ("model.sampling_radius", 2.0, ({"estimator": "rqmc"}, "used only by the plain estimator; this run uses rqmc"),
     [{"estimator": "plain"}]),
    ("model.sampling_radius", 2.0, ({"estimator": "union"}, "used only by the plain estimator; this run uses union"),
     [{"estimator": "plain", "backend": "mesh", "segments": 8}]),
    ("sampling.chunk", 128, ({}, "used only by the plain and union estimators; this run uses rqmc"),
     [{"estimator": "plain"}, {"estimator": "union"}]),
    ("sampling.scrambles", 32, ({"estimator": "plain"}, "used only by the rqmc estimator; this run uses plain"),
     [{}]),
    ("sampling.rotation_points", 4, ({"estimator": "union"}, "used only by the rqmc estimator; this run uses union"),
     [{"estimator": "rqmc"}]),
    ("sampling.segments", 8, ({}, "used only by the mesh engine; this run uses the capsule engine"),
     [{"backend": "mesh"}]),
    ("sampling.mesh_normals", "facets", ({}, "used only by the mesh engine on a round design; this run uses the "
                                             "capsule engine"), [{"backend": "mesh", "segments": 8}]),
    ("model.pancake_rule", "minimum", ({}, "used only with orientation pancake; this run uses isotropic"),
     [{"model": {"orientation": "pancake"}}]),
]


def _split(dotted, value, where):
    section, name = dotted.split(".")
    where = dict(where)
    model = dict(where.pop("model", {}))
    (model if section == "model" else where)[name] = value
    return model, where


@pytest.mark.parametrize("dotted, value, unread, read", UNUSED, ids=[f"{c[0]}-{i}" for i, c in enumerate(UNUSED)])
def test_a_key_set_where_it_is_not_read_gets_a_note_and_changes_nothing(dotted, value, unread, read):
    where, reason = unread
    model, sampling = _split(dotted, value, where)
    res = v_ex_run(model=model, **sampling)
    assert key_notes(res, dotted) == [f"{dotted}: {reason}"]
    base_model = dict(where.get("model", {}))
    base = v_ex_run(model=base_model, **{k: v for k, v in where.items() if k != "model"})
    assert res.results["v_ex"] == base.results["v_ex"]  # the same numbers, to the last digit
    assert not key_notes(base, dotted)
    assert f"{dotted}: {reason}" in res.to_dict()["notes"]
    for case in read:
        model, sampling = _split(dotted, value, case)
        assert not key_notes(v_ex_run(model=model, **sampling), dotted)


def test_mesh_normals_on_a_square_design_gets_a_note():
    res = v_ex_run(SQUARE, backend="mesh", segments=8, mesh_normals="facets")
    assert key_notes(res, "sampling.mesh_normals") == [
        "sampling.mesh_normals: used only by the mesh engine on a round design; this design is not round"]


def test_a_run_that_sets_nothing_has_no_key_notes():
    for sampling in ({}, {"estimator": "plain"}, {"estimator": "union"}, {"backend": "mesh", "segments": 8}):
        res = v_ex_run(**sampling)
        assert not [n for n in res.notes if n.startswith(("model.", "sampling."))], res.notes


@pytest.mark.parametrize("samples", [1, 100, 255])
def test_rqmc_below_one_rotation_per_scramble_says_what_it_drew(samples):
    res = v_ex_run(samples=samples)
    assert res.stages["v_ex"].samples == 256
    assert key_notes(res, "sampling.samples") == [
        f"sampling.samples: {samples} is below the rqmc estimator's smallest run, one rotation per scramble "
        "(R x P = 16 x 16 = 256, sampling.scrambles x sampling.rotation_points); V_ex drew 256 samples"]
    assert res.results["v_ex"] == v_ex_run(samples=256).results["v_ex"]


def test_rqmc_at_or_above_one_rotation_per_scramble_and_plain_below_it_have_no_samples_note():
    assert not key_notes(v_ex_run(samples=256), "sampling.samples")
    assert not key_notes(v_ex_run(samples=1000), "sampling.samples")
    assert not key_notes(v_ex_run(samples=60, rotation_points=1), "sampling.samples")  # 60 >= R x P = 16
    plain = v_ex_run(samples=100, estimator="plain")
    assert plain.stages["v_ex"].samples == 100 and not key_notes(plain, "sampling.samples")


def test_the_json_reports_a_sampling_radius_only_where_one_was_used():
    for sampling in ({}, {"estimator": "union"}):
        assert v_ex_run(model={"sampling_radius": 2.0}, **sampling).to_dict()["extra"]["sampling_radius"] is None
    assert v_ex_run(model={"sampling_radius": 2.0}, estimator="plain").extra["sampling_radius"] == 2.0
    assert v_ex_run(estimator="plain").extra["sampling_radius"] > 0  # the default ball: the bounding radii
