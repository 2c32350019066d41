"""The import layering of docs/architecture.md, read from the source: no upward import, no cycle."""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "meshstaple"

# lowest first; a module may import its own layer and the layers below it
LAYERS = [
    ("meshstaple._kernels",),
    ("meshstaple.errors", "meshstaple.schema", "meshstaple.interrupts"),
    ("meshstaple.particle",),
    ("meshstaple.mesh",),
    ("meshstaple.engine",),
    ("meshstaple.model",),
    ("meshstaple.config",),
    ("meshstaple.bundle",),
    ("meshstaple.sweep",),
    ("meshstaple.analysis",),
    ("meshstaple.optimize",),
    ("meshstaple.plots",),
    ("meshstaple.cli", "meshstaple.__main__"),
]


def layer(module: str) -> int:
    for rank, prefixes in enumerate(LAYERS):
        if any(module == p or module.startswith(p + ".") for p in prefixes):
            return rank
    raise AssertionError(f"{module} is in no layer of docs/architecture.md")


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _type_checking(node) -> bool:
    return isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test)


def imports(path: Path):
    """(imported module, line, names) of every import outside ``if TYPE_CHECKING:`` blocks."""
    tree = ast.parse(path.read_text())
    skip = {id(n) for block in ast.walk(tree) if _type_checking(block) for n in ast.walk(block)}
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, node.lineno, ()
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module, node.lineno, tuple(a.name for a in node.names)


MODULES = {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}

# documented factories (docs/architecture.md): a function that imports the implementations it chooses
FACTORIES = {
    ("meshstaple.engine.backend", "meshstaple.engine.capsule"),
    ("meshstaple.engine.backend", "meshstaple.engine.fcl"),
}


def graph():
    edges = {}
    for name, path in MODULES.items():
        targets = set()
        for target, _, names in imports(path):
            if not target.startswith("meshstaple"):
                continue
            # "from package import module" imports the module
            for n in names:
                if f"{target}.{n}" in MODULES:
                    targets.add(f"{target}.{n}")
            if target in MODULES:
                targets.add(target)
        edges[name] = targets - {name} - {t for f, t in FACTORIES if f == name}
    return edges


@pytest.mark.parametrize("name", sorted(n for n in MODULES if n != "meshstaple"))
def test_no_import_from_a_higher_layer(name):
    own = layer(name)
    for target, line, names in imports(MODULES[name]):
        if target == "meshstaple":
            assert names == ("__version__",), f"{name}:{line} imports the package facade"
            continue
        if target.startswith("meshstaple."):
            assert layer(target) <= own, f"{name}:{line} imports {target} from a higher layer"


def test_no_import_cycles():
    edges = graph()
    state = {}

    def visit(node, stack):
        state[node] = "open"
        for nxt in sorted(edges.get(node, ())):
            if nxt == "meshstaple":
                continue
            if state.get(nxt) == "open":
                cycle = stack[stack.index(nxt):] + [nxt]
                raise AssertionError("import cycle: " + " -> ".join(cycle))
            if nxt not in state:
                visit(nxt, stack + [nxt])
        state[node] = "done"

    for node in sorted(edges):
        if node not in state:
            visit(node, [node])


def test_factories_import_lazily():
    for importer, target in FACTORIES:
        tree = ast.parse(MODULES[importer].read_text())
        top = {a.module for a in tree.body if isinstance(a, ast.ImportFrom)}
        assert target not in top, f"{importer} imports {target} at module level"


def test_the_one_upward_reference_is_the_mesh_kind_by_import_path():
    from meshstaple.particle.kinds import KINDS

    by_path = [k.name for k in KINDS.values() if isinstance(k.factory, str)]
    assert by_path == ["mesh"] and layer(KINDS["mesh"].factory.partition(":")[0]) > layer("meshstaple.particle")
