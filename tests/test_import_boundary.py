"""The agent side never imports the simulator, the environments, the evaluation or the benchmark loaders
— not at the top of a module, not inside a function (lazy imports), not through ``importlib``.

It gets only what a real robot gets (DESIGN §4); an import across this line would let it read the
scene. The test walks the AST of every module of the agent-side packages.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import metanav

AGENT_SIDE = ("agent", "mapping", "planning", "reflection", "perception", "reasoning")
FORBIDDEN = ("metanav.sim", "metanav.envs", "metanav.evaluation", "metanav.benchmarks")
ROOT = Path(metanav.__file__).resolve().parent


def _forbidden(name: str) -> bool:
    return any(name == f or name.startswith(f + ".") for f in FORBIDDEN)


def imported_names(tree: ast.AST, module: str) -> list[tuple[int, str]]:
    """(line, absolute module name) of every import in a module's AST, lazy ones included: ``import``,
    ``from … import`` (relative ones resolved against ``module``) and ``importlib.import_module`` /
    ``__import__`` calls with a constant name."""
    package = module.rsplit(".", 1)[0]
    found: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module or ""
            found.append((node.lineno, name))
            found += [(node.lineno, f"{name}.{alias.name}") for alias in node.names]
        elif isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant):
            func = node.func
            callee = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
            if callee in ("import_module", "__import__") and isinstance(node.args[0].value, str):
                found.append((node.lineno, node.args[0].value))
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and ":" in node.value:
            # registry entries "module:Class" imported lazily by name
            target = node.value.split(":", 1)[0]
            if target.startswith("metanav."):
                found.append((node.lineno, target))
    return found


def _modules() -> list[tuple[str, Path]]:
    out = []
    for package in AGENT_SIDE:
        for path in sorted((ROOT / package).rglob("*.py")):
            rel = path.relative_to(ROOT.parent).with_suffix("")
            out.append((".".join(rel.parts), path))
    return out


def test_the_walk_finds_every_kind_of_import():
    code = (
        "import metanav.sim.house\nfrom metanav.envs import embedded\nfrom ..evaluation import runner\n"
        "def f():\n    from metanav.benchmarks.goat import load_goat\n    importlib.import_module('metanav.sim.world')\n"
        "REGISTRY = {'x': 'metanav.envs.habitat:HabitatEnv'}\n"
    )
    names = [n for _, n in imported_names(ast.parse(code), "metanav.agent.thing")]
    assert all(any(n.startswith(f) for n in names) for f in FORBIDDEN)
    assert "metanav.evaluation.runner" in names and "metanav.sim.world" in names


@pytest.mark.parametrize("module, path", _modules(), ids=lambda v: v if isinstance(v, str) else "")
def test_agent_side_never_imports_the_world(module: str, path: Path):
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    bad = [f"line {line}: {name}" for line, name in imported_names(tree, module) if _forbidden(name)]
    assert not bad, f"{module} imports across the agent boundary: {', '.join(bad)}"


def test_every_agent_side_package_is_walked():
    walked = {m.split(".")[1] for m, _ in _modules()}
    assert walked == set(AGENT_SIDE)
