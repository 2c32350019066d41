"""The SQLite sweep store: schema, one row per design, new columns, CSV export."""

import csv
import math
import sqlite3

import pytest

from meshstaple.cli import main
from meshstaple.config import parse_config
from meshstaple.errors import InputError
from meshstaple.sweep.grid import expand
from meshstaple.sweep.store import Store, design_row, unique_designs, varying


def designs(outputs=("v_ex", "phi"), samples=2000):
    cfg = parse_config({"model": {"outputs": list(outputs)}, "sampling": {"samples": samples, "seed": 3},
                        "sweep": {"grid": {"particle.angle": [60, 90], "particle.leg": [0.3, 0.5]}}}, name="s")
    return expand(cfg).designs


def outcome(design, results):
    return {"results": results, "samples": 2000, "seed": design.seed, "wall_s": 0.01, "backend": "capsule",
            "version": "test", "notes": []}


def test_one_row_per_design_with_every_column(tmp_path):
    path = tmp_path / "s.sqlite"
    ds = designs()
    with Store(path) as st:
        for k, d in enumerate(ds):
            st.add(design_row(d, 3, outcome(d, {"v_ex": (0.2 + k, 1e-3, 2000), "phi": (50.0, 0.1, 2000)})))
        st.add(design_row(ds[0], 3, outcome(ds[0], {"v_ex": (9.0, 1.0, 1), "phi": (1.0, 1.0, 1)})))  # ignored
        assert len(st) == 4 and st.finished() == {d.key for d in ds}
        assert st.outputs() == ["v_ex", "phi"]
        rows = st.rows()
    assert rows[0]["v_ex"] == 0.2 and rows[0]["v_ex_stderr"] == 1e-3 and rows[0]["v_ex_n"] == 2000
    for name in ("config_hash", "design_index", "seed", "base_seed", "samples", "wall_s", "version", "backend",
                 "finished_at", "config", "particle.angle", "particle.leg", "particle.crown", "model.orientation",
                 "sampling.samples"):
        assert name in rows[0], name
    assert "sampling.seed" not in rows[0]
    assert [r["design_index"] for r in rows] == [0, 1, 2, 3]
    assert rows[3]["seed"] == ds[3].seed and rows[3]["base_seed"] == 3
    db = sqlite3.connect(path)
    assert db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"


def test_new_outputs_add_columns_and_nan_is_null(tmp_path):
    ds = designs()
    with Store(tmp_path / "s.sqlite") as st:
        st.add(design_row(ds[0], 3, outcome(ds[0], {"v_ex": (0.2, 1e-3, 10)})))
        st.add(design_row(ds[1], 3, outcome(ds[1], {"v_ex": (0.3, 1e-3, 10), "p_et": (math.nan, math.nan, 10)})))
        rows = st.rows()
        assert "p_et" in st.outputs()
    assert rows[0]["p_et"] is None and rows[1]["p_et"] is None and rows[1]["p_et_n"] == 10


def test_missing_or_foreign_store(tmp_path):
    with pytest.raises(InputError, match="no such store"):
        Store(tmp_path / "nope.sqlite", create=False)
    junk = tmp_path / "junk.sqlite"
    junk.write_text("not a database at all" * 100)
    with pytest.raises(InputError, match="not a meshstaple store"):
        Store(junk, create=False)
    other = tmp_path / "other.sqlite"
    sqlite3.connect(other).execute("CREATE TABLE x (a)")
    with pytest.raises(InputError, match="not a meshstaple store"):
        Store(other, create=False)


def test_results_csv_round_trip(tmp_path, capsys):
    path = tmp_path / "s.sqlite"
    ds = designs()
    with Store(path) as st:
        for k, d in enumerate(ds):
            st.add(design_row(d, 3, outcome(d, {"v_ex": (0.1 / (k + 3), 1 / 7e4, 2000),
                                                "p_et": (math.nan if k == 0 else 1 / 3, 1e-3, 2000)})))
        rows, columns = st.rows(), st.columns
    out = tmp_path / "out.csv"
    assert main(["results", str(path), "--csv", str(out)]) == 0
    text = capsys.readouterr().out
    assert "4 designs" in text and "particle.angle: 2 values" in text
    with open(out, newline="") as fh:
        back = list(csv.DictReader(fh))
    assert list(back[0]) == columns and len(back) == len(rows)
    for row, got in zip(rows, back):
        for name in columns:
            want = row[name]
            if want is None:
                assert got[name] == ""
            elif isinstance(want, float):
                assert float(got[name]) == want
            else:
                assert got[name] == str(want)


def test_results_of_missing_store_exits_2(tmp_path, capsys):
    assert main(["results", str(tmp_path / "none.sqlite")]) == 2
    assert "no such store" in capsys.readouterr().err


def test_unique_designs_keeps_the_most_samples():
    base = {"particle.angle": 60.0, "model.orientation": "isotropic", "design_index": 0, "config_hash": "a"}
    rows = [dict(base, samples=100, finished_at="1", v=1), dict(base, samples=300, finished_at="0", v=2,
                                                                config_hash="b"),
            dict(base, **{"particle.angle": 90.0}, samples=5, finished_at="2", v=3, config_hash="c")]
    kept = unique_designs(rows)
    assert [r["v"] for r in kept] == [2, 3]
    assert varying(kept) == {"particle.angle": [60.0, 90.0]}


def one_error_line(capsys):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("meshstaple: error: "), err
    return err[0]


def shown_path(path):
    """The store's path as an error line names it (a long one cut in its middle)."""
    return InputError(str(path), "").key


def written_store(tmp_path):
    path = tmp_path / "s.sqlite"
    with Store(path) as st:
        for k, d in enumerate(designs()):
            st.add(design_row(d, 3, outcome(d, {"v_ex": (0.1 + k, 1e-3, 2000)})))
    for extra in ("-wal", "-shm"):
        (tmp_path / f"s.sqlite{extra}").unlink(missing_ok=True)
    return path


@pytest.mark.parametrize("command", [["results", "{p}"], ["results", "{p}", "--optimum"],
                                     ["results", "{p}", "--csv", "{d}/o.csv"], ["plot", "{p}", "-o", "{d}/f"]])
def test_foreign_schema_is_one_line_naming_the_store(tmp_path, capsys, command):
    path = tmp_path / "f.sqlite"
    db = sqlite3.connect(path)
    db.execute("CREATE TABLE designs (id INTEGER, name TEXT)")
    db.commit()
    db.close()
    assert main([a.format(p=path, d=tmp_path) for a in command]) == 2
    line = one_error_line(capsys)
    assert f"{shown_path(path)}: not a meshstaple store" in line and "config_hash" in line


def test_corrupt_pages_are_one_line_naming_the_store(tmp_path, capsys):
    path = written_store(tmp_path)
    data = bytearray(path.read_bytes())
    data[len(data) - 4000:len(data) - 8] = bytes(range(256)) * 15 + bytes(range(232))
    path.write_bytes(bytes(data))
    assert main(["results", str(path), "--csv", str(tmp_path / "o.csv")]) == 2
    assert f"{shown_path(path)}: not a meshstaple store, or a corrupt one" in one_error_line(capsys)


def test_folders_where_files_go(tmp_path, capsys):
    path = written_store(tmp_path)
    (tmp_path / "d").mkdir()
    assert main(["results", str(tmp_path / "d")]) == 2
    assert "is a folder; a store is one SQLite file" in one_error_line(capsys)
    assert main(["results", str(path), "--csv", str(tmp_path / "d")]) == 2
    assert "is a folder; give the CSV file's name" in one_error_line(capsys)
    assert main(["results", str(path), "--csv", str(tmp_path / "no" / "o.csv")]) == 2
    assert "does not exist" in one_error_line(capsys)
    assert main(["plot", str(path), "-o", str(path)]) == 2
    assert "-o: " in one_error_line(capsys)


def test_a_broken_optuna_store_is_one_line_naming_it(tmp_path, capsys):
    path = tmp_path / "s.optuna.sqlite"
    db = sqlite3.connect(path)
    db.execute("CREATE TABLE studies (study_id INTEGER PRIMARY KEY, study_name TEXT)")
    db.execute("INSERT INTO studies VALUES (1, 'meshstaple')")
    db.execute("CREATE TABLE trials (nonsense TEXT)")
    db.commit()
    db.close()
    assert main(["plot", str(path), "-o", str(tmp_path / "figs")]) == 2
    line = one_error_line(capsys)
    assert line.removeprefix("meshstaple: error: ").split(": ")[0].endswith(path.name)  # cut in its middle
    assert ": not a meshstaple Optuna store, or a corrupt one: no such column" in line
