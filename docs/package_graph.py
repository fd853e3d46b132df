"""The import graph of wisar_env, baselines and training, read from the source (nothing imported).

Every ``import`` statement counts, those inside functions included (a lazy import is still a
dependency). Prints the graph as a Mermaid flowchart (of packages and of modules, edges grouped
by module), the import cycles and the upward imports; exits 1 if there is any of either.

::

    python docs/package_graph.py                 # the report on stdout
    python docs/package_graph.py --check         # only the cycles / upward imports (for CI)
    python docs/package_graph.py --mermaid docs/figures/package_graph.mmd

"Upward" follows the layers in :data:`LAYERS`: a module may import only modules of its own
layer or below (``wisar_env.core`` never imports the shells; ``baselines`` never imports
``training``).
"""

from __future__ import annotations

import argparse
import ast
import sys
from collections.abc import Iterable
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("wisar_env", "baselines", "training")

#: The layers' names, in the order of :data:`LAYERS`.
LAYER_NAMES = (
    "foundations", "model", "core", "shells", "policies", "evaluation", "studies", "training",
)  # fmt: skip
#: Layers, lowest first: a module's layer is that of the longest prefix listed.
LAYERS: tuple[tuple[str, ...], ...] = (
    tuple(
        f"wisar_env.{m}"
        for m in ["_checks", "_jit", "_moved", "_optional", "seeding", "pairwise", "geometry"]
    ),
    tuple(
        f"wisar_env.{m}"
        for m in [
            "behaviour",
            "config",
            "config_scene",
            "config_search",
            "config_limits",
            "prediction_config",
            "models",
            "obstacles",
            "terrain",
            "terrain_files",
            "layout",
            "rays",
            "contours",
            "lost_person",
            "profile_files",
            "prediction",
            "deployment",
            "real_terrain",
            "scenarios",
        ]
    ),
    ("wisar_env.core",),
    ("wisar_env",),
    ("baselines.policies", "baselines.contract"),
    ("baselines",),
    ("baselines.studies",),
    ("training",),
)


def module_name(path: Path) -> str:
    """``wisar_env/core/step.py`` -> ``wisar_env.core.step`` (packages: their ``__init__``)."""
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports_of(path: Path, name: str, modules: set[str]) -> set[str]:
    """The project modules ``path`` imports (at any depth of its code)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    is_pkg = path.name == "__init__.py"
    found: set[str] = set()
    for node in ast.walk(tree):
        targets: Iterable[str] = ()
        if isinstance(node, ast.Import):
            targets = (a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = name.split(".") if is_pkg else name.split(".")[:-1]
                anchor = anchor[: len(anchor) - node.level + 1]
                base = ".".join([*anchor, base]) if base else ".".join(anchor)
            # "from pkg import mod" names a module; "from mod import func" the module itself
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base
                       for a in node.names]  # fmt: skip
        for t in targets:
            while t and t not in modules:
                t = t.rpartition(".")[0]
            if t and t != name and t.split(".")[0] in PACKAGES:
                found.add(t)
    return found


def graph() -> dict[str, set[str]]:
    """Module -> the project modules it imports."""
    files = {module_name(p): p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}
    names = set(files)
    return {m: imports_of(p, m, names) for m, p in sorted(files.items())}


def cycles(g: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = 0
    for root in sorted(g):
        if root in index:
            continue
        work = [(root, iter(sorted(g[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(g.get(w, ())))))
                elif w in on:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                if len(comp) > 1:
                    out.append(sorted(comp))
    return out


def collapse(g: dict[str, set[str]], depth: int) -> dict[str, set[str]]:
    """The graph of module names cut to ``depth`` parts (``1``: the packages)."""

    def cut(m: str) -> str:
        return ".".join(m.split(".")[:depth])

    out: dict[str, set[str]] = {}
    for m, ts in g.items():
        out.setdefault(cut(m), set()).update(cut(t) for t in ts if cut(t) != cut(m))
    return out


def layer(module: str) -> int:
    """The layer of ``module`` (see :data:`LAYERS`)."""
    best, depth = len(LAYERS), -1
    for k, prefixes in enumerate(LAYERS):
        for p in prefixes:
            if (module == p or module.startswith(p + ".")) and p.count(".") > depth:
                best, depth = k, p.count(".")
    return best


def upward(g: dict[str, set[str]]) -> list[tuple[str, str]]:
    """The imports of a module from a layer above its own."""
    return [(m, t) for m, ts in g.items() for t in sorted(ts) if layer(t) > layer(m)]


def mermaid(g: dict[str, set[str]], depth: int) -> str:
    """A Mermaid flowchart of the graph with module names cut to ``depth`` parts."""

    c = collapse(g, depth)
    edges = sorted((a, b) for a, ts in c.items() for b in ts)
    nodes = sorted(c)
    lines = ["flowchart TD"]
    lines += [f"  {n.replace('.', '_')}[{n}]" for n in nodes]
    lines += [f"  {a.replace('.', '_')} --> {b.replace('.', '_')}" for a, b in edges]
    return "\n".join(lines)


def _short(module: str) -> str:
    """``wisar_env.core.step`` -> ``step``, ``baselines.evaluation.runner`` -> ``runner`` (a
    package: its name with ``__init__``)."""
    parts = module.split(".")
    if parts[:2] == ["wisar_env", "core"]:
        parts = parts[1:]
    return ".".join(parts[1:]) or f"{parts[0]}/__init__"


def layers_mermaid(g: dict[str, set[str]]) -> str:
    """A Mermaid flowchart of the layers, each listing its modules, with the imports between
    layers (an arrow ``a --> b``: a module of ``a`` imports one of ``b``)."""
    members: dict[int, list[str]] = {}
    for m in g:
        members.setdefault(layer(m), []).append(m)
    lines = ["flowchart TD"]
    for k in sorted(members):
        short = sorted(_short(m) for m in members[k])
        names = "<br/>".join(", ".join(short[i : i + 5]) for i in range(0, len(short), 5))
        lines.append(f'  {LAYER_NAMES[k]}["<b>{LAYER_NAMES[k]}</b><br/>{names}"]')
    edges = sorted(
        {(layer(m), layer(t)) for m, ts in g.items() for t in ts if layer(m) != layer(t)}
    )
    lines += [f"  {LAYER_NAMES[a]} --> {LAYER_NAMES[b]}" for a, b in edges]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Print the report; 1 if the graph has a cycle or an upward import."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="print only the problems")
    ap.add_argument("--mermaid", type=Path, help="also write the layers' flowchart here")
    args = ap.parse_args(argv)
    g = graph()
    cyc, up = cycles(g) + cycles(collapse(g, 1)), upward(g)
    if not args.check:
        print(f"{len(g)} modules, {sum(map(len, g.values()))} imports\n")
        print("```mermaid\n" + layers_mermaid(g) + "\n```\n")
    for c in cyc:
        print("cycle: " + " <-> ".join(c))
    for m, t in up:
        print(f"upward: {m} imports {t} (layer {layer(m)} -> {layer(t)})")
    if args.mermaid is not None:
        args.mermaid.parent.mkdir(parents=True, exist_ok=True)
        tmp = args.mermaid.with_suffix(".tmp")
        tmp.write_text(layers_mermaid(g) + "\n", encoding="utf-8")
        tmp.replace(args.mermaid)
    if not cyc and not up:
        print("no cycles, no upward imports")
    return 1 if cyc or up else 0


if __name__ == "__main__":
    sys.exit(main())
