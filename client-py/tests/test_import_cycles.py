"""No import cycle among wmr_gym's modules: each imports only modules below it.

The graph is read from the source with :mod:`ast` (no module is imported): every ``import`` and
``from ... import`` of a wmr_gym module, at any depth of a function, counts; those under
``if TYPE_CHECKING:`` do not, as they never run. Importing a submodule is an edge to that
submodule, not to the packages above it (every submodule runs its package's ``__init__``, which
is how Python packages work and no cycle of ours).
"""

from __future__ import annotations

import ast
from pathlib import Path

import wmr_gym

ROOT = Path(wmr_gym.__file__).parent


def _modules() -> dict[str, tuple[Path, bool]]:
    """Every module of the package, by dotted name: its file and whether it is a package.
    The native ``_core`` counts by its stub."""
    out: dict[str, tuple[Path, bool]] = {}
    for f in sorted([*ROOT.rglob("*.py"), *ROOT.rglob("*.pyi")]):
        parts = list(f.relative_to(ROOT.parent).with_suffix("").parts)
        package = parts[-1] == "__init__"
        out[".".join(parts[:-1] if package else parts)] = (f, package)
    return out


def _runtime_imports(tree: ast.AST) -> list[ast.Import | ast.ImportFrom]:
    """The import statements of `tree` outside ``if TYPE_CHECKING:`` blocks."""
    found: list[ast.Import | ast.ImportFrom] = []

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            found.append(node)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return found


def import_graph() -> dict[str, set[str]]:
    """Module -> the wmr_gym modules it imports."""
    mods = _modules()
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for name, (path, package) in mods.items():
        if path.suffix == ".pyi":
            continue
        here = name.split(".") if package else name.split(".")[:-1]
        for node in _runtime_imports(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            else:
                base = here[: len(here) - node.level + 1] if node.level else []
                module = ".".join(base + ([node.module] if node.module else []))
                targets = [f"{module}.{a.name}" if f"{module}.{a.name}" in mods else module for a in node.names]
            for t in targets:
                while t and t not in mods:
                    t = t.rpartition(".")[0]
                if t and t != name:
                    graph[name].add(t)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_graph_sees_the_package() -> None:
    graph = import_graph()
    assert "wmr_gym.models" in graph["wmr_gym.pretrained"]
    assert "wmr_gym._core" in graph["wmr_gym.env"]
    assert cycles({"a": {"b"}, "b": {"a"}, "c": {"a"}}) == [["a", "b"]]


def test_no_import_cycle() -> None:
    assert cycles(import_graph()) == []
