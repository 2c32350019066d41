"""What several commands share: the config argument, output paths checked before any work, progress bars,
the optimum line."""

from __future__ import annotations

import math
from pathlib import Path

from meshstaple.errors import InputError

__all__ = ["with_config", "progress_bar", "print_optimum", "output_folder", "output_file", "output_image"]


def with_config(parser):
    """Add the config file and its ``--set`` overrides to a command's parser."""
    parser.add_argument("config", help="YAML config file")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override a config key, e.g. particle.angle=60 (repeatable)")
    return parser


def output_folder(path, flag: str = "-o") -> None:
    """Refuse an output folder that is an existing file (its figures would be written into nothing)."""
    if path is not None and Path(path).exists() and not Path(path).is_dir():
        raise InputError(flag, f"{path} is a file; {flag} names the folder the files are written to")


def output_file(path, flag: str) -> Path | None:
    """Refuse an output file whose folder does not exist, or that is a folder: before any work, not after.

    Returns ``path`` as a Path (None stays None).
    """
    if path is None:
        return None
    path = Path(path)
    if path.is_dir():
        raise InputError(flag, f"{path} is a folder; {flag} names the file that is written")
    if not path.parent.is_dir():
        raise InputError(flag, f"the folder {path.parent} does not exist; {flag} writes into an existing folder")
    return path


def output_image(path, flag: str = "-o") -> Path | None:
    """:func:`output_file` for a figure, whose suffix must be a format matplotlib writes
    (:func:`meshstaple.plots.formats.image_file`)."""
    if path is None:
        return None
    from meshstaple.plots.formats import image_file

    return image_file(output_file(path, flag), flag)


# Stages shorter than this many seconds print no progress line.
PROGRESS_DELAY = 2.0
# The unit of each stage's count (the sampling stages count samples).
STAGE_UNITS = {"mesh pair": " triangles"}


def progress_bar(description: str, delay: float = PROGRESS_DELAY, file=None, disable: bool | None = None):
    """A tqdm-backed progress callback, ``update(stage, done, rse, total=None)``, one bar per stage.

    A stage's bar appears once it has run ``delay`` seconds (a short stage
    prints nothing) and shows an ETA when the stage gives its ``total``.
    ``disable`` None: silent when ``file`` (stderr) is not a terminal.
    """
    from tqdm import tqdm

    bars = {}

    def update(stage: str, samples: int, rse: float, total: int | None = None):
        bar = bars.get(stage)
        if bar is None:
            bar = bars[stage] = tqdm(desc=f"{description} {stage}", unit=STAGE_UNITS.get(stage, " samples"),
                                     total=total, delay=delay, file=file, disable=disable, leave=False)
        if total is not None and total != bar.total:
            bar.total = total
        bar.update(samples - bar.n)
        if math.isfinite(rse):
            bar.set_postfix(rse=f"{rse:.2e}")

    def close():
        for bar in bars.values():
            bar.close()

    update.close = close
    return update


def print_optimum(path, output: str = "phi_t", quiet: bool = False) -> None:
    """Print the optimum of a theta - w/l map store (nothing, if ``quiet``, when the store is not a map)."""
    from meshstaple.analysis.optimum import map_optimum
    from meshstaple.sweep.store import Store

    with Store(path, create=False) as st:
        rows = st.rows()
    try:
        opt = map_optimum(rows, output)
    except InputError:
        if quiet:
            return
        raise
    print(opt.describe())
