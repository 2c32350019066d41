"""The config declaration: one rule per key, kinds take only their keys, limits, stable hashes."""

import inspect
import json
from pathlib import Path

import pytest

import meshstaple as ms
from meshstaple.config import KINDS, Config, ModelSpec, ParticleSpec, SamplingSpec, load_config, parse_config
from meshstaple.config.reference import reference
from meshstaple.errors import InputError
from meshstaple.particle.kinds import build_particle
from meshstaple.particle.spec import ARGUMENT_KEYS, DEFAULTS
from meshstaple.sweep.grid import expand

ROOT = Path(__file__).resolve().parents[1]

# Config.hash() of these designs (sweep stores are keyed by it): unchanged by the rewrite of the declaration;
# they change only when a key joins the declaration (the rqmc keys did, and auto now means rqmc; the
# throw-bounce-tangle reading keys of issue 10 did, and so did its change of the default reading; sampling.mesh_normals
# did). DESIGNS: the number of designs of each sweep config
# and the sha256 of their keys in order.
HASHES = {
    "configs/barbed_staple.yaml": "ddba543c435036d2",
    "configs/custom_backbone.yaml": "6f36735fb2fadcde",
    "configs/hooked_staple.yaml": "81592b6c45fb1e2d",
    "configs/paper/fig11_twist.yaml": "cfb0923852f5e359",
    "configs/paper/fig12_pancake.yaml": "a11afd80c9fdf768",
    "configs/paper/fig13_design_map.yaml": "af53898e7eef9b05",
    "configs/paper/fig3_5_theta.yaml": "cfb0923852f5e359",
    "configs/paper/fig7_leg.yaml": "cfb0923852f5e359",
    "configs/paper/fig9_thickness.yaml": "14e284bd71a4ab1a",
    "configs/square_thick_staple.yaml": "08ad7744d7036e8a",
    "configs/standard_staple.yaml": "8ebd871ea292ea8d",
    "configs/star.yaml": "f37abc6974c7e623",
    "configs/twisted_staple.yaml": "dc35e2976335aea1",
}
DESIGNS = {
    "configs/paper/fig11_twist.yaml": (38, "c47ede14d0509c6d"),
    "configs/paper/fig12_pancake.yaml": (38, "20535b5b5c3a7631"),
    "configs/paper/fig13_design_map.yaml": (5750, "6ad393f8d4e3c2d4"),
    "configs/paper/fig3_5_theta.yaml": (37, "845f9092aa2c2d64"),
    "configs/paper/fig7_leg.yaml": (30, "ec5834d365cdae2e"),
    "configs/paper/fig9_thickness.yaml": (7, "bb72d0f0d3168f3e"),
}
RAW_HASHES = [
    ({"particle": {"angle": 60}}, "aede9455b54f8e88"),
    ({"sampling": {"samples": 100000.0}}, "6e7bb7ea368ef9c4"),
    ({"particle": {"cross_section": {"rectangle": [0.03, 0.05]}}}, "406bef26107ebbc6"),
    ({"particle": {"kind": "zshape", "cross_section": "square", "twist": 30}}, "2bf190297c3d3851"),
    ({"particle": {"kind": "star", "arms": 6, "layout": "spatial", "arm": 0.7}}, "3674e63693776bc3"),
    ({"particle": {"kind": "sphere", "diameter": 1}}, "2caba3127fbb16e3"),
    ({"particle": {"kind": "barbed_staple", "barb_position": 0.5, "catch_net": "legs"}}, "69fdafcee3df5d6e"),
    ({"particle": {"kind": "backbone", "nodes": [[0, 0, 0], [1, 0, 0], [1, 1, 0]], "edges": [[0, 1], [1, 2]],
                   "nets": [[0, 1, 2]]}}, "a44311767ba58d9b"),
    ({"particle": {"kind": "mesh", "file": "part.stl", "nets": [[[0, 0, 0], [1, 0, 0], [0, 1, 0]]]}},
     "daae0cc202d4fc3c"),
    ({"model": {"orientation": "pancake", "pancake_rule": "minimum", "outputs": "phi", "sampling_radius": 2,
                "placement_centre": "box", "bounce": "reflection_cone", "bounce_cone": 30, "trap": "corner"}},
     "1cbb077c7d234933"),
    ({"sampling": {"seed": 0, "backend": "mesh", "estimator": "plain", "target_rse": 0.01, "time_budget": 10,
                   "directions": 4, "segments": 16, "chunk": 1024, "tbt_chunk": 512}}, "13cbc48194e5bbdf"),
    ({"particle": {"reference_length": 2}}, "9774b16eb10db02b"),
]


@pytest.mark.parametrize("name", sorted(HASHES))
def test_hashes_of_todays_configs_are_unchanged(name):
    assert load_config(ROOT / name).hash() == HASHES[name]


@pytest.mark.parametrize("raw,expected", RAW_HASHES)
def test_hashes_of_every_kind_and_option_are_unchanged(raw, expected):
    assert parse_config(raw).hash() == expected


@pytest.mark.parametrize("name", sorted(DESIGNS))
def test_sweep_designs_and_their_keys_are_unchanged(name):
    import hashlib

    grid = expand(load_config(ROOT / name), check_particles=False)
    digest = hashlib.sha256(" ".join(d.key for d in grid.designs).encode()).hexdigest()[:16]
    assert (len(grid.designs), digest) == DESIGNS[name]


@pytest.mark.parametrize("kind,key", [("staple", "arms"), ("star", "crown"), ("zshape", "catch_net"),
                                      ("sphere", "cross_section"), ("backbone", "leg"), ("mesh", "diameter")])
def test_a_key_the_kind_does_not_take_is_refused_by_name(kind, key):
    raw = {"particle": {"kind": kind, key: ParticleSpec.default(key) if key != "cross_section" else "square"}}
    with pytest.raises(InputError, match=rf"^particle\.{key}: does not apply to kind {kind}; its keys are"):
        parse_config(raw)


def test_the_issue_example_fails_and_leaves_the_hash_alone():
    with pytest.raises(InputError, match="particle.arms: does not apply to kind staple"):
        parse_config({"particle": {"kind": "staple", "arms": 5}})


@pytest.mark.parametrize("kind,key", [("backbone", "nodes"), ("mesh", "file")])
def test_required_keys(kind, key):
    with pytest.raises(InputError, match=f"particle.{key}: required for kind {kind}"):
        parse_config({"particle": {"kind": kind}})


def test_every_kind_is_a_declared_factory():
    assert set(KINDS) == {"staple", "zshape", "barbed_staple", "star", "backbone", "mesh", "sphere"}
    for kind in KINDS.values():
        assert set(kind.keys) <= set(ParticleSpec.keys()) - {"kind"}
        params = inspect.signature(kind.function).parameters
        assert tuple(ARGUMENT_KEYS.get(p, p) for p in params) == kind.keys


def test_factory_defaults_are_the_declared_defaults():
    for kind in KINDS.values():
        for p in inspect.signature(kind.function).parameters.values():
            key = ARGUMENT_KEYS.get(p.name, p.name)
            if p.default is inspect.Parameter.empty or (kind.name, key) == ("sphere", "diameter"):
                continue  # required keys; ms.sphere() keeps its unit diameter
            assert p.default == getattr(DEFAULTS, key), (kind.name, key)


@pytest.mark.parametrize("call,raw", [
    (lambda: ms.staple(angle=200), {"angle": 200}),
    (lambda: ms.staple(leg=-1), {"leg": -1}),
    (lambda: ms.staple(catch_net="both"), {"catch_net": "both"}),
    (lambda: ms.star(arms=1000), {"kind": "star", "arms": 1000}),
    (lambda: ms.star(layout="flat"), {"kind": "star", "layout": "flat"}),
    (lambda: ms.barbed_staple(barb_angle=180), {"kind": "barbed_staple", "barb_angle": 180}),
    (lambda: ms.backbone([[0, 0, 0, 1]]), {"kind": "backbone", "nodes": [[0, 0, 0, 1]]}),
])
def test_python_api_and_config_give_the_same_error(call, raw):
    with pytest.raises(InputError) as api:
        call()
    with pytest.raises(InputError) as config:
        parse_config({"particle": raw})
    assert str(api.value) == str(config.value)


def test_python_specs_validate_through_the_declaration():
    with pytest.raises(InputError, match="model.trap: 'corners' is not one of blocked, corner"):
        ModelSpec(trap="corners")
    with pytest.raises(InputError, match="sampling.chunk: must be <= 1048576"):
        SamplingSpec(chunk=2**21)
    assert ParticleSpec(angle=60).angle == 60.0 and isinstance(ParticleSpec(angle=60).angle, float)


def test_to_raw_is_minimal_and_round_trips():
    cfg = parse_config({"particle": {"kind": "star", "arms": 5, "reference_length": 1.0},
                        "sampling": {"seed": 3}})
    raw = cfg.to_raw()
    assert raw == {"particle": {"kind": "star", "arms": 5, "reference_length": 1.0}, "model": {},
                   "sampling": {"seed": 3}}
    assert parse_config(raw).hash() == cfg.hash()
    assert cfg.with_values({"particle.arms": 6}).particle.arms == 6


def test_sweeping_the_kind_keeps_shared_keys():
    cfg = parse_config({"particle": {"angle": 60}, "model": {"outputs": ["v_ex"]},
                        "sweep": {"grid": {"particle.kind": ["staple", "zshape"]}}})
    grid = expand(cfg)
    assert [d.config.particle.kind for d in grid.designs] == ["staple", "zshape"] and not grid.rejected


@pytest.mark.parametrize("grid,message", [
    ({"particle.angle": [500, "x"]}, r"sweep.grid.particle.angle: value 500 is invalid: particle.angle: 500 is "
                                     r"outside \[0, 180\] degrees"),
    ({"particle.angle": [60, "x"]}, "value 'x' is invalid: particle.angle: expected a number"),
    ({"particle.arms": [3, 4]}, "sweep.grid.particle.arms: does not apply to kind staple"),
    ({"particle.angle": {"linspace": [0, 180, 10**9]}}, r"linspace\[2\]: must be <= 1000000"),
    ({"particle.angle": {"linspace": [0, 180, 1000]}, "particle.leg": {"linspace": [0.1, 1, 1001]}},
     "sweep.grid.particle.leg: the grid has more than 1000000 points"),
    ({"particle.kind": ["staple", "stapel"]}, "value 'stapel' is invalid: particle.kind: 'stapel' is not one of"),
])
def test_sweep_values_are_checked_when_the_config_is_read(grid, message):
    with pytest.raises(InputError, match=message):
        parse_config({"sweep": {"grid": grid}})


@pytest.mark.parametrize("raw,key,rule", [
    ({"particle": {"kind": "star", "arms": 100000000}}, "particle.arms", "must be <= 64"),
    ({"particle": {"kind": "backbone", "nodes": [[0, 0, i] for i in range(1001)]}}, "particle.nodes",
     "at most 1000"),
    ({"particle": {"kind": "backbone", "nodes": [[0, 0, 0], [1, 0, 0]], "edges": [[0, 1]] * 1001}},
     "particle.edges", "at most 1000"),
    ({"particle": {"kind": "backbone", "nodes": [[0, 0, 0], [1, 0, 0]],
                   "edges": [[0, 99999999999999999999]]}}, r"particle.edges\[0\]", "node indices run from 0"),
    ({"particle": {"kind": "backbone", "nodes": [[0, 0, 0], [1, 0, 0], [0, 1, 0]],
                   "nets": [[0, 1, [0, 1, 0]]]}}, r"particle.nets\[0\]", "node indices"),
    ({"particle": {"kind": "backbone", "nodes": [[1e300, 0, 0]]}}, r"particle.nodes\[0\]", "within 1e\\+30"),
    ({"particle": {"crown": 1e308}}, "particle.crown", "outside 1e-30..1e\\+30"),
    ({"particle": {"diameter": 1e-300}}, "particle.diameter", "outside 1e-30..1e\\+30"),
    ({"model": {"packing_constant": 1e308}}, "model.packing_constant", "outside"),
    ({"sampling": {"target_rse": 1e308}}, "sampling.target_rse", r"must be in \[1e-09, 1\]"),
    ({"sampling": {"target_rse": 1e-308}}, "sampling.target_rse", r"must be in \[1e-09, 1\]"),
    ({"sampling": {"directions": 1e308}}, "sampling.directions", "must be <= 1024"),
    ({"sampling": {"segments": 1000}}, "sampling.segments", "must be <= 256"),
    ({"sampling": {"chunk": 2**30}}, "sampling.chunk", "must be <= 1048576"),
    ({"sampling": {"samples": 1e300}}, "sampling.samples", "must be <= 9007199254740992"),
    ({"sampling": {"seed": 2**64}}, "sampling.seed", "must be <= 9223372036854775807"),
    ({"sampling": {"time_budget": 1e308}}, "sampling.time_budget", "must be in"),
])
def test_resource_and_magnitude_limits(raw, key, rule):
    with pytest.raises(InputError, match=rf"^{key}: .*{rule}"):
        parse_config(raw)


@pytest.mark.parametrize("particle,key", [
    ({"crown": 1e-20}, "particle.leg"),
    ({"leg": 1e-13}, "particle.leg"),
    ({"diameter": 1e13}, "particle.diameter"),
    ({"kind": "star", "arm": 1e20}, "particle.diameter"),
    ({"kind": "barbed_staple", "barb_length": 1e-15}, "particle.barb_length"),
    ({"kind": "backbone", "nodes": [[0, 0, 0], [1e20, 0, 0]], "edges": [[0, 1]]}, "particle.diameter"),
])
def test_lengths_of_one_design_within_1e12(particle, key):
    spec = parse_config({"particle": particle}).particle
    with pytest.raises(InputError, match=rf"^{key}: .* times .*; lengths of one design must be within 1e\+12"):
        build_particle(spec)


@pytest.mark.parametrize("scale", [1e-20, 1e20])
def test_extreme_but_allowed_scales_build_finite_particles(scale):
    p = ms.staple(crown=scale, leg=0.5 * scale, diameter=0.035 * scale)
    assert p.bounding_radius / scale == pytest.approx(ms.staple().bounding_radius)
    assert p.volume / scale**3 == pytest.approx(ms.staple().volume, rel=1e-9)


def test_config_reference_is_up_to_date():
    """docs/config.md holds the reference generated from the declaration (python -m meshstaple.config.reference)."""
    text = (ROOT / "docs" / "config.md").read_text()
    assert reference() in text


def test_every_key_is_documented_once():
    table = reference()
    for section in (ParticleSpec, ModelSpec, SamplingSpec):
        for key in section.keys():
            assert table.count(f"| `{section.SECTION}.{key}` |") == 1


def test_config_objects_are_plain_frozen_values():
    cfg = parse_config({})
    assert isinstance(cfg, Config)
    with pytest.raises(AttributeError):
        cfg.particle.angle = 3.0
    json.dumps(cfg.to_dict())


def test_model_rule_words_are_the_rule_registries_words():
    from meshstaple.model.tbt import BOUNCE, TRAP

    assert ModelSpec.rule("trap").options == tuple(TRAP)
    assert ModelSpec.rule("bounce").options == tuple(BOUNCE)


RUN = {"estimator": "rqmc", "engine": "capsule", "orientation": "isotropic", "section": "round"}


def test_keys_that_act_only_in_some_runs_are_declared_once_and_named_in_notes():
    """Every APPLIES entry names a declared key; a key at its default gives no note, one set away from it does."""
    for spec in (ModelSpec, SamplingSpec):
        assert set(spec.APPLIES) <= set(spec.keys())
        for where, needs in spec.APPLIES.values():
            assert where.startswith(("by ", "with ")) and set(needs) <= set(RUN)
    assert parse_config({}).model.unused(RUN) == [] and parse_config({}).sampling.unused(RUN) == []
    cfg = parse_config({"model": {"sampling_radius": 3, "pancake_rule": "minimum"},
                        "sampling": {"chunk": 99, "scrambles": 32, "segments": 9, "mesh_normals": "facets"}})
    assert cfg.model.unused(RUN) == [
        "model.pancake_rule: used only with orientation pancake; this run uses isotropic",
        "model.sampling_radius: used only by the plain estimator; this run uses rqmc"]
    assert cfg.sampling.unused(RUN) == [
        "sampling.segments: used only by the mesh engine; this run uses the capsule engine",
        "sampling.mesh_normals: used only by the mesh engine on a round design; this run uses the capsule engine",
        "sampling.chunk: used only by the plain and union estimators; this run uses rqmc"]
    plain_mesh = {**RUN, "estimator": "plain", "engine": "mesh", "orientation": "pancake", "section": "not round"}
    assert cfg.model.unused(plain_mesh) == []
    assert cfg.sampling.unused(plain_mesh) == [
        "sampling.scrambles: used only by the rqmc estimator; this run uses plain",
        "sampling.mesh_normals: used only by the mesh engine on a round design; this design is not round"]


def test_the_applicability_table_leaves_the_hash_alone():
    """APPLIES is a class attribute, not a key: the design, its dict and its hash hold the same keys as before."""
    assert "APPLIES" not in ModelSpec.keys() and "APPLIES" not in SamplingSpec.keys()
    assert "APPLIES" not in parse_config({}).to_dict()["sampling"]
