"""``python -m meshstaple``: the command line (meshstaple.cli)."""

from meshstaple.cli import entry

entry()
