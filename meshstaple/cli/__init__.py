"""Command line: flags -> config -> model, behind one guarded entry.

Every command is a module of this package with a ``register(subparsers)``
that adds its parser and sets ``func``; :data:`COMMANDS` lists them in the
order ``--help`` shows them. Adding a command is one module and one entry.

:func:`main` is the only entry (the ``meshstaple`` command runs it through
:func:`entry`). Whatever goes wrong reaches the user as one line on stderr:

* bad input (:class:`~meshstaple.errors.InputError`, a bad flag, a file the
  system cannot read or write): ``meshstaple: error: ...``, exit code 2;
* a bug: ``meshstaple: internal error: ...`` with how to report it, exit
  code 1 (``--debug`` also prints the traceback);
* Ctrl-C: exit code 130 and what is left: :data:`RESUMABLE` commands keep
  their finished results and resume on a rerun, ``plot`` keeps the figures
  drawn before it, every other command wrote nothing.

The first run after an install compiles the numba kernels; it says so
once (``meshstaple: compiling kernels, first run only``) when a compile
starts, and later runs, which load the kernels from numba's cache, do not.

Warnings raised while a command runs are printed after it, one line each,
and dropped when it fails (the error line is then the only line).
"""

from __future__ import annotations

import argparse
import atexit
import importlib
import os
import sys
import threading
import traceback
import warnings

from meshstaple import __version__
from meshstaple._kernels.compiling import MESSAGE, announce_compiles
from meshstaple.errors import InputError, one_line

__all__ = ["main", "entry", "build_parser", "COMMANDS", "RESUMABLE"]

COMMANDS = ("run", "export", "show", "convergence", "sweep", "results", "plot", "optimize", "pickup")
# the commands that store each finished result as it comes (a rerun resumes)
RESUMABLE = ("sweep", "optimize", "pickup")
# what Ctrl-C leaves behind, by command
_INTERRUPTED = {**dict.fromkeys(RESUMABLE, "finished results are kept"),
                "plot": "the figures drawn before it are written"}
_NOTHING = "nothing was written (sweep, optimize and pickup keep finished results)"

_REPORT = (f"this is a bug in meshstaple {__version__}; please report it with this line, the command and its "
           "config (rerun with --debug for the traceback)")
_LINE = 400


class UsageError(Exception):
    """A command line argparse refuses."""


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors: the message and where to find the usage."""

    def error(self, message: str):
        raise UsageError(f"{message}; see '{self.prog} --help'")


def _line(text: str) -> str:
    return one_line(text, _LINE)


def build_parser() -> argparse.ArgumentParser:
    """The parser of every command in :data:`COMMANDS`."""
    parser = _Parser(prog="meshstaple", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"meshstaple {__version__}")
    parser.add_argument("--debug", action="store_true", help="print the traceback of an internal error")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"meshstaple.cli.{name}").register(sub)
    for command in sub.choices.values():
        command.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help=argparse.SUPPRESS)
    return parser


def _print_warnings(caught) -> None:
    seen = set()
    for w in caught:
        text = _line(f"meshstaple: warning: {w.category.__name__}: {w.message}")
        if text not in seen:
            seen.add(text)
            print(text, file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    """Run one command; returns the exit code (0 done, 1 internal error or failed designs, 2 bad input)."""
    try:
        args = build_parser().parse_args(argv)
    except UsageError as exc:
        print(_line(f"meshstaple: error: {exc}"), file=sys.stderr)
        return 2
    announce_compiles(lambda: print(f"meshstaple: {MESSAGE}", file=sys.stderr, flush=True))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("default")
        try:
            code = args.func(args)
        except InputError as exc:
            print(_line(f"meshstaple: error: {exc}"), file=sys.stderr)
            return 2
        except OSError as exc:  # a path the user gave that the system cannot read or write
            where = f"{exc.filename}: " if exc.filename else ""
            print(_line(f"meshstaple: error: {where}{exc.strerror or exc}"), file=sys.stderr)
            return 2
        except KeyboardInterrupt:
            print(f"meshstaple: interrupted; {_INTERRUPTED.get(args.command, _NOTHING)}", file=sys.stderr)
            return 130
        except Exception as exc:  # noqa: BLE001 - the guard: every other failure is a bug, reported in one line
            if args.debug:
                traceback.print_exc()
            what = _line(f"{type(exc).__name__}: {exc}")[:160]
            print(f"meshstaple: internal error: {what}; {_REPORT}", file=sys.stderr)
            return 1
    _print_warnings(caught)
    return code


def entry() -> None:
    """The ``meshstaple`` command: :func:`main`, then the process ends without the interpreter's teardown.

    Freeing what a run compiled and loaded (numba's and LLVM's objects, some
    800 modules) takes 0.3-0.4 s after a run served from the cache, a sixth
    of it, and 0.7-0.85 s after a first run (measured), all after the last
    line is printed. By then the command has closed what it wrote; the exit
    handlers still run and the standard streams are flushed. While a thread
    that is not a daemon still runs, the interpreter ends as usual (it waits
    for the thread).
    """
    code = main()
    if any(t is not threading.main_thread() and not t.daemon for t in threading.enumerate()):
        sys.exit(code)
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe (``| head``) or a closed stream: nothing left to show
            pass
    os._exit(code)


if __name__ == "__main__":
    entry()
