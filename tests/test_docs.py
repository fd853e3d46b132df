"""The docs: every code block in README.md and docs/*.md runs as written (shell commands with
small flags), every relative link resolves, and the site builds with ``mkdocs build --strict``.

Python blocks run in order per file, in one namespace per file, in a temporary folder. Shell
lines run there too, through the installed console scripts; the long ones get small-grid flags
appended (argparse keeps the last value, so e.g. ``--episodes 100`` becomes 2 episodes). A
command this test does not know fails the test: add a rule for it in :data:`SHORTEN` or, for set-up
commands that cannot run inside a test, in :data:`NOT_RUN` with the reason. ``text`` blocks
(commands for a cluster, signatures) and blocks that include a file (``--8<--``) are not run.
"""

from __future__ import annotations

import importlib.util
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")), ROOT / "examples/README.md"]
BIN = Path(sys.executable).parent

#: Flags appended to a command (by its first word) so that it runs in seconds.
SHORTEN: dict[str, list[str]] = {
    "wisar-eval": ["--speeds", "1", "--directions", "2", "--episodes", "2", "--workers", "1",
                   "--no-progress"],
    "wisar-train": ["--timesteps", "64", "--n-envs", "1", "--set", "ppo.n_steps=32",
                    "--set", "ppo.batch_size=32", "--no-progress"],
    "wisar-render": ["--set", "time_limit_s=300", "--size", "96", "--every", "5",
                     "--no-progress", "--overwrite"],
    "wisar-summary": [],
    "python": [],
}  # fmt: skip

#: Commands that are shown but not run here, with the reason.
NOT_RUN: dict[str, str] = {
    "make": "creates a venv and installs from the network (CI runs `make test` itself)",
    "pip": "installs packages (the test environment has them)",
    "tensorboard": "a server that does not exit",
    "python docs/make_real_terrain.py": "regenerates the published numbers (minutes)",
    "python -m baselines.studies": "regenerates a published study (tens of minutes); its "
    "machinery runs small in tests/test_studies.py",
    "python -m baselines.studies.robustness": "regenerates the robustness study (6 minutes); its "
    "machinery runs small in tests/test_robustness.py",
    "python -m baselines.evaluation.benchmark": "scores policies on the benchmark tasks "
    "(minutes); its machinery runs small in tests/test_benchmark.py",
    "wisar-train --config training/configs/team19.toml": "the 75-minute protocol run; its "
    "machinery runs small in tests/test_training.py (protocol, validation, best policy)",
    "python -m training.protocol runs/team19": "tests that finished run (12 minutes); it runs "
    "small in tests/test_training.py",
    "python -m training.plot_curve runs/team19": "draws that finished run's curve",
    "python -m training.protocol training/checkpoints/team19": "the shipped checkpoint's "
    "4-minute test; its episodes ship (docs/data/team19_test.jsonl.gz), which "
    "tests/test_published.py recomputes the page from",
    "wisar-train --out runs/tp_old --max-minutes 2.5": "a 2.5-minute throughput measurement",
    "wisar-train --config training/configs/anysize.toml": "a 16 M-agent-step any-size run "
    "(25-40 minutes); its machinery runs small in tests/test_team_mix.py (pool, team sizes, "
    "central critic, validation at every size)",
    "python -m training.protocol runs/ippo_s0": "needs that finished run; it runs small in "
    "tests/test_team_mix.py",
    "wisar-train --config training/configs/residual.toml": "a 3 M-agent-step residual run (6 "
    "minutes); its machinery runs small in tests/test_teacher.py (teacher, residual, anchor) "
    "and tests/test_torch_ppo.py (the torch learner and its GRU)",
    "python -m training.imitation --config training/configs/imitation.toml": "the DAgger run "
    "(10 minutes); it runs small in tests/test_teacher.py",
    "python bench/bench_learner.py": "times the four learners on 560 sub-environments (2-3 "
    "minutes a thread count); it runs small in tests/test_torch_ppo.py (slow)",
    "wisar-train --config training/configs/imitation.toml": "PPO from the imitation (12 "
    "minutes); policy.init and the anchor run small in tests/test_teacher.py",
}


def _blocks(path: Path) -> list[tuple[str, str]]:
    """``(language, code)`` of every fenced block, in order."""
    return re.findall(r"^```(\w+)\n(.*?)^```", path.read_text(), flags=re.M | re.S)


def _commands(code: str) -> list[str]:
    lines = code.replace("\\\n", " ").splitlines()
    return [c for c in (line.split(" #")[0].strip() for line in lines) if c and c[0] != "#"]


#: (text in the command, module it needs, extra that installs it)
NEEDS: list[tuple[str, str, str]] = [("--backend ray", "ray", "ray")]


def _run_shell(command: str, cwd: Path) -> str | None:
    """Run one documented command; a reason string if it could not run here."""
    for prefix in NOT_RUN:
        if command == prefix or command.startswith(prefix + " "):
            return None  # not run: see NOT_RUN
    for needle, module, extra in NEEDS:
        if needle in command and importlib.util.find_spec(module) is None:
            return f'{command!r} needs the {extra} extra: pip install -e ".[{extra}]"'
    argv = shlex.split(command)
    assert argv[0] in SHORTEN, f"no rule for the documented command {command!r}"
    if "--help" not in argv:
        argv += SHORTEN[argv[0]]
    if argv[0] == "python":
        argv[0] = sys.executable
        argv[1:2] = [str(ROOT / argv[1])] if argv[1].endswith(".py") else argv[1:2]
    env = {**os.environ, "PATH": f"{BIN}{os.pathsep}{os.environ['PATH']}", "MPLBACKEND": "Agg",
           "BROWSER": "true"}  # --open hands the page to `true`: no browser starts  # fmt: skip
    done = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, (
        f"{command!r} failed:\n{done.stdout[-2000:]}\n{done.stderr[-3000:]}"
    )
    return None


def _needs_train(code: str) -> bool:
    return "ppo:" in code or ("wisar-train" in code and "--help" not in code)


def _runnable(path: Path) -> list[tuple[str, str]]:
    """The python and bash blocks (not file includes: the examples run in test_examples.py)."""
    return [
        (lang, code)
        for lang, code in _blocks(path)
        if lang in ("python", "bash") and not code.startswith("--8<--")
    ]


#: extending.md registers entries: tests/test_extending.py runs it, a fresh interpreter a section
WITH_CODE = [p for p in DOCS if _runnable(p) and p.name != "extending.md"]


def test_the_docs_have_code_to_run() -> None:
    names = {p.name for p in WITH_CODE}
    assert {"README.md", "real_terrain.md", "scaling.md", "training.md", "results.md"} <= names


@pytest.mark.parametrize("path", WITH_CODE, ids=[p.relative_to(ROOT).as_posix() for p in WITH_CODE])
def test_code_blocks_run(path: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    blocks = _runnable(path)
    if any(_needs_train(code) for _, code in blocks):
        pytest.importorskip(
            "stable_baselines3", reason='needs the train extra: pip install -e ".[train]"'
        )
    (tmp_path / "training").mkdir()
    (tmp_path / "training" / "checkpoints").symlink_to(ROOT / "training" / "checkpoints")
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "data").symlink_to(ROOT / "docs" / "data")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    namespace: dict[str, object] = {"__name__": "__docs__"}
    missing = []
    for lang, code in blocks:
        if lang == "python":
            exec(compile(code, f"{path.name} (python block)", "exec"), namespace)
        else:
            missing += [m for c in _commands(code) if (m := _run_shell(c, tmp_path))]
    if missing:
        pytest.skip(f"every other block ran; not run: {'; '.join(missing)}")


def test_relative_links_resolve() -> None:
    """Links to other docs, figures and repository files (``../training/...``) exist."""
    bad = []
    for path in DOCS:
        for target in re.findall(r"\]\(([^)\s]+)\)", path.read_text()):
            if re.match(r"[a-z]+://|#|mailto:", target):
                continue
            if not (path.parent / target.split("#")[0]).exists():
                bad.append(f"{path.relative_to(ROOT)} -> {target}")
    assert not bad


#: Repository paths the pages name as code that are gone on purpose (history) or templates.
NAMED_BUT_GONE = {"baselines/ray_backend.py", "baselines/studies.py", "training/vec_env.py",
                  "wisar_env/wisar_vN.py"}  # fmt: skip


def test_repository_files_named_as_code_exist() -> None:
    """A repository file a page names in a code span (``training/teacher.py``: the site has no
    link to it) exists, unless it is listed as history or a template."""
    pat = (r"`((?:training|baselines|wisar_env|examples|bench|tests|docs|\.ci)/[\w./-]+"
           r"\.(?:py|toml|json|csv|md|sh|gz|png|txt))`")  # fmt: skip
    bad = sorted({f"{p.relative_to(ROOT)}: {m}" for p in DOCS
                  for m in re.findall(pat, p.read_text(encoding="utf-8"))
                  if not (ROOT / m).exists() and m not in NAMED_BUT_GONE})  # fmt: skip
    assert not bad, bad


def test_every_module_api_md_names_has_a_reference() -> None:
    """A public module the API page names (``wisar_env.rays``, ``training.checkpoint``, ...)
    has its ``::: module`` section in docs/reference/."""
    import importlib.util

    named = set(re.findall(r"`((?:wisar_env|baselines|training)(?:\.[a-z]\w*)*)",
                           (ROOT / "docs/api.md").read_text(encoding="utf-8")))  # fmt: skip
    modules = set()
    for name in named:
        parts, longest = name.split("."), name.split(".")[0]
        for cut in range(1, len(parts) + 1):  # the longest importable prefix
            try:
                found = importlib.util.find_spec(".".join(parts[:cut])) is not None
            except ImportError:  # a name inside a module, not a submodule
                break
            if found:
                longest = ".".join(parts[:cut])
        modules.add(longest)
    ref = "".join(p.read_text(encoding="utf-8") for p in (ROOT / "docs/reference").glob("*.md"))
    have = set(re.findall(r"^::: (\S+)", ref, re.M))
    private = {m for m in modules if any(p.startswith("_") for p in m.split("."))}
    assert len(modules) >= 20 and sorted(modules - have - private) == []


def test_mkdocs_build_strict(tmp_path: Path) -> None:
    pytest.importorskip("mkdocstrings", reason='needs the docs extra: pip install -e ".[docs]"')
    mkdocs = shutil.which("mkdocs", path=str(BIN)) or "mkdocs"
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    done = subprocess.run(
        [mkdocs, "build", "--strict", "-d", str(tmp_path / "site")],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-4000:]
    for page in ("index.html", "reference/wisar_env/index.html", "examples/index.html"):
        assert (tmp_path / "site" / page).is_file()
    assert "parallel_env" in (tmp_path / "site/reference/wisar_env/index.html").read_text()
