"""The agent side never imports the simulator, the environments, the evaluation or the benchmark loaders
— not at the top of a module, not inside a function (lazy imports), not through ``importlib``.

It gets only what a real robot gets (DESIGN §4); an import across this line would let it read the
scene. The test walks the AST of every module of the agent-side packages, subpackages included.

Inside ``metanav.reasoning`` a second line runs between the interface at the top of the package and
its two implementations, ``reasoning/offline/`` (the stand-in model) and ``reasoning/openai/`` (the
client): neither implementation imports the other, and the interface imports neither — except the
backend factories of ``reasoning/__init__.py``, lazily, inside the functions ``build_backend`` calls.
So either implementation can change without the other, or the interface the agent uses, following.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
from import_walk import imported_names

import metanav

AGENT_SIDE = ("agent", "mapping", "planning", "reflection", "perception", "reasoning")
FORBIDDEN = ("metanav.sim", "metanav.envs", "metanav.evaluation", "metanav.benchmarks")
ROOT = Path(metanav.__file__).resolve().parent
REASONING_IMPLEMENTATIONS = ("metanav.reasoning.offline", "metanav.reasoning.openai")
FACTORY_MODULE = "metanav.reasoning.__init__"  # as _modules() names it


def _under(name: str, package: str) -> bool:
    return name == package or name.startswith(package + ".")


def _forbidden(name: str) -> bool:
    return any(_under(name, f) for f in FORBIDDEN)


def _lazy_lines(tree: ast.AST) -> set[int]:
    """Line numbers inside function bodies: an import there runs when the function is called, not
    when the module is imported."""
    lines: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            lines.update(range(node.lineno, (node.end_lineno or node.lineno) + 1))
    return lines


def _implementation(name: str) -> str | None:
    """The reasoning implementation package ``name`` lies in, None for the interface and the rest."""
    return next((p for p in REASONING_IMPLEMENTATIONS if _under(name, p)), None)


def layering_violations(tree: ast.AST, module: str) -> list[str]:
    """The imports of a module of ``metanav.reasoning`` that cross its layers (module docstring).

    An implementation may import the interface and itself, never the other implementation; an
    interface module imports no implementation, except :data:`FACTORY_MODULE` inside a function."""
    own = _implementation(module)
    lazy = _lazy_lines(tree)
    bad = []
    for line, name in imported_names(tree, module):
        target = _implementation(name)
        if target is None or target == own:
            continue
        if own is None and module == FACTORY_MODULE and line in lazy:
            continue  # a backend factory that build_backend calls
        bad.append(f"line {line}: {name}")
    return bad


def _modules(root: Path = ROOT) -> list[tuple[str, Path]]:
    out = []
    for package in AGENT_SIDE:
        for path in sorted((root / package).rglob("*.py")):
            rel = path.relative_to(root.parent).with_suffix("")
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


def test_the_walk_reaches_into_subpackages(tmp_path: Path):
    root = tmp_path / "metanav"
    (root / "reasoning" / "offline").mkdir(parents=True)
    for rel in ("__init__.py", "reasoning/__init__.py", "reasoning/offline/__init__.py", "reasoning/offline/deep.py"):
        (root / rel).write_text("")
    assert "metanav.reasoning.offline.deep" in {m for m, _ in _modules(root)}


def test_every_agent_side_subpackage_is_walked():
    """Subpackages too (reasoning/offline/, reasoning/openai/): a walk of the top level alone would
    miss them."""
    packages = {
        ".".join(path.parent.relative_to(ROOT.parent).parts)
        for package in AGENT_SIDE
        for path in (ROOT / package).rglob("__init__.py")
    }
    walked = {m.rsplit(".", 1)[0] for m, _ in _modules()}
    assert set(REASONING_IMPLEMENTATIONS) <= packages
    assert packages <= walked


def _reasoning_modules() -> list[tuple[str, Path]]:
    return [(m, p) for m, p in _modules() if _under(m, "metanav.reasoning")]


def test_the_layering_check_catches_each_crossing():
    def check(code: str, module: str) -> list[str]:
        return layering_violations(ast.parse(code), module)

    client = "from metanav.reasoning.openai.backend import OpenAIBackend\n"
    stand_in = "import metanav.reasoning.offline.backend\n"
    # the stand-in never imports the client, and the client never the stand-in: eagerly, lazily,
    # relatively, through importlib
    assert check(client, "metanav.reasoning.offline.backend")
    assert check("def f():\n    from ..openai import health\n", "metanav.reasoning.offline.answer")
    lazy_by_name = "importlib.import_module('metanav.reasoning.openai.wire')\n"
    assert check(lazy_by_name, "metanav.reasoning.offline.text")
    assert check(stand_in, "metanav.reasoning.openai.backend")
    assert check("from metanav.reasoning import offline\n", "metanav.reasoning.openai.__init__")
    # the interface imports neither; only the factory module may, and only inside a function
    assert check(client, "metanav.reasoning.parsing")
    assert check("def f():\n    " + stand_in, "metanav.reasoning.templates")
    assert check(stand_in, FACTORY_MODULE)
    assert not check("def _offline(config):\n    " + stand_in, FACTORY_MODULE)
    # what is allowed: the interface from either side, each side from itself
    allowed = "from metanav.reasoning.base import AnswerRequest\nfrom metanav.reasoning import templates\n"
    own = "from metanav.reasoning.offline.text import _words\n"
    assert not check(allowed + own, "metanav.reasoning.offline.answer")
    assert not check(allowed + "from .wire import read_completion\n", "metanav.reasoning.openai.backend")


@pytest.mark.parametrize("module, path", _reasoning_modules(), ids=lambda v: v if isinstance(v, str) else "")
def test_reasoning_layers_stay_apart(module: str, path: Path):
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    bad = layering_violations(tree, module)
    assert not bad, f"{module} imports across the layers of metanav.reasoning: {', '.join(bad)}"


def test_every_reasoning_layer_is_walked():
    layers = {_implementation(m) for m, _ in _reasoning_modules()}
    assert layers == {None, *REASONING_IMPLEMENTATIONS}
    assert FACTORY_MODULE in {m for m, _ in _reasoning_modules()}


# Outside the simulator itself, only the environment adapter (metanav.envs) may import it: the
# harness, reports and commands read scene ids and houses through metanav.envs.embedded, so nothing
# else can come to depend on the generator.
SIM_OWNERS = ("metanav.sim", "metanav.envs")


def _outside_sim_modules() -> list[tuple[str, Path]]:
    out = []
    for path in sorted(ROOT.rglob("*.py")):
        module = ".".join(path.relative_to(ROOT.parent).with_suffix("").parts)
        if not any(_under(module, owner) for owner in SIM_OWNERS):
            out.append((module, path))
    return out


def test_the_sim_walk_finds_a_lazy_simulator_import():
    names = [n for _, n in imported_names(ast.parse("def f():\n    from metanav.sim.house import House\n"),
                                          "metanav.evaluation.scoring.table")]
    assert any(_under(n, "metanav.sim") for n in names)
    assert {m for m, _ in _outside_sim_modules()} >= {"metanav.evaluation.run.harness", "metanav.commands.demo"}


@pytest.mark.parametrize("module, path", _outside_sim_modules(), ids=lambda v: v if isinstance(v, str) else "")
def test_only_the_environments_import_the_simulator(module: str, path: Path):
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    bad = [f"line {line}: {name}" for line, name in imported_names(tree, module) if _under(name, "metanav.sim")]
    assert not bad, f"{module} imports the simulator (go through metanav.envs): {', '.join(bad)}"
