"""Command-line commands of the sweep package (sweep, results, plot)."""


def register(sub, with_config) -> None:
    """Add the sweep commands to the CLI's subparsers."""
