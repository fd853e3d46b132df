"""The package's shape (docs/architecture.md): a one-way import graph, one simulator, one shell.

The graph is read from the source by ``docs/package_graph.py`` (imports inside functions
included), so these tests fail on the first cycle or upward import a change brings in.
"""

from __future__ import annotations

import ast
import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _graph_module():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location("package_graph", ROOT / "docs/package_graph.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules["package_graph"] = mod
    spec.loader.exec_module(mod)
    return mod


pg = _graph_module()


def test_the_graph_reader_sees_lazy_and_relative_imports(tmp_path: Path) -> None:
    """Control: the reader finds an import inside a function and resolves ``from . import``."""
    g = pg.graph()
    assert "wisar_env.core.step" in g["wisar_env.vector"]
    # WisarEnv.render imports the renderer inside the method; tests/oracle is not the package
    assert "wisar_env.viz.frames" in g["wisar_env.env"]
    assert not any(m.startswith("tests") for m in g)
    # relative imports, at module level and inside a function
    src = tmp_path / "a.py"
    src.write_text("from . import b\n\ndef f():\n    from .c import g\n", encoding="utf-8")
    mods = {"wisar_env.core.a", "wisar_env.core.b", "wisar_env.core.c"}
    assert pg.imports_of(src, "wisar_env.core.a", mods) == mods - {"wisar_env.core.a"}
    # a made-up cycle and an upward edge are reported
    fake = {"wisar_env.core.a": {"wisar_env.env"}, "wisar_env.env": {"wisar_env.core.a"}}
    assert pg.cycles(fake) == [["wisar_env.core.a", "wisar_env.env"]]
    assert pg.upward(fake) == [("wisar_env.core.a", "wisar_env.env")]
    assert pg.cycles(pg.collapse({"baselines.x": {"training.y"}, "training.y": {"baselines.z"}},
                                 1)) == [["baselines", "training"]]  # fmt: skip


def test_no_import_cycles() -> None:
    g = pg.graph()
    assert pg.cycles(g) == []
    assert pg.cycles(pg.collapse(g, 1)) == []  # wisar_env <- baselines <- training


def test_no_upward_imports() -> None:
    """Model modules below the core, the core below the shells, baselines below training."""
    assert pg.upward(pg.graph()) == []


def test_one_simulator_in_the_package() -> None:
    """The first version's scalar simulator is the tests' oracle, not part of the package."""
    assert not (ROOT / "wisar_env/reference_world.py").exists()
    assert not (ROOT / "wisar_env/target.py").exists()
    assert (ROOT / "tests/oracle").is_dir()


def test_the_folders_name_the_parts() -> None:
    """The top of ``baselines/`` holds only its entry modules (the registry, the contract,
    ``wisar-eval``); every other module is in the folder of its part."""
    top = ROOT / "baselines"
    assert {p.stem for p in top.glob("*.py")} == {"__init__", "contract", "evaluate"}
    folders = {p.name for p in top.iterdir() if p.is_dir() and p.name != "__pycache__"}
    assert folders == {"policies", "evaluation", "studies"}
    assert {pg.layer(m) for m in pg.graph() if m.startswith("baselines.studies")} == {
        pg.LAYER_NAMES.index("studies")
    }
    assert pg.layer("baselines.policies.basic_motion") < pg.layer("baselines.evaluation.runner")


_CORE = ("wisar_env.core.step", "wisar_env.core")


@pytest.mark.parametrize("name", ["reset", "reset_recorded", "step"])
def test_only_the_shell_drives_the_core(name: str) -> None:
    """``wisar_env.core.step``'s ``reset`` / ``step`` are called from ``wisar_env/vector.py``
    only (and inside the core): the env, the evaluator and the SB3 VecEnv sit on it."""
    users = []
    for pkg in ("wisar_env", "baselines", "training"):
        for path in sorted((ROOT / pkg).rglob("*.py")):
            rel = path.relative_to(ROOT).as_posix()
            if rel.startswith("wisar_env/core/") or rel == "wisar_env/vector.py":
                continue
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                core = isinstance(node, ast.ImportFrom) and node.module in _CORE
                if core and any(a.name == name for a in node.names):  # type: ignore[union-attr]
                    users.append(rel)
    assert users == []


def test_the_published_graph_is_current() -> None:
    """docs/architecture.md shows docs/figures/package_graph.mmd: regenerated with
    ``python docs/package_graph.py --mermaid docs/figures/package_graph.mmd``."""
    shown = (ROOT / "docs/figures/package_graph.mmd").read_text(encoding="utf-8")
    assert shown == pg.layers_mermaid(pg.graph()) + "\n"


#: The most lines of code (docstring aside) a function of the package may have.
MAX_LINES = 60


def _code_lines(fn: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    """A function's lines from its first statement after the docstring to its last."""
    body = fn.body
    first = body[0]
    if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) and len(body) > 1:
        body = body[1:]
    return body[-1].end_lineno - body[0].lineno + 1  # type: ignore[operator]


def test_no_function_is_over_sixty_lines() -> None:
    long = set()
    for pkg in ("wisar_env", "baselines", "training"):
        for path in sorted((ROOT / pkg).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                fn = isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef)
                if fn and _code_lines(node) > MAX_LINES:  # type: ignore[arg-type]
                    long.add(f"{path.relative_to(ROOT).as_posix()}:{node.name}")  # type: ignore[attr-defined]
    assert not long, f"over {MAX_LINES} lines (docstring aside): {sorted(long)}"
