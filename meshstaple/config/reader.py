r"""Reading config text: the one YAML reader of meshstaple, with stated limits.

A config file is read as follows, and refused with one line naming the file
(exit code 2 on the command line) when any rule fails:

* at most :data:`MAX_BYTES` bytes, decoded as UTF-8 (a UTF-8 byte-order
  mark is allowed);
* YAML with the core schema of YAML 1.2: ``true``/``false``, ``null``,
  decimal, ``0o`` octal and ``0x`` hexadecimal integers, floats such as
  ``1e-3`` or ``.inf``. Everything else is a string: ``1:30`` is not 90 (YAML
  1.1's base 60), ``yes`` is not true, ``1_000`` is not a number;
* no key twice in one mapping;
* nesting at most :data:`MAX_DEPTH` levels deep;
* at most :data:`MAX_VALUES` values once aliases (``*name``) are expanded,
  so that an alias bomb ("billion laughs") is refused at once; an alias
  inside its own anchor is refused.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from meshstaple.errors import InputError, shown

__all__ = ["read_text", "parse_yaml", "MAX_BYTES", "MAX_DEPTH", "MAX_VALUES"]

MAX_BYTES = 16 * 2**20
MAX_DEPTH = 32
MAX_VALUES = 1_000_000

_INT = "tag:yaml.org,2002:int"
_FLOAT = "tag:yaml.org,2002:float"
_CORE = (  # YAML 1.2.2, section 10.3.2: the core schema
    ("tag:yaml.org,2002:null", r"^(?:~|null|Null|NULL|)$", ["~", "n", "N", ""]),
    ("tag:yaml.org,2002:bool", r"^(?:true|True|TRUE|false|False|FALSE)$", list("tTfF")),
    (_INT, r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$", list("-+0123456789")),
    (_FLOAT, r"^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?"
             r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$", list("-+.0123456789")),
)


class _Refused(yaml.YAMLError):
    """A limit of this reader, reported like a YAML error at its mark."""

    def __init__(self, problem: str, mark=None):
        super().__init__(problem)
        self.problem = problem
        self.problem_mark = mark


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader with the YAML 1.2 core schema and the limits above."""

    yaml_implicit_resolvers: dict = {}

    def __init__(self, stream):
        super().__init__(stream)
        self._depth = 0
        self._sizes: dict[int, int] = {}

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            node = self.anchors.get(event.anchor)
            if node is not None and id(node) not in self._sizes:
                raise _Refused(f"alias *{event.anchor[:40]} is used inside its own anchor", event.start_mark)
            return super().compose_node(parent, index)
        self._depth += 1
        if self._depth > MAX_DEPTH:
            raise _Refused(f"nesting deeper than {MAX_DEPTH} levels", self.peek_event().start_mark)
        node = super().compose_node(parent, index)
        self._depth -= 1
        if isinstance(node, yaml.ScalarNode):
            size = 1
        elif isinstance(node, yaml.SequenceNode):
            size = 1 + sum(self._sizes[id(v)] for v in node.value)
        else:
            size = 1 + sum(self._sizes[id(k)] + self._sizes[id(v)] for k, v in node.value)
        if size > MAX_VALUES:
            raise _Refused(f"more than {MAX_VALUES} values once aliases are expanded", node.start_mark)
        self._sizes[id(node)] = size
        return node

    def construct_mapping(self, node, deep=False):
        seen: dict = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            try:
                if key in seen:
                    raise _Refused(f"duplicate key {shown(key)} (first at line {seen[key]})", key_node.start_mark)
                seen[key] = key_node.start_mark.line + 1
            except TypeError:  # an unhashable key: PyYAML's own error follows
                break
        return super().construct_mapping(node, deep=deep)


def _int(loader: _Loader, node) -> int:
    text = loader.construct_scalar(node)
    if text.startswith("0o"):
        return int(text[2:], 8)
    if text.startswith("0x"):
        return int(text[2:], 16)
    return int(text, 10)


def _float(loader: _Loader, node) -> float:
    text = loader.construct_scalar(node).lower()
    if text.endswith(".inf"):
        return float("-inf") if text.startswith("-") else float("inf")
    if text.endswith(".nan"):
        return float("nan")
    return float(text)


for _tag, _pattern, _first in _CORE:
    _Loader.add_implicit_resolver(_tag, re.compile(_pattern), _first)
_Loader.add_constructor(_INT, _int)
_Loader.add_constructor(_FLOAT, _float)


def parse_yaml(text: str, source: str) -> Any:
    """The value a YAML text describes, read under the rules of this module.

    Parameters
    ----------
    text : str
    source : str
        What to name in errors: the file, or the key of a ``--set`` value.

    Raises
    ------
    InputError
        Keyed ``source``: malformed YAML (with line and column) or a limit
        exceeded.
    """
    try:
        return yaml.load(text, Loader=_Loader)  # noqa: S506 - _Loader is a SafeLoader
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        if isinstance(exc, yaml.reader.ReaderError):
            where = f" at character {exc.position + 1}"
        problem = getattr(exc, "problem", None) or getattr(exc, "reason", None) or "malformed YAML"
        label = "malformed YAML" if not isinstance(exc, _Refused) else "refused YAML"
        raise InputError(source, f"{label}{where}: {problem}") from None
    except RecursionError:  # pragma: no cover - the depth limit comes first
        raise InputError(source, f"refused YAML: nesting deeper than {MAX_DEPTH} levels") from None


def read_text(path: str | Path) -> str:
    """A config file's text: at most :data:`MAX_BYTES` bytes of UTF-8.

    Raises
    ------
    InputError
        Keyed by the path: unreadable, too large or not UTF-8.
    """
    path = Path(path)
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_BYTES + 1)
    except OSError as exc:
        raise InputError(str(path), f"cannot read the config: {exc.strerror}") from None
    if len(data) > MAX_BYTES:
        raise InputError(str(path), f"the config is larger than {MAX_BYTES} bytes")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(str(path), f"is not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start}); "
                                    "save the config as UTF-8") from None
