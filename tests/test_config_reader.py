"""The YAML reader: UTF-8, YAML 1.2 numbers, duplicate keys, nesting and alias limits, all fast and one line."""

import time

import pytest

from meshstaple.cli import main
from meshstaple.config import load_config
from meshstaple.config.reader import MAX_BYTES, parse_yaml
from meshstaple.errors import InputError


def run(tmp_path, capsys, data, *extra):
    path = tmp_path / "c.yaml"
    path.write_bytes(data if isinstance(data, bytes) else data.encode())
    code = main(["run", str(path), *extra])
    return code, capsys.readouterr().err


def one_line(err):
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


@pytest.mark.parametrize("text,value", [
    ("1:30", "1:30"), ("yes", "yes"), ("on", "on"), ("1_000", "1_000"), ("2001-12-14", "2001-12-14"),
    ("1e-3", 1e-3), ("1E+05", 1e5), (".5", 0.5), ("017", 17), ("0o17", 15), ("0x1F", 31), ("-.inf", -float("inf")),
    ("true", True), ("False", False), ("~", None), ("null", None), ("99999999999999999999", 99999999999999999999),
])
def test_yaml_12_core_schema(text, value):
    assert parse_yaml(f"a: {text}", "t") == {"a": value}


def test_sexagesimal_angle_is_refused_not_read_as_90(tmp_path, capsys):
    code, err = run(tmp_path, capsys, "particle:\n  angle: 1:30\n")
    assert code == 2 and one_line(err) == "meshstaple: error: particle.angle: expected a number, got str '1:30'"


def test_duplicate_keys_are_refused(tmp_path, capsys):
    code, err = run(tmp_path, capsys, "particle:\n  angle: 500\n  angle: 60\n")
    line = one_line(err)
    assert code == 2 and "c.yaml" in line and "duplicate key 'angle' (first at line 2)" in line and "line 3" in line


@pytest.mark.parametrize("data,rule", [
    ("particle:\n  kind: stäple\n".encode("latin-1"), "is not UTF-8 text (byte 0xe4"),
    ("particle:\n  angle: 60\n".encode("utf-16"), "is not UTF-8 text (byte 0xff at offset 0)"),
    (bytes(range(256)), "is not UTF-8 text"),
])
def test_files_that_are_not_utf8_are_named(tmp_path, capsys, data, rule):
    code, err = run(tmp_path, capsys, data)
    assert code == 2 and "c.yaml" in one_line(err) and rule in err


def test_a_utf8_byte_order_mark_is_fine(tmp_path):
    path = tmp_path / "bom.yaml"
    path.write_bytes(b"\xef\xbb\xbfparticle:\n  angle: 60\n")
    assert load_config(path).particle.angle == 60.0


def test_an_oversized_file_is_refused_before_parsing(tmp_path, capsys):
    code, err = run(tmp_path, capsys, b"#" * (MAX_BYTES + 1))
    assert code == 2 and "larger than 16777216 bytes" in one_line(err)


@pytest.mark.parametrize("where", ["file", "override"])
def test_deep_nesting_is_refused_fast(tmp_path, capsys, where):
    deep = "[" * 100000 + "]" * 100000
    t0 = time.perf_counter()
    if where == "file":
        code, err = run(tmp_path, capsys, f"particle:\n  angle: {deep}\n")
    else:
        code, err = run(tmp_path, capsys, "particle:\n  angle: 60\n", "--set", f"particle.angle={deep}")
    assert code == 2 and "nesting deeper than 32 levels" in one_line(err)
    assert time.perf_counter() - t0 < 5


def test_billion_laughs_exits_2_fast_with_a_short_message(tmp_path, capsys):
    levels = ['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for k in range(1, 10):
        levels.append(f"a{k}: &a{k} [" + ", ".join([f"*a{k - 1}"] * 9) + "]")
    t0 = time.perf_counter()
    code, err = run(tmp_path, capsys, "\n".join(levels) + "\nparticle:\n  kind: backbone\n  nodes: *a9\n")
    line = one_line(err)
    assert code == 2 and "more than 1000000 values once aliases are expanded" in line and len(line) < 200
    assert time.perf_counter() - t0 < 2


def test_a_small_alias_is_fine(tmp_path):
    path = tmp_path / "alias.yaml"
    path.write_text("particle:\n  kind: backbone\n  nodes: &n [[0, 0, 0], [1, 0, 0]]\n  edges: [[0, 1]]\n"
                    "model:\n  outputs: [v_ex]\n")
    assert load_config(path).particle.nodes == ((0, 0, 0), (1, 0, 0))


def test_an_alias_inside_its_own_anchor_is_refused():
    with pytest.raises(InputError, match="alias \\*x is used inside its own anchor"):
        parse_yaml("a: &x [1, *x]", "t")


def test_a_huge_value_is_shown_cut(tmp_path, capsys):
    code, err = run(tmp_path, capsys, "particle:\n  angle: '" + "x" * 1_000_000 + "'\n")
    line = one_line(err)
    assert code == 2 and line.startswith("meshstaple: error: particle.angle: expected a number") and len(line) < 200


def test_a_huge_unknown_key_is_shown_cut(tmp_path, capsys):
    code, err = run(tmp_path, capsys, "particle:\n  " + "k" * 100000 + ": 1\n")
    assert code == 2 and len(one_line(err)) < 300
