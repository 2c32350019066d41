"""The image formats a figure can be written in, checked before any work (``show -o``, ``convergence -o``)."""

from __future__ import annotations

import shutil
from pathlib import Path

import matplotlib
from matplotlib.backend_bases import FigureCanvasBase

from meshstaple.errors import InputError, one_line, shown

__all__ = ["image_formats", "image_file"]

# A path in an error keeps its two ends within this many characters.
PATH_CHARS = 120


def image_formats() -> list[str]:
    """The suffixes (without the dot) that :meth:`matplotlib.figure.Figure.savefig` writes here, sorted.

    ``pgf`` is written through LaTeX (``rcParams["pgf.texsystem"]``) and is
    left out where that is not installed.
    """
    formats = set(FigureCanvasBase.get_supported_filetypes())
    if shutil.which(matplotlib.rcParams["pgf.texsystem"]) is None:
        formats.discard("pgf")
    return sorted(formats)


def image_file(path: str | Path, flag: str = "-o") -> Path:
    """``path`` as the figure file that will be written, refused unless matplotlib writes its format.

    The format is the suffix (any case), as ``savefig`` reads it; a path
    without a suffix is refused rather than given one, so that the file
    named is the file written.

    Parameters
    ----------
    path : str or Path
    flag : str
        The flag (or key) named in the error.

    Returns
    -------
    Path

    Raises
    ------
    InputError
        Naming ``flag``, the suffix and the formats written.
    """
    path = Path(path)
    formats = image_formats()
    if path.suffix[1:].lower() not in formats:
        got = shown(path.suffix) if path.suffix else "no suffix"
        raise InputError(flag, f"{one_line(str(path), PATH_CHARS, middle=True)} has {got}; an image is written as "
                               f"one of {', '.join('.' + f for f in formats)}")
    return path
