"""The optimize: section: what it accepts, and bad input (exit 2, one line naming the key)."""

import pytest
import yaml

from meshstaple.cli import main
from meshstaple.config import parse_config
from meshstaple.errors import InputError

BASE = {
    "particle": {"kind": "staple", "crown": 1.0, "diameter": 0.035},
    "model": {"outputs": ["v_ex", "phi"]},
    "sampling": {"samples": 2000, "seed": 1},
}


def config(particle=None, **optimize):
    section = {"objective": "phi", "space": {"particle.angle": [30, 120]}}
    section.update(optimize)
    return {**BASE, "particle": particle or BASE["particle"], "optimize": section}


STAR = {"kind": "star", "arm": 0.5, "diameter": 0.035}
BARBED = {"kind": "barbed_staple", "crown": 1.0}


def test_defaults_and_forms():
    cfg = parse_config(config(space={"particle.angle": [20, 120], "particle": {"leg": [0.1, 1.5]},
                                     "particle.diameter": {"range": [0.005, 0.1], "log": True},
                                     "model.packing_constant": [8, 12]}))
    spec = cfg.optimize
    assert spec.keys == ("particle.angle", "particle.leg", "particle.diameter", "model.packing_constant")
    assert spec.space[2].log and not spec.space[0].log
    assert not any(d.integer for d in spec.space)
    assert (spec.direction, spec.sampler, spec.trials, spec.constraints) == ("maximize", "tpe", 100, ())
    assert spec.startup == max(10, 4 * 4)
    assert spec.refine.rounds == 3 and spec.sign == 1.0
    # the design sections are unaffected: the optimize section is not part of the design's hash
    assert cfg.hash() == parse_config(BASE).hash()


def test_integer_keys():
    spec = parse_config(config(particle=STAR, space={"particle.arms": [3, 6], "particle.arm": [0.2, 1.0]})).optimize
    assert spec.space[0].integer and not spec.space[1].integer


def test_unit_coordinates_round_trip():
    spec = parse_config(config(space={"particle.diameter": {"range": [0.001, 0.1], "log": True}})).optimize
    dim = spec.space[0]
    assert dim.to_unit(0.01) == pytest.approx(0.5)
    assert dim.from_unit(dim.to_unit(0.037)) == pytest.approx(0.037)


BAD = [
    (config(space={"particle.angel": [20, 120]}), "optimize.space.particle.angel", "did you mean particle.angle"),
    (config(space={"particle.colour": [0, 1]}), "optimize.space.particle.colour", "is not a particle or model key"),
    (config(space={"sampling.samples": [1000, 2000]}), "optimize.space.sampling.samples", "not a particle or model key"),
    (config(space={"particle.kind": [0, 1]}), "optimize.space.particle.kind", "is not a numeric key"),
    (config(space={"particle.angle": [60, 60]}), "optimize.space.particle.angle", "is empty"),
    (config(space={"particle.angle": [120, 20]}), "optimize.space.particle.angle", "is reversed"),
    (config(space={"particle.angle": [20]}), "optimize.space.particle.angle", "expected [low, high]"),
    (config(space={"particle.angle": [20, "ninety"]}), "optimize.space.particle.angle[1]", "expected a number"),
    (config(space={"particle.angle": [20, 200]}), "optimize.space.particle.angle", "bound 200 is invalid"),
    (config(particle=BARBED, space={"particle.barb_length": [0.0, 0.3]}), "optimize.space.particle.barb_length",
     "bound 0.0 is invalid: particle.barb_length: must be positive"),
    (config(space={"particle.barb_length": [0.1, 0.3]}), "optimize.space.particle.barb_length",
     "does not apply to kind staple"),
    (config(particle=STAR, space={"particle.arms": [2.5, 6]}), "optimize.space.particle.arms", "whole numbers"),
    (config(space={"particle.leg": {"range": [0, 1], "log": True}}), "optimize.space.particle.leg", "positive low"),
    (config(space={"particle.leg": {"rang": [0.1, 1]}}), "optimize.space.particle.leg.rang", "did you mean"),
    (config(space={}), "optimize.space", "expected a mapping"),
    (config(objective="phi_tt"), "optimize.objective", "is not an output"),
    (config(objective="density"), "optimize.objective", "is not an output"),
    (config(direction="maximise"), "optimize.direction", "did you mean 'maximize'"),
    (config(constraints=["crossing_leg"]), "optimize.constraints", "did you mean 'crossing_legs'"),
    (config(sampler="bayes"), "optimize.sampler", "not one of tpe, cmaes, gp, random"),
    (config(trials=0), "optimize.trials", "must be >= 1"),
    (config(trails=10), "optimize.trails", "did you mean optimize.trials"),
    (config(time_budget=-5), "optimize.time_budget", "must be in (0, 1e+09]"),
    (config(batch=1.5), "optimize.batch", "whole number"),
    (config(refine={"share": 1.0}), "optimize.refine.share", "must be in [0, 1)"),
    (config(refine={"target_rse": 0}), "optimize.refine.target_rse", "must be in (0, 1)"),
    (config(refine={"candidates": 1}), "optimize.refine.candidates", "must be >= 2"),
    (config(refine={"round": 2}), "optimize.refine.round", "did you mean optimize.refine.rounds"),
    ({**BASE, "optimize": [1, 2]}, "optimize", "expected a mapping"),
]


@pytest.mark.parametrize("raw, key, rule", BAD)
def test_bad_section_exits_2_naming_the_key(tmp_path, capsys, raw, key, rule):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(raw))
    code = main(["optimize", str(path), "--store", str(tmp_path / "s.optuna.sqlite"), "-o", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1, err
    assert err.startswith(f"meshstaple: error: {key}:"), err
    assert rule in err, err
    assert not (tmp_path / "s.optuna.sqlite").exists()


def test_bad_override_names_the_key(tmp_path, capsys):
    path = tmp_path / "ok.yaml"
    path.write_text(yaml.safe_dump(config()))
    code = main(["optimize", str(path), "--store", str(tmp_path / "s.sqlite"),
                 "--set", "optimize.space.particle.angle=[90, 30]"])
    assert code == 2
    assert "optimize.space.particle.angle: the range [90, 30] is reversed" in capsys.readouterr().err


def test_section_parser_raises_input_error():
    with pytest.raises(InputError) as exc:
        parse_config(config(space={"model.packing_constant": [5, -1]}))
    assert exc.value.key == "optimize.space.model.packing_constant"


@pytest.mark.parametrize("flags, key", [(["--workers", "0"], "--workers"),
                                        (["--dask-local", "0"], "--dask-local"),
                                        (["--scale", "-1"], "--scale")])
def test_bad_flags_exit_2(tmp_path, capsys, flags, key):
    path = tmp_path / "ok.yaml"
    path.write_text(yaml.safe_dump(config()))
    assert main(["optimize", str(path), "--store", str(tmp_path / "s.sqlite"), *flags]) == 2
    assert capsys.readouterr().err.startswith(f"meshstaple: error: {key}:")


def test_config_without_section_exits_2(tmp_path, capsys):
    path = tmp_path / "plain.yaml"
    path.write_text(yaml.safe_dump(BASE))
    assert main(["optimize", str(path), "--store", str(tmp_path / "s.sqlite")]) == 2
    assert "optimize: the config has no optimize section" in capsys.readouterr().err


def test_shipped_optimize_configs_parse():
    from pathlib import Path

    from meshstaple.config import load_config

    folder = Path(__file__).resolve().parents[1] / "configs" / "optimize"
    names = sorted(p.name for p in folder.glob("*.yaml"))
    assert names == ["barbed_staple.yaml", "staple_4d.yaml", "theta_leg.yaml"]
    for name in names:
        spec = load_config(folder / name).optimize
        assert spec.objective == "phi_t" and spec.constraints == ("crossing_legs",)
    assert len(load_config(folder / "barbed_staple.yaml").optimize.space) >= 5
    assert load_config(folder / "staple_4d.yaml").optimize.keys == (
        "particle.angle", "particle.leg", "particle.diameter", "particle.twist")


def test_a_store_of_another_search_names_what_differs_in_words(tmp_path):
    from meshstaple.optimize.study import open_study

    store = tmp_path / "s.optuna.sqlite"
    open_study(parse_config(config()), store)
    with pytest.raises(InputError, match=r"holds another search \(its seed differs\)"):
        open_study(parse_config({**config(), "sampling": {"seed": 99}}), store)
    with pytest.raises(InputError, match=r"holds another search \(its base and seed differ\)"):
        open_study(parse_config({**config(), "particle": {"diameter": 0.09}, "sampling": {"seed": 99}}), store)
