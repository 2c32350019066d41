"""The config key reference of docs/config.md, generated from the declaration.

``python -m meshstaple.config.reference`` prints it; a test checks that
docs/config.md holds it, so the docs cannot drift from the declaration.
"""

from __future__ import annotations

import json
from dataclasses import MISSING, fields

from meshstaple.config.parse import Config
from meshstaple.particle.kinds import KINDS

__all__ = ["reference"]


def _default(f) -> str:
    value = f.default if f.default is not MISSING else f.default_factory()
    if value is None:
        return "unset"
    if isinstance(value, tuple) and value and all(isinstance(v, str) for v in value):
        return "all"
    return f"`{json.dumps(value, default=list)}`"


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def _declared_sections():
    """(name, doc, declaration) of every section whose reader names its declaration."""
    for f in fields(Config):
        declaration = getattr(f.metadata.get("read"), "declaration", None)
        if declaration is not None:
            yield f.name, f.metadata["doc"], declaration


def reference() -> str:
    """Markdown tables: every declared key of every section, the keys of each kind, the keys that act only
    in some runs, the stream keys."""
    lines = []
    for name, doc, declaration in _declared_sections():
        lines += [f"### `{name}`: {doc}", "", "| key | default | values | meaning |", "|---|---|---|---|"]
        for f in fields(declaration):
            values, meaning = f.metadata["rule"].describe(), f.metadata["doc"]
            if (name, f.name) == ("particle", "kind"):
                values = ", ".join(f"`{k}`" for k in KINDS)
            lines.append(f"| `{name}.{f.name}` | {_cell(_default(f))} | {_cell(values)} | {_cell(meaning)} |")
        lines.append("")
    lines += ["### Keys of each kind", "", "| kind | keys it takes | required |", "|---|---|---|"]
    for kind in KINDS.values():
        keys = ", ".join(f"`{k}`" for k in kind.keys)
        required = ", ".join(f"`{k}`" for k in kind.required) or "-"
        lines.append(f"| `{kind.name}` | {keys} | {required} |")
    lines.append("")
    applies = {f"{name}.{k}": where for name, _, declaration in _declared_sections()
               for k, (where, _) in getattr(declaration, "APPLIES", {}).items()}
    lines += ["### Keys that act only in some runs", "",
              "Set away from its default in a run that does not read it, each of these gives the run a note "
              "that names the key and why:", ""]
    lines += [f"- `{k}`: read only {where}" for k, where in applies.items()]
    lines.append("")
    stream = [f"`{key}`" + (f" (read only {applies[key]})" if key in applies else "")
              for key in (f"{name}.{f.name}" for name, _, declaration in _declared_sections()
                          for f in fields(declaration) if f.metadata.get("stream"))]
    lines += [f"Keys that change the random stream: {', '.join(stream)}.", ""]
    return "\n".join(lines)

if __name__ == "__main__":
    print(reference())
