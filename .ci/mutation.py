"""Mutation testing of the model and core modules with mutmut (``make mutation``; issue #13).

``run [MODULE ...]`` runs mutmut once per module (all of ``[tool.wisar-mutation.modules]`` in
pyproject.toml when none is named), each in its own folder ``.mutation/<module>/``: a copy of
``wisar_env/`` and ``tests/`` with a ``pyproject.toml`` whose ``[tool.mutmut]`` mutates only that
module and selects only that module's tests (plus ``tests/test_mutation_kills_<module>.py`` when
it exists). One worker, so it shares a small machine; mutmut then runs, per mutant, only the
selected tests that reach the mutated function.

``report`` turns every module's results into a table (tried / killed / timeout / survived /
equivalent / score / minutes) and the list of mutants not killed, written atomically to
``docs/mutation_report.md``. Mutants judged equivalent are listed, with the reason, in
``.ci/mutation_equivalent.txt`` (``name  # reason`` per line).

Score = (killed + timeout) / (tried - equivalent).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import tomllib

ROOT = Path(__file__).resolve().parent.parent
WORK = ROOT / ".mutation"
EQUIVALENT = ROOT / ".ci" / "mutation_equivalent.txt"
REPORT = ROOT / "docs" / "mutation_report.md"
BIN = Path(sys.executable).parent
_LINE = re.compile(r"^\s*(?P<name>\S+__mutmut_\d+): (?P<status>.+?)\s*$")


def settings() -> tuple[dict[str, list[str]], dict[str, object]]:
    data = tomllib.loads((ROOT / "pyproject.toml").read_text("utf-8"))["tool"]["wisar-mutation"]
    return data["modules"], data["mutmut"]


def _toml(value: object) -> str:
    return json.dumps(value)  # lists of strings and strings: JSON is valid TOML here


def tests_for(module: str, tests: list[str]) -> list[str]:
    extra = ROOT / "tests" / f"test_mutation_kills_{module.replace('/', '_')}.py"
    return [*tests, f"tests/{extra.name}"] if extra.exists() else list(tests)


_KERNEL_DECORATOR = re.compile(r"^@(kernel|batched|stage)\n", re.M)


def unwrap_kernels(path: Path) -> None:
    """Drop the ``@kernel`` / ``@batched`` / ``@stage`` lines of a copied module: mutmut 3 leaves
    decorated functions alone, and with ``NUMBA_DISABLE_JIT=1`` (set for the run) a kernel is its
    plain Python function anyway, so the copy runs the same code with the kernels open to
    mutants."""
    text = path.read_text("utf-8")
    bare = _KERNEL_DECORATOR.sub("", text)
    if bare != text:
        path.write_text(bare, "utf-8")


def prepare(module: str, tests: list[str], base: dict[str, object]) -> Path:
    wd = WORK / module.replace("/", "_")
    shutil.rmtree(wd, ignore_errors=True)
    wd.mkdir(parents=True)
    ignore = shutil.ignore_patterns("__pycache__", ".hypothesis", ".pytest_cache")
    shutil.copytree(ROOT / "wisar_env", wd / "wisar_env", ignore=ignore)
    shutil.copytree(ROOT / "tests", wd / "tests", ignore=ignore)
    for path in (wd / "wisar_env").rglob("*.py"):
        unwrap_kernels(path)
    pytest_opts = tomllib.loads((ROOT / "pyproject.toml").read_text("utf-8"))["tool"]["pytest"]
    lines = ["[tool.pytest.ini_options]"]
    lines += [f"{k} = {_toml(v)}" for k, v in pytest_opts["ini_options"].items()]
    lines += ["", "[tool.mutmut]"]
    lines += [f"{k} = {_toml(v)}" for k, v in base.items()]
    lines += [f"only_mutate = {_toml([f'wisar_env/{module}.py'])}"]
    lines += [f"pytest_add_cli_args_test_selection = {_toml(tests)}"]
    (wd / "pyproject.toml").write_text("\n".join(lines) + "\n", "utf-8")
    return wd


def run(modules: list[str]) -> None:
    table, base = settings()
    for module in modules:
        if module not in table:
            raise SystemExit(f"unknown MODULE {module!r}; one of {sorted(table)}")
        tests = tests_for(module, table[module])
        wd = prepare(module, tests, base)
        print(f"== mutmut: wisar_env/{module}.py with {' '.join(tests)}", flush=True)
        t0 = time.perf_counter()
        with open(wd / "mutmut.log", "w", encoding="utf-8") as log:
            subprocess.run(
                [str(BIN / "mutmut"), "run", "--max-children", "1"],
                cwd=wd,
                # the kernels run as Python, so that mutants inside them are seen
                env={**os.environ, "NUMBA_DISABLE_JIT": "1"},
                check=True,
                stdout=log,
                stderr=subprocess.STDOUT,
            )
        minutes = (time.perf_counter() - t0) / 60.0
        (wd / "minutes.txt").write_text(f"{minutes:.1f}\n", "utf-8")
        print(f"   done in {minutes:.1f} min", flush=True)


def results(wd: Path) -> dict[str, str]:
    out = subprocess.run(
        [str(BIN / "mutmut"), "results", "--all", "true"],
        cwd=wd,
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return {m["name"]: m["status"] for m in map(_LINE.match, out.splitlines()) if m}


def read_equivalent() -> dict[str, str]:
    equivalent = {}
    if EQUIVALENT.exists():
        for line in EQUIVALENT.read_text("utf-8").splitlines():
            name, _, reason = line.partition("#")
            if name.strip():
                equivalent[name.strip()] = reason.strip()
    return equivalent


def render() -> str:
    table, _ = settings()
    equivalent = read_equivalent()
    rows = [
        "| module | tried | killed | timeout | survived | equivalent | score | minutes |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    survivors: list[str] = []
    ran = 0
    for module in table:
        wd = WORK / module.replace("/", "_")
        name = f"`wisar_env/{module}.py`"
        if not (wd / "minutes.txt").exists():
            rows.append(f"| {name} | not run | | | | | | |")
            continue
        ran += 1
        mine = {k: v for k, v in results(wd).items() if v != "not checked"}
        counts = Counter(mine.values())
        tried = len(mine)
        killed, timeout = counts["killed"], counts["timeout"]
        survived = tried - killed - timeout  # survived, no tests, suspicious, segfault
        eq = sum(1 for k, v in mine.items() if k in equivalent and v == "survived")
        score = 100.0 * (killed + timeout) / (tried - eq) if tried > eq else 100.0
        minutes = (wd / "minutes.txt").read_text("utf-8").strip()
        rows.append(
            f"| {name} | {tried} | {killed} | {timeout} | {survived} | {eq} "
            f"| {score:.1f} % | {minutes} |"
        )
        for k, v in sorted(mine.items()):
            if v not in ("killed", "timeout"):
                why = equivalent.get(k)
                survivors.append(f"- `{k}` ({v})" + (f": equivalent, {why}" if why else ""))
    return "\n".join(
        [
            "# Mutation report",
            "",
            "Written by `make mutation` (`.ci/mutation.py`, mutmut); how to read it:",
            "[testing.md](testing.md#mutation-testing).",
            "Score = (killed + timeout) / (tried − equivalent); *survived* counts every mutant no",
            "selected test failed on (mutmut's survived, no tests, suspicious).",
            "",
            *rows,
            "",
            "## Mutants not killed",
            "",
            *(
                survivors
                or [
                    "none"
                    if ran
                    else "No module was run in the checkout that wrote this report, so it "
                    "lists none; the scores measured so far, with their dates and "
                    "commits, are in [testing.md](testing.md#mutation-testing)."
                ]
            ),
            "",
        ]
    )


def atomic_write_text(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.chmod(tmp, 0o644)  # mkstemp makes it 0600
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="run mutmut per module")
    r.add_argument("modules", nargs="*", help="e.g. deployment core/step (default: all)")
    rep = sub.add_parser("report", help="write docs/mutation_report.md")
    rep.add_argument("--out", type=Path, default=REPORT)
    args = ap.parse_args(argv)
    if args.cmd == "run":
        run(args.modules or list(settings()[0]))
    else:
        atomic_write_text(args.out, render())
        print(args.out.read_text("utf-8"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
