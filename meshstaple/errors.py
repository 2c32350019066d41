"""Errors raised for bad user input.

Every input error names the offending key, the value and the rule it breaks,
so that the command line can print it as a single line and exit with code 2.
"""

from __future__ import annotations

__all__ = ["InputError"]


class InputError(ValueError):
    """Bad user input: a config key, a geometry rule or a file.

    Parameters
    ----------
    key : str
        Dotted config key (``particle.angle``) or the file that is wrong.
    message : str
        The value and the rule it breaks.
    """

    def __init__(self, key: str, message: str):
        self.key = key
        super().__init__(f"{key}: {message}")
