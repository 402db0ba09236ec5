"""No import circles anywhere in ``src/metanav``: a module never ends up importing itself.

Every import counts — at the top of a module, inside a function (a lazy import still ties the two
modules together: each needs the other to be understood or moved), or through ``importlib`` — except
those under ``if TYPE_CHECKING:``, which never run. An import of ``a.b.c`` is an edge to the module
``a.b.c`` (or to ``a.b`` when ``c`` is a name inside it), not to the packages above it: importing a
package's ``__init__`` on the way is Python's mechanics, not a dependency the reader has to follow.
"""

from __future__ import annotations

import ast
from pathlib import Path

from import_walk import imported_names, type_checking_lines

import metanav

ROOT = Path(metanav.__file__).resolve().parent


def _module_name(path: Path, root: Path = ROOT) -> str:
    rel = path.relative_to(root.parent).with_suffix("")
    parts = list(rel.parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(tree: ast.AST, module: str, is_package: bool) -> set[str]:
    """Absolute names each import statement of a module asks for (candidates: ``a.b`` and ``a.b.c``),
    those under ``if TYPE_CHECKING:`` left out."""
    skip = type_checking_lines(tree)
    walked_as = f"{module}.__init__" if is_package else module  # relative imports resolve inside the package
    return {name for line, name in imported_names(tree, walked_as) if line not in skip}


def import_graph(root: Path = ROOT) -> dict[str, set[str]]:
    """module -> the modules of the package it imports (edges to names that are no module dropped)."""
    paths = {_module_name(p, root): p for p in sorted(root.rglob("*.py"))}
    graph: dict[str, set[str]] = {}
    for module, path in paths.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        targets = set()
        for name in _imports(tree, module, path.name == "__init__.py"):
            if name in paths:
                targets.add(name)
            elif name.rsplit(".", 1)[0] in paths and "." in name:
                targets.add(name.rsplit(".", 1)[0])
        targets.discard(module)
        graph[module] = targets
    return graph


def find_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each as a sorted list."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []
    counter = 0

    def visit(start: str) -> None:
        nonlocal counter
        work = [(start, iter(sorted(graph.get(start, ()))))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is None:
                work.pop()
                if work:
                    parent = work[-1][0]
                    low[parent] = min(low[parent], low[node])
                if low[node] == index[node]:
                    component = []
                    while True:
                        top = stack.pop()
                        on_stack.discard(top)
                        component.append(top)
                        if top == node:
                            break
                    if len(component) > 1:
                        components.append(sorted(component))
            elif child not in index:
                index[child] = low[child] = counter
                counter += 1
                stack.append(child)
                on_stack.add(child)
                work.append((child, iter(sorted(graph.get(child, ())))))
            elif child in on_stack:
                low[node] = min(low[node], index[child])

    for module in sorted(graph):
        if module not in index:
            visit(module)
    return sorted(components)


def test_the_cycle_finder_finds_a_lazy_circle_and_ignores_type_checking(tmp_path: Path):
    pkg = tmp_path / "metanav"
    (pkg / "inner").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "inner" / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from metanav.inner import b\n")
    (pkg / "inner" / "b.py").write_text("def f():\n    from metanav.a import thing\n")
    (pkg / "c.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from metanav import d\n")
    (pkg / "d.py").write_text("import metanav.c\n")
    cycles = find_cycles(import_graph(pkg))
    assert cycles == [["metanav.a", "metanav.inner.b"]]


def test_no_import_circles_in_the_package():
    cycles = find_cycles(import_graph())
    assert not cycles, "import circles (each line: modules that import one another):\n" + "\n".join(
        " <-> ".join(c) for c in cycles
    )
