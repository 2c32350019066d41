"""Bad input: one clear line on stderr naming the key, exit code 2, no traceback."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from meshstaple.cli import main
from meshstaple.plots.formats import image_formats

STANDARD = Path(__file__).resolve().parents[1] / "configs" / "standard_staple.yaml"


def run_cli(args, capsys):
    code = main(args)
    captured = capsys.readouterr()
    return code, captured.err


def write(tmp_path, text, name="bad.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


CASES = [
    ("particle:\n  angel: 60\n", "particle.angel", "did you mean particle.angle"),
    ("particle:\n  angle: sixty\n", "particle.angle", "expected a number"),
    ("particle:\n  leg: -0.5\n", "particle.leg", "positive"),
    ("particle:\n  crown: 0\n", "particle.crown", "positive"),
    ("particle:\n  diameter: 0\n", "particle.diameter", "positive"),
    ("particle:\n  angle: 200\n", "particle.angle", "outside [0, 180]"),
    ("particle:\n  angle: -1\n", "particle.angle", "outside [0, 180]"),
    ("particle:\n  leg: 0.9\n  angle: 30\n", "particle.leg", "legs cross"),
    ("particle:\n  kind: backbone\n  nodes: [[0,0,0],[1,0,0]]\n  edges: [[0,1]]\n  nets: [[0,1,7]]\n",
     "particle.nets[0]", "nodes are 0..1"),
    ("particle:\n  kind: backbone\n  nodes: [[0,0,0],[1,0,0]]\n  edges: [[0,5]]\n", "particle.edges", "outside"),
    ("particle:\n  kind: stapel\n", "particle.kind", "did you mean 'staple'"),
    ("particle:\n  cross_section: hexagon\n", "particle.cross_section", "not one of"),
    ("sampling:\n  samples: 1.5\n", "sampling.samples", "whole number"),
    ("sampling:\n  backend: gpu\n", "sampling.backend", "not one of"),
    ("model:\n  outputs: [v_ex, phi_tt]\n", "model.outputs", "did you mean 'phi_t'"),
    ("modle:\n  outputs: [v_ex]\n", "modle", "did you mean model"),
    ("", "bad.yaml", "empty"),
    ("particle: [1, 2\n", "bad.yaml", "malformed YAML"),
    ("- just\n- a list\n", "bad", "expected a mapping"),
]


@pytest.mark.parametrize("text,key,rule", CASES)
def test_bad_config_exits_2_naming_the_key(tmp_path, capsys, text, key, rule):
    code, err = run_cli(["run", write(tmp_path, text)], capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert key in lines[0] and rule in lines[0], lines[0]


def test_bad_override_names_the_key(capsys):
    code, err = run_cli(["run", str(STANDARD), "--set", "particle.angle=500"], capsys)
    assert code == 2 and "particle.angle" in err and "500" in err


def test_missing_file(capsys, tmp_path):
    code, err = run_cli(["run", str(tmp_path / "nope.yaml")], capsys)
    assert code == 2 and "nope.yaml" in err and "cannot read" in err


def test_no_traceback_in_a_real_process(tmp_path):
    path = write(tmp_path, "particle:\n  angel: 60\n")
    proc = subprocess.run([sys.executable, "-m", "meshstaple.cli", "run", path], capture_output=True, text=True)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip().startswith("meshstaple: error: particle.angel")


def test_override_sets_values(tmp_path):
    from meshstaple.config import load_config

    cfg = load_config(STANDARD, ["particle.angle=60", "sampling.seed=3", "model.outputs=[v_ex]"])
    assert cfg.particle.angle == 60 and cfg.sampling.seed == 3 and cfg.model.outputs == ("v_ex",)


def test_with_values_round_trips_every_kind(tmp_path):
    from meshstaple.config import load_config

    custom = load_config(STANDARD.parent / "custom_backbone.yaml")
    assert custom.with_values({"particle.diameter": 0.05}).particle.diameter == 0.05
    square = load_config(STANDARD, ["particle.cross_section={rectangle: [0.03, 0.05]}"])
    again = square.with_values({"particle.angle": 60})
    assert again.particle.cross_section == ("rectangle", (0.03, 0.05)) and again.particle.angle == 60
    assert again.with_values({}).hash() == again.hash()


def test_tbt_readings_the_mesh_engine_refuses_fail_up_front(capsys):
    square = str(STANDARD.parent / "square_thick_staple.yaml")
    code, err = run_cli(["run", square, "--set", "model.outputs=[p_t]", "--set", "sampling.backend=capsule"], capsys)
    assert code == 2 and "sampling.backend" in err and "round" in err
    code, err = run_cli(["run", square, "--set", "model.outputs=[p_t]", "--set", "model.crossing=surface",
                         "--set", "model.trap=corner"], capsys)
    assert code == 2 and err.startswith("meshstaple: error: model.trap:") and "centreline" in err


def test_a_key_the_run_does_not_read_is_a_note_in_the_table_and_the_json(tmp_path, capsys):
    out = tmp_path / "r.json"
    argv = ["run", str(STANDARD), "--set", "model.outputs=[v_ex]", "--set", "sampling.samples=512",
            "--set", "model.sampling_radius=0.1", "--json", str(out)]
    assert main(argv) == 0
    note = "model.sampling_radius: used only by the plain estimator; this run uses rqmc"
    assert f"note: {note}" in capsys.readouterr().out
    result = json.loads(out.read_text())
    assert note in result["notes"] and result["extra"]["sampling_radius"] is None


def test_an_undefined_error_reads_undefined_in_the_table_with_its_note(capsys):
    argv = ["run", str(STANDARD), "--set", "model.outputs=[v_ex, phi]", "--set", "sampling.samples=1",
            "--set", "sampling.estimator=plain"]
    assert main(argv) == 0
    table = capsys.readouterr().out.splitlines()
    v_ex = next(ln for ln in table if ln.startswith("v_ex ")).split()
    assert v_ex[2] == "undefined"  # one sample has no spread
    assert not any(w in ("nan", "inf", "-inf") for ln in table if not ln.startswith("note:") for w in ln.split()[2:])
    assert any(ln.startswith("note: v_ex is given without a standard error") for ln in table)


def test_convergence_segments_without_the_mesh_backend_is_refused(capsys):
    code, err = run_cli(["convergence", str(STANDARD), "--segments", "8"], capsys)
    assert code == 2 and err.count("\n") == 1
    assert err.startswith("meshstaple: error: --segments: used only by the mesh backend; --backends is capsule")


IMAGE_FORMATS = ", ".join("." + f for f in image_formats())


def test_the_image_formats_are_matplotlibs():
    assert {"png", "pdf", "svg", "jpg"} <= set(image_formats()) and "xyz" not in image_formats()


@pytest.mark.parametrize("command, flag, rule", [
    (["show", "{cfg}", "-o", "{tmp}/s.xyz"], "-o", "{tmp}/s.xyz has '.xyz'; an image is written as one of " + IMAGE_FORMATS),
    (["show", "{cfg}", "--pairs", "-o", "{tmp}/p.xyz"], "-o", "has '.xyz'; an image is written as one of "),
    (["show", "{cfg}", "-o", "{tmp}/s"], "-o", "{tmp}/s has no suffix; an image is written as one of "),
    (["show", "{cfg}", "-o", "{tmp}/none/s.png"], "-o", "the folder {tmp}/none does not exist"),
    (["show", "{cfg}", "-o", "{tmp}"], "-o", "{tmp} is a folder; -o names the file that is written"),
    (["convergence", "{cfg}", "-o", "{tmp}/cv.xyz"], "-o", "has '.xyz'; an image is written as one of "),
    (["convergence", "{cfg}", "--json", "{tmp}/none/cv.json"], "--json", "the folder {tmp}/none does not exist"),
    (["run", "{cfg}", "--json", "{tmp}/none/r.json"], "--json", "the folder {tmp}/none does not exist"),
])
def test_an_output_that_cannot_be_written_is_refused_before_the_config_is_read(tmp_path, capsys, command, flag, rule):
    # the config does not exist: the output is checked first, so its error is the one line
    fill = {"cfg": str(tmp_path / "never_read.yaml"), "tmp": str(tmp_path)}
    code, err = run_cli([a.format(**fill) for a in command], capsys)
    assert code == 2 and err.count("\n") == 1
    assert err.startswith(f"meshstaple: error: {flag}: ") and rule.format(**fill) in err, err


def test_pickup_scene_in_a_missing_folder_is_refused_before_the_bundles(tmp_path, capsys):
    code, err = run_cli(["pickup", str(STANDARD), "-o", str(tmp_path / "out"), "--scene", str(tmp_path / "no/b.ply")],
                        capsys)
    assert code == 2 and err == f"meshstaple: error: --scene: the folder {tmp_path / 'no'} does not exist; --scene " \
                                "writes into an existing folder\n"
    assert not (tmp_path / "out" / "bundles").exists()


@pytest.mark.parametrize("name, magic", [("design.svg", b"<?xml"), ("design.PDF", b"%PDF")])
def test_show_writes_the_file_it_names(tmp_path, capsys, name, magic):
    path = tmp_path / name
    assert main(["show", str(STANDARD), "-o", str(path)]) == 0
    assert capsys.readouterr().out == f"wrote {path}\n"
    assert path.read_bytes().startswith(magic) and sorted(tmp_path.iterdir()) == [path]
