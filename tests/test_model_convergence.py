"""The error-against-run-time report, and the mesh backend's convergence to
the exact capsule geometry."""

import json

import pytest

from meshstaple.cli import main
from meshstaple.config import load_config
from meshstaple.model.convergence import convergence_report
from tests.test_cli_errors import STANDARD


def test_mesh_excluded_volume_converges_to_capsule():
    cfg = load_config(STANDARD, ["sampling.samples=20000", "sampling.chunk=4096"])
    report = convergence_report(cfg, estimators=["plain"], backends=["capsule", "mesh"], segments=[8, 16, 32],
                                budget=0.6)
    bias = {c.segments: report.mesh_bias(c) for c in report.curves if c.backend == "mesh"}
    # inscribed polygons shrink the particle: the bias is negative and shrinks as n grows
    assert bias[8] < bias[16] < bias[32] <= 0
    assert abs(bias[32]) < 0.25 * abs(bias[8])


def test_convergence_cli_writes_table_figure_and_json(tmp_path, capsys):
    out_png, out_json = tmp_path / "r.png", tmp_path / "r.json"
    code = main(["convergence", str(STANDARD), "--budget", "0.5", "-o", str(out_png), "--json", str(out_json),
                 "--set", "sampling.chunk=4096", "--set", "sampling.samples=4096", "--set", "sampling.seed=7"])
    assert code == 0
    text = capsys.readouterr().out
    rows = {line.split()[0]: line.split() for line in text.splitlines()[2:-3]}
    assert sorted(rows) == ["plain/capsule", "rqmc/capsule", "union/capsule"]
    header = text.splitlines()[1].split()
    assert header[:5] == ["curve", "seed", "wall", "s", "samples"] and header[6] == "stderr"
    assert all(row[1] == "7" and float(row[2]) > 0 and int(row[3]) > 0 and float(row[5]) > 0 for row in rows.values())
    assert text.splitlines()[-2:] == [f"wrote {out_png}", f"wrote {out_json}"]
    data = json.loads(out_json.read_text())
    assert data["seed"] == 7
    assert {c["estimator"] for c in data["curves"]} == {"rqmc", "union", "plain"}
    for c in data["curves"]:
        assert c["seed"] == 7 and len(c["wall_s"]) >= 1
        assert len(c["wall_s"]) == len(c["value"]) == len(c["stderr"]) == len(c["samples"])
        assert all(s > 0 for s in c["stderr"]) and c["samples"] == sorted(c["samples"])
    assert out_png.stat().st_size > 10000


def test_exact_value_is_used_for_rods(tmp_path):
    cfg_path = tmp_path / "rod.yaml"
    cfg_path.write_text("particle:\n  kind: backbone\n  nodes: [[0, 0, 0], [1, 0, 0]]\n  edges: [[0, 1]]\n"
                        "  diameter: 0.05\nsampling:\n  samples: 4096\n  chunk: 4096\n")
    report = convergence_report(load_config(cfg_path), estimators=["union"], budget=0.3)
    assert report.exact is not None
    # the union estimator is exact for one segment pair
    assert abs(report.curves[0].values[-1] - report.exact) <= 1e-12 * report.exact


@pytest.mark.parametrize("budget, rule", [("inf", "must be finite, got inf"), ("nan", "must be finite, got nan"),
                                          ("0", "must be in (0, 1e+09], got 0.0"),
                                          ("-2", "must be in (0, 1e+09], got -2.0")])
def test_a_budget_that_is_not_a_finite_positive_time_is_refused_like_sampling_time_budget(tmp_path, capsys, budget,
                                                                                           rule):
    code = main(["convergence", str(STANDARD), "--budget", budget])
    captured = capsys.readouterr()
    assert code == 2 and captured.out == ""
    assert captured.err == f"meshstaple: error: --budget: {rule}\n"
    # the rule is sampling.time_budget's: the same words for the same value
    cfg = tmp_path / "budget.yaml"
    cfg.write_text(f"sampling:\n  time_budget: {float(budget)}\n".replace("nan", ".nan").replace("inf", ".inf"))
    assert main(["run", str(cfg)]) == 2
    assert capsys.readouterr().err == f"meshstaple: error: sampling.time_budget: {rule}\n"
