"""README's Python example runs as written, and the commands it links have their docs pages."""

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_python_example_runs(tmp_path, monkeypatch):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    exec(compile(blocks[0], "README.md", "exec"), namespace)
    assert (tmp_path / "hook.stl").stat().st_size > 0
    assert namespace["tbt"].probabilities["p_t"].value > 0


@pytest.mark.parametrize("command", ["show", "convergence"])
def test_a_command_has_a_readme_line_and_a_docs_page_with_every_flag(command):
    import argparse

    from meshstaple.cli import build_parser

    page = README.parent / "docs" / f"{command}.md"
    assert f"[docs/{command}.md](docs/{command}.md)" in README.read_text()
    text = page.read_text()
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)).choices[command]
    for action in sub._actions:
        if action.help in (None, argparse.SUPPRESS) and action.dest != "debug":
            raise AssertionError(f"{command} {action.option_strings or action.dest} has no help text")
        if action.dest in ("help", "debug"):
            continue
        names = action.option_strings or [action.dest.upper()]
        assert any(f"`{n}" in text for n in names), f"{page.name} does not give {names}"
        if action.default not in (None, False, [], argparse.SUPPRESS):
            shown = " ".join(map(str, action.default)) if isinstance(action.default, list) else f"{action.default:g}"
            assert f"`{shown}`" in text, f"{page.name} does not give the default of {names}: {shown}"
