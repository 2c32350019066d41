"""Sweep grids: Cartesian product, filters, factory rejections, derived seeds, bad specs."""

import math

import pytest
import yaml

from meshstaple.cli import main
from meshstaple.config import load_config, parse_config
from meshstaple.errors import InputError
from meshstaple.sweep.grid import crossing_legs, design_seed, expand


def sweep_config(grid, skip=(), **sections):
    raw = {"model": {"outputs": ["v_ex", "phi"]}, "sampling": {"samples": 2000, "seed": 7}}
    for name, body in sections.items():
        raw.setdefault(name, {}).update(body)
    raw["sweep"] = {"grid": grid, "skip": list(skip)}
    return parse_config(raw, name="t")


def test_cartesian_product_row_major():
    cfg = sweep_config({"particle.angle": [60, 90, 120], "particle.leg": {"linspace": [0.2, 0.6, 3]}})
    grid = expand(cfg)
    assert grid.total == 9 and len(grid.designs) == 9
    assert [d.index for d in grid.designs] == list(range(9))
    assert grid.designs[1].values == (("particle.angle", 60), ("particle.leg", pytest.approx(0.4)))
    assert grid.designs[3].config.particle.angle == 90.0
    assert grid.designs[5].config.particle.leg == pytest.approx(0.6)


def test_crossing_legs_are_skipped_with_a_count():
    angles, legs = [20.0, 45.0, 60.0, 90.0], [0.3, 0.6, 0.9, 1.2]
    cfg = sweep_config({"particle.angle": angles, "particle.leg": legs}, skip=["crossing_legs"])
    grid = expand(cfg)
    cross = sum(2 * w * math.cos(math.radians(a)) > 1 for a in angles for w in legs)
    assert cross > 0
    assert grid.skipped == {"crossing_legs": cross}
    assert len(grid.designs) == 16 - cross and not grid.rejected
    assert not any(crossing_legs(d.config) for d in grid.designs)


def test_factory_rejections_are_counted_not_raised():
    cfg = sweep_config({"particle.angle": [20.0, 90.0], "particle.leg": [0.3, 1.2]})
    grid = expand(cfg)
    assert len(grid.rejected) == 1 and len(grid.designs) == 3
    values, why = grid.rejected[0]
    assert values == {"particle.angle": 20.0, "particle.leg": 1.2} and "legs cross" in why


def test_twisted_legs_do_not_cross():
    cfg = sweep_config({"particle.twist": [0.0, 90.0]}, skip=["crossing_legs"], particle={"angle": 20, "leg": 1.2})
    grid = expand(cfg)
    assert grid.skipped == {"crossing_legs": 1}
    assert [d.config.particle.twist for d in grid.designs] == [90.0]


def test_seed_is_a_function_of_the_design_alone():
    a = expand(sweep_config({"particle.angle": [60, 90], "particle.leg": [0.3, 0.5]}))
    b = expand(sweep_config({"particle.leg": [0.5, 0.3, 0.4], "particle.angle": [90.0, 60.0]},
                            model={"outputs": ["v_ex"]}, sampling={"samples": 5000}))
    seeds_a = {(d.config.particle.angle, d.config.particle.leg): d.seed for d in a.designs}
    seeds_b = {(d.config.particle.angle, d.config.particle.leg): d.seed for d in b.designs}
    assert all(seeds_b[k] == s for k, s in seeds_a.items())
    assert len(set(seeds_b.values())) == len(seeds_b)
    for d in b.designs:
        assert d.config.sampling.seed == d.seed == design_seed(7, d.config)
        assert 0 <= d.seed < 2**63
        assert d.key == d.config.hash()
    c = expand(sweep_config({"particle.angle": [60, 90], "particle.leg": [0.3, 0.5]}, sampling={"seed": 8}))
    assert not {d.seed for d in c.designs} & set(seeds_a.values())


def test_repeated_values_make_one_design():
    grid = expand(sweep_config({"particle.angle": [60, 60.0, 90]}))
    assert len(grid.designs) == 2 and grid.duplicates == 1


def test_no_sweep_section():
    with pytest.raises(InputError, match="^sweep:"):
        expand(parse_config({"particle": {"angle": 60}}))


def test_one_linspace_point_is_its_start_when_start_is_stop():
    grid = expand(sweep_config({"particle.angle": {"linspace": [60, 60, 1]}}))
    assert grid.total == 1 and grid.designs[0].config.particle.angle == 60.0


BAD_SPECS = [
    ({"particle.angel": [60]}, None, "sweep.grid.particle.angel"),
    ({"sampling.samples": [10]}, None, "sweep.grid.sampling.samples"),
    ({"particle.angle": {"linspace": [20, 120]}}, None, "sweep.grid.particle.angle.linspace"),
    ({"particle.angle": {"linspace": [20, 120, 0]}}, None, "sweep.grid.particle.angle.linspace[2]"),
    ({"particle.angle": {"linspace": [20, 120, 1]}}, None, "sweep.grid.particle.angle.linspace[2]"),
    ({"particle.angle": {"linspace": ["a", 120, 3]}}, None, "sweep.grid.particle.angle.linspace[0]"),
    ({"particle.angle": {"range": [20, 120, 3]}}, None, "sweep.grid.particle.angle"),
    ({"particle.angle": []}, None, "sweep.grid.particle.angle"),
    ({"particle.angle": [60, 200]}, None, "sweep.grid.particle.angle"),
    ({"particle.angle": [60]}, ["crossing_leg"], "sweep.skip"),
    ({}, None, "sweep.grid"),
]


@pytest.mark.parametrize("grid, skip, key", BAD_SPECS)
def test_bad_sweep_specs_exit_2_naming_the_key(tmp_path, capsys, grid, skip, key):
    sweep = {"grid": grid}
    if skip is not None:
        sweep["skip"] = skip
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump({"model": {"outputs": ["v_ex"]}, "sweep": sweep}))
    assert main(["sweep", str(path), "--store", str(tmp_path / "s.sqlite"), "--dry-run"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"meshstaple: error: {key}:"), err
    assert len(err.splitlines()) == 1


def test_missing_sweep_section_exits_2(tmp_path, capsys):
    path = tmp_path / "plain.yaml"
    path.write_text(yaml.safe_dump({"particle": {"angle": 60}}))
    assert main(["sweep", str(path), "--store", str(tmp_path / "s.sqlite")]) == 2
    assert "sweep: the config has no sweep section" in capsys.readouterr().err


@pytest.mark.parametrize("flags, key", [(["--workers", "0"], "--workers"),
                                        (["--dask-local", "1", "--workers", "2"], "--workers"),
                                        (["--dask-local", "0"], "--dask-local")])
def test_bad_executor_flags_exit_2(tmp_path, capsys, flags, key):
    path = tmp_path / "ok.yaml"
    path.write_text(yaml.safe_dump({"model": {"outputs": ["v_ex"]}, "sampling": {"samples": 1000},
                                    "sweep": {"grid": {"particle.angle": [60, 90]}}}))
    assert main(["sweep", str(path), "--store", str(tmp_path / "s.sqlite"), *flags]) == 2
    assert capsys.readouterr().err.startswith(f"meshstaple: error: {key}:")


def test_dry_run_counts(tmp_path, capsys):
    path = tmp_path / "map.yaml"
    path.write_text(yaml.safe_dump({"sweep": {"grid": {"particle.angle": {"linspace": [20, 120, 11]},
                                                       "particle.leg": {"linspace": [0.1, 1.5, 8]}},
                                              "skip": ["crossing_legs"]}}))
    assert main(["sweep", str(path), "--store", str(tmp_path / "s.sqlite"), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("88 grid designs: skipped ") and "crossing_legs" in out


def test_counts_of_one_are_singular(tmp_path, capsys):
    path = tmp_path / "one.yaml"
    path.write_text(yaml.safe_dump({"model": {"outputs": ["v_ex"]}, "sampling": {"samples": 2000},
                                    "sweep": {"grid": {"particle.angle": [60]}}}))
    store = tmp_path / "s.sqlite"
    assert main(["sweep", str(path), "--store", str(store), "--dry-run"]) == 0
    assert capsys.readouterr().out.startswith("1 grid design: skipped none; 0 rejected by the particle factory; "
                                              "1 to store")
    assert main(["sweep", str(path), "--store", str(store), "--workers", "1"]) == 0
    assert "stored 1 design in " in capsys.readouterr().out
    assert main(["results", str(store)]) == 0
    assert capsys.readouterr().out.startswith(f"{store}: 1 design; outputs v_ex")


def test_a_set_grid_key_reads_as_its_dotted_key(tmp_path):
    # --set splits every dot: sweep.grid.particle.angle=[..] arrives as grid: {particle: {angle: [..]}}
    raw = {"model": {"outputs": ["v_ex", "phi"]}, "sampling": {"samples": 2000, "seed": 7},
           "sweep": {"grid": {"particle.leg": [0.3, 0.6]}}}
    path = tmp_path / "t.yaml"
    path.write_text(yaml.safe_dump(raw))
    cfg = load_config(path, ["sweep.grid.particle.angle=[60, 90]", "sweep.grid.model.packing_constant=[5, 6]"])
    dotted = sweep_config({"particle.leg": [0.3, 0.6], "particle.angle": [60, 90], "model.packing_constant": [5, 6]})
    assert cfg.sweep == dotted.sweep
    assert [d.config.hash() for d in expand(cfg).designs] == [d.config.hash() for d in expand(dotted).designs]
    with pytest.raises(InputError, match=r"^sweep.grid.particle.angel: is not a particle or model key; did you "
                                         r"mean particle.angle"):
        load_config(path, ["sweep.grid.particle.angel=[60, 90]"])
