"""An embedded SQLite store of sweep results: one row per finished design.

The store is one SQLite file in WAL mode, written by each sweep's driver
with one transaction per finished design, so a sweep killed at any moment
(even by SIGKILL) keeps every row it reported as finished and resumes by
skipping the designs already stored. Two sweeps may write one store at
once: each skips what the other has stored, and a design both ran is
stored once.

Schema
------
``designs`` (one row per design, primary key ``config_hash``):

============================  ===========================================
column                        meaning
============================  ===========================================
``config_hash``               ``Config.hash()`` of the design as run
``design_index``              position in the grid of the sweep that ran it
``seed``, ``base_seed``       the design's derived seed and the sweep's
``samples``                   Monte Carlo samples over all stages
``wall_s``                    wall time of the design [s]
``version``, ``backend``      meshstaple version, geometry backend
``finished_at``               UTC time the row was written (ISO 8601)
``notes``                     the run's notes, ``; ``-separated
``config``                    the full design config as JSON
``particle.*``, ``model.*``,  every parameter (lists as JSON text;
``sampling.*``                ``sampling.seed`` is the ``seed`` column)
``<out>``, ``<out>_stderr``,  each output's value, standard error and
``<out>_n``                   sample count (NULL when undefined)
============================  ===========================================

Columns are added when a row brings a new one (a new output), so the
store is agnostic of which outputs a sweep asks for. ``meta`` holds
key/value text: the sweep config (``sweep_config``), its grid keys
(``grid``), the name and the schema version.
"""

from __future__ import annotations

import csv
import json
import math
import sqlite3
import time
from contextlib import contextmanager
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from meshstaple.errors import InputError

__all__ = ["Store", "FIXED_COLUMNS", "design_row", "parameter_columns", "varying", "unique_designs"]

SCHEMA_VERSION = "1"
FIXED_COLUMNS = (
    ("config_hash", "TEXT PRIMARY KEY"),
    ("design_index", "INTEGER"),
    ("seed", "INTEGER"),
    ("base_seed", "INTEGER"),
    ("samples", "INTEGER"),
    ("wall_s", "REAL"),
    ("version", "TEXT"),
    ("backend", "TEXT"),
    ("finished_at", "TEXT"),
    ("notes", "TEXT"),
    ("config", "TEXT"),
)


def _quote(name: str) -> str:
    return '"' + name.replace('"', '""') + '"'


def _sql_type(value: Any) -> str:
    if isinstance(value, bool) or isinstance(value, int):
        return "INTEGER"
    if isinstance(value, float):
        return "REAL"
    return "TEXT"


def _cell(value: Any) -> Any:
    """A Python value as an SQLite cell: lists as JSON, NaN as NULL."""
    if value is None or isinstance(value, (str, int)):
        return value
    if isinstance(value, float):
        return value if not math.isnan(value) else None
    return json.dumps(value, default=list)


def parameter_columns(config) -> dict[str, Any]:
    """Every parameter of a design as ``section.key`` columns (``sampling.seed`` left out)."""
    out = {}
    for section, body in config.to_dict().items():
        for key, value in body.items():
            if (section, key) != ("sampling", "seed"):
                out[f"{section}.{key}"] = _cell(value)
    return out


def design_row(design, base_seed: int, outcome: dict) -> dict[str, Any]:
    """The store row of a finished design.

    Parameters
    ----------
    design : meshstaple.sweep.grid.Design
    base_seed : int
    outcome : dict
        What :func:`meshstaple.sweep.run.run_design` returned for it.
    """
    row = {
        "config_hash": design.key,
        "design_index": design.index,
        "seed": outcome["seed"],
        "base_seed": base_seed,
        "samples": outcome["samples"],
        "wall_s": outcome["wall_s"],
        "version": outcome["version"],
        "backend": outcome["backend"],
        "finished_at": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "notes": "; ".join(outcome.get("notes", ())) or None,
        "config": json.dumps(design.config.to_dict(), sort_keys=True, default=list),
    }
    row.update(parameter_columns(design.config))
    for name, (value, stderr, n) in outcome["results"].items():
        row[name] = _cell(float(value))
        row[f"{name}_stderr"] = _cell(float(stderr))
        row[f"{name}_n"] = int(n)
    return row


class Store:
    """A sweep's SQLite store.

    Parameters
    ----------
    path : str or Path
    create : bool
        Create the file (and its folder) if missing; otherwise a missing or
        unreadable file raises :class:`InputError`.

    Several processes may write one store at once (two sweeps of one
    config, on one host or on a shared file system whose locks SQLite
    trusts, see docs/sweeps.md): the schema is made and widened inside
    write transactions, and a design is stored once (its config hash is the
    primary key; a second copy is ignored).

    A file that is not SQLite, an SQLite file of another schema, or a
    corrupt store raises :class:`InputError` naming the path, whichever
    method meets it first.

    Use as a context manager, or call :meth:`close`.
    """

    def __init__(self, path: str | Path, create: bool = True):
        self.path = Path(path)
        if self.path.is_dir():
            raise InputError(str(self.path), "is a folder; a store is one SQLite file (e.g. results/name.sqlite)")
        if not create and not self.path.is_file():
            raise InputError(str(self.path), "no such store (run meshstaple sweep first)")
        if create:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        self._db = None
        with self._guard():
            self._db = sqlite3.connect(str(self.path), timeout=60.0, isolation_level=None)
            self._wal()
            self._db.execute("PRAGMA synchronous=FULL")
            if create:
                self._create()
            self._columns = self._read_columns()
        missing = [n for n, _ in FIXED_COLUMNS if n not in self._columns]
        if missing:
            self.close()
            what = "no designs table" if not self._columns else f"its designs table has no {', '.join(missing[:3])}"
            raise InputError(str(self.path), f"not a meshstaple store: {what}")

    def _wal(self, tries: int = 600) -> None:
        """Switch to write-ahead logging. Two processes opening a new file at once can meet a lock
        that SQLite reports at once instead of waiting on (the change of journal mode takes it), so
        the switch is retried for up to a minute."""
        for attempt in range(tries):
            try:
                self._db.execute("PRAGMA journal_mode=WAL")
                return
            except sqlite3.OperationalError as exc:
                if "locked" not in str(exc) or attempt == tries - 1:
                    raise
                time.sleep(0.1)

    @contextmanager
    def _guard(self):
        """SQLite's errors on this file as one :class:`InputError` naming it."""
        try:
            yield
        except sqlite3.DatabaseError as exc:
            if self._db is not None and isinstance(exc, sqlite3.OperationalError) and "locked" in str(exc):
                raise InputError(str(self.path), f"the store stayed locked by another process: {exc}") from None
            raise InputError(str(self.path), f"not a meshstaple store, or a corrupt one: {exc}") from None

    # -- schema ----------------------------------------------------------------

    def _create(self) -> None:
        cols = ", ".join(f"{_quote(n)} {t}" for n, t in FIXED_COLUMNS)
        with self._transaction():
            self._db.execute(f"CREATE TABLE IF NOT EXISTS designs ({cols})")
            self._db.execute("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT)")
            self._db.execute("INSERT OR IGNORE INTO meta VALUES ('schema_version', ?)", (SCHEMA_VERSION,))

    def _read_columns(self) -> list[str]:
        return [r[1] for r in self._db.execute("PRAGMA table_info(designs)")]

    @contextmanager
    def _transaction(self):
        """A write transaction: the store's write lock is held from its start (another writer waits)."""
        with self._guard():
            self._db.execute("BEGIN IMMEDIATE")
            try:
                yield
            except BaseException:
                self._db.execute("ROLLBACK")
                raise
            self._db.execute("COMMIT")

    # -- writing ---------------------------------------------------------------

    def add(self, row: dict[str, Any]) -> None:
        """Write one finished design in its own transaction (new columns added; a stored design is kept)."""
        with self._transaction():
            if any(name not in self._columns for name in row):
                self._columns = self._read_columns()  # another writer may have added them since
            for name, value in row.items():
                if name not in self._columns:
                    self._db.execute(f"ALTER TABLE designs ADD COLUMN {_quote(name)} {_sql_type(value)}")
                    self._columns.append(name)
            names = list(row)
            sql = (f"INSERT OR IGNORE INTO designs ({', '.join(map(_quote, names))}) "
                   f"VALUES ({', '.join('?' for _ in names)})")
            self._db.execute(sql, [row[n] for n in names])

    def set_meta(self, **items: str) -> None:
        with self._transaction():
            for key, value in items.items():
                self._db.execute("INSERT OR REPLACE INTO meta VALUES (?, ?)", (key, value))

    # -- reading ---------------------------------------------------------------

    @property
    def columns(self) -> list[str]:
        return list(self._columns)

    def meta(self) -> dict[str, str]:
        with self._guard():
            try:
                return dict(self._db.execute("SELECT key, value FROM meta"))
            except sqlite3.OperationalError as exc:
                if "no such table" in str(exc):
                    return {}
                raise

    def finished(self) -> set[str]:
        """The config hashes already stored."""
        with self._guard():
            return {r[0] for r in self._db.execute("SELECT config_hash FROM designs")}

    def has(self, config_hash: str) -> bool:
        """Whether a design is stored (by this process or another)."""
        with self._guard():
            return self._db.execute("SELECT 1 FROM designs WHERE config_hash = ?", (config_hash,)).fetchone() is not None

    def __len__(self) -> int:
        with self._guard():
            return self._db.execute("SELECT COUNT(*) FROM designs").fetchone()[0]

    def rows(self) -> list[dict[str, Any]]:
        """All rows as dicts, in design order."""
        with self._guard():
            self._columns = self._read_columns()
            cur = self._db.execute("SELECT * FROM designs ORDER BY design_index, config_hash")
            names = [d[0] for d in cur.description]
            return [dict(zip(names, r)) for r in cur]

    def outputs(self) -> list[str]:
        """Output names present in the store, in column order."""
        return [c[: -len("_stderr")] for c in self._columns
                if c.endswith("_stderr") and c[: -len("_stderr")] in self._columns]

    def to_csv(self, path: str | Path) -> int:
        """Write every row to a CSV file (header = column names); returns the row count.

        Raises
        ------
        InputError
            Keyed by ``path``: a folder, or a file in a folder that does not exist.
        """
        path = Path(path)
        if path.is_dir():
            raise InputError(str(path), "is a folder; give the CSV file's name")
        if not path.parent.is_dir():
            raise InputError(str(path), f"folder {path.parent} does not exist")
        rows = self.rows()
        with open(path, "w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(self._columns)
            for row in rows:
                writer.writerow(["" if row.get(c) is None else row.get(c) for c in self._columns])
        return len(rows)

    def close(self) -> None:
        if self._db is not None:
            self._db.close()
            self._db = None

    def __enter__(self) -> "Store":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


# -- views of rows ------------------------------------------------------------

def _physical(name: str) -> bool:
    return name.startswith(("particle.", "model.")) and name != "model.outputs"


def varying(rows: list[dict]) -> dict[str, list]:
    """Particle and model parameters that take more than one value, with their sorted values."""
    out = {}
    names = [n for n in (rows[0] if rows else {}) if _physical(n)]
    for name in names:
        values = {r.get(name) for r in rows} - {None}
        if len(values) > 1:
            out[name] = sorted(values, key=lambda v: (isinstance(v, str), v))
    return out


def unique_designs(rows: list[dict]) -> list[dict]:
    """One row per physical design: where several runs of a design are stored
    (other sample counts or sampling options), the one with the most samples,
    then the latest."""
    best: dict[tuple, dict] = {}
    for row in rows:
        ident = tuple((n, row[n]) for n in sorted(row) if _physical(n))
        old = best.get(ident)
        if old is None or (row["samples"], row["finished_at"]) > (old["samples"], old["finished_at"]):
            best[ident] = row
    return sorted(best.values(), key=lambda r: (r["design_index"], r["config_hash"]))
