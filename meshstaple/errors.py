"""Errors raised for bad user input, and how values are shown in them.

Every input error names the offending key, the value and the rule it breaks,
so that the command line can print it as a single line and exit with code 2.
Values are shown by :func:`shown`, which never builds more than a few dozen
characters, whatever the value (a YAML alias bomb, a million-node list).
"""

from __future__ import annotations

import reprlib

__all__ = ["InputError", "shown", "one_line", "counted", "SHOWN_CHARS"]

SHOWN_CHARS = 40
_KEY_CHARS = 80
_MESSAGE_CHARS = 400

_REPR = reprlib.Repr()
_REPR.maxlevel = 2
_REPR.maxlist = _REPR.maxtuple = _REPR.maxdict = _REPR.maxset = 4
_REPR.maxstring = _REPR.maxother = SHOWN_CHARS
_REPR.maxlong = SHOWN_CHARS


def one_line(text: str, limit: int, middle: bool = False) -> str:
    """``text`` on one line (whitespace runs made one space), cut to ``limit`` characters.

    The cut drops the end, or with ``middle`` the middle, so that both ends
    stay (a long file path keeps its file name).
    """
    text = " ".join(str(text).split())
    if len(text) <= limit:
        return text
    if not middle:
        return text[: limit - 3] + "..."
    tail = (limit - 3) // 2
    return text[: limit - 3 - tail] + "..." + text[-tail:]


def shown(value: object, limit: int = SHOWN_CHARS) -> str:
    """A one-line repr of ``value`` of at most ``limit`` characters.

    Nested containers are cut after a few items and two levels
    (:mod:`reprlib`), so the cost is bounded whatever the value's size.
    """
    return one_line(_REPR.repr(value), limit)


def counted(n: int, noun: str) -> str:
    """``n`` and ``noun``, plural unless ``n`` is 1: ``1 design``, ``3 designs``, ``0 designs``."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


class InputError(ValueError):
    """Bad user input: a config key, a geometry rule or a file.

    Parameters
    ----------
    key : str
        Dotted config key (``particle.angle``), command-line flag or the
        file that is wrong; cut to 80 characters in the middle, so that
        both its start and its end (a file's name) are shown.
    message : str
        The value and the rule it breaks; made one line and cut to 400
        characters (values inside it should already be :func:`shown`).
    """

    def __init__(self, key: str, message: str):
        self.key = one_line(str(key), _KEY_CHARS, middle=True)
        self.message = one_line(str(message), _MESSAGE_CHARS)
        super().__init__(f"{self.key}: {self.message}")
