"""Packaging: the wheel as a user gets it, installed in a fresh venv, outside the checkout.

The wheel is built offline from this checkout (``pip wheel --no-deps --no-build-isolation``) and
installed with ``--no-deps`` into a new venv created without pip. The venv finds the third-party
dependencies (numpy, pettingzoo, ...) through one ``.pth`` line naming this interpreter's
site-packages; a ``.pth`` *line* only extends ``sys.path``, so the checkout's editable install in
that folder stays inactive and every import of ``wisar_env``/``baselines``/``training`` resolves to
the wheel's copy (checked). Commands run with the venv's own console scripts from a temporary
folder, so nothing in the checkout (e.g. ``training/configs``) can be picked up by accident.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest
import tomllib

ROOT = Path(__file__).resolve().parents[1]

#: The names the README documents: top-level import packages and console scripts.
TOP_LEVEL = {"wisar_env", "baselines", "training"}
SCRIPTS = {"wisar-eval", "wisar-render", "wisar-summary", "wisar-train"}


#: Not copied into the build tree (local state that must not reach the wheel).
_LOCAL = ("build", "dist", "site", "results", "runs", ".git", ".venv*", "*.egg-info", "__pycache__",
          ".*_cache", ".hypothesis")  # fmt: skip


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The wheel, built from a clean copy of the checkout (so that no stale ``build/`` of the
    checkout can leak into it, and the checkout gets none)."""
    src = tmp_path_factory.mktemp("src") / "wisar_env_src"
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(*_LOCAL))
    out = tmp_path_factory.mktemp("dist")
    cmd = [sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--no-build-isolation"]
    subprocess.run([*cmd, "--no-index", "-w", str(out), str(src)], check=True, cwd=out)
    (path,) = out.glob("wisar_env-*.whl")
    return path


@pytest.fixture(scope="module")
def venv(wheel: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("venv") / "v"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(root)], check=True)
    py = root / "bin" / "python"
    site = subprocess.run(
        [str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.strip()
    Path(site, "_deps_from_test_env.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    pip = [sys.executable, "-m", "pip", "--python", str(py), "install", "--quiet", "--no-deps"]
    subprocess.run([*pip, "--no-index", str(wheel)], check=True)
    return root


def _run(venv: Path, *args: str, cwd: Path, timeout: float = 300) -> str:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    env["MPLBACKEND"] = "Agg"
    done = subprocess.run(
        list(args), cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout
    )
    assert done.returncode == 0, f"{args} failed:\n{done.stdout}\n{done.stderr}"
    return done.stdout


def test_wheel_holds_exactly_the_documented_names(wheel: Path) -> None:
    """Top-level packages and console scripts of the wheel are exactly those the README lists,
    and the version comes from ``wisar_env.__version__`` (one place)."""
    with zipfile.ZipFile(wheel) as z:
        names = z.namelist()
        info = next(n for n in names if n.endswith(".dist-info/entry_points.txt"))
        entry_points = z.read(info).decode()
        meta = z.read(info.replace("entry_points.txt", "METADATA")).decode()
    tops = {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")}
    assert tops == TOP_LEVEL
    scripts = re.search(r"\[console_scripts\]\n((?:.+\n?)*)", entry_points)
    assert scripts is not None
    assert {line.split("=")[0].strip() for line in scripts.group(1).splitlines()} == SCRIPTS
    # the policy source training registers (baselines finds ppo: here, never imports training)
    assert "[wisar_env.policies]\nppo = training.policy:PPOPolicy\n" in entry_points
    assert "training/configs/default.toml" in names
    assert any(n.startswith("wisar_env/data/") and n.endswith(".npz") for n in names)
    assert "wisar_env/py.typed" in names and "wisar_env/data/README.md" in names
    # the replay page's template, script and style (wisar-render --html)
    assert {f"wisar_env/viz/replay_assets/{n}" for n in ("page.html", "replay.js",
                                                         "replay.css")} <= set(names)  # fmt: skip
    # the real cases and their provenance note travel together
    assert {
        "baselines/studies/data/arizona.csv",
        "baselines/studies/data/README.md",
        "baselines/evaluation/data/arizona_cases.json",
    } <= set(names)
    version = re.search(
        r'^__version__ = "(.+)"$', (ROOT / "wisar_env/__init__.py").read_text(), re.M
    )
    assert version is not None and f"\nVersion: {version.group(1)}\n" in meta
    assert 'Requires-Dist: tomli>=1.1; python_version < "3.11"' in meta
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert pyproject["project"]["dynamic"] == ["version"]
    assert f"## [{version.group(1)}]" in (ROOT / "CHANGELOG.md").read_text()
    readme = (ROOT / "README.md").read_text()
    for name in [*TOP_LEVEL, *SCRIPTS]:
        assert f"`{name}`" in readme, f"README does not document {name}"
    assert "OpenAI Baselines" in readme
    assert (ROOT / "LICENSE").read_text().startswith("MIT License")


def test_wheel_install_runs_the_evaluator(venv: Path, tmp_path: Path) -> None:
    """A fresh venv with only the wheel imports the wheel's copy and runs ``wisar-eval``."""
    where = _run(
        venv,
        "python",
        "-c",
        "import wisar_env, baselines, training.ppo as p; "
        "print(wisar_env.__file__); print(p.DEFAULT_CONFIG); print(p.DEFAULT_CONFIG.is_file())",
        cwd=tmp_path,
    ).split()
    assert all(w.startswith(str(venv)) for w in where[:2]) and where[2] == "True"
    source = _run(
        venv,
        "python",
        "-c",
        "import baselines; s, path = baselines.policy_source('ppo:x'); "
        "print(s.__module__, s.__qualname__, path)",
        cwd=tmp_path,
    )
    assert source.split() == ["training.policy", "PPOPolicy", "x"]
    made = _run(
        venv,
        "python",
        "-c",
        "import gymnasium; e = gymnasium.make('wisar_env:wisar_env/SingleRobot-v0', spec='tiny'); "
        "print(e.reset(seed=0)[0].shape == e.observation_space.shape)",
        cwd=tmp_path,
    )
    assert made.split()[-1] == "True"
    out = tmp_path / "eval"
    _run(
        venv,
        "wisar-eval", "--scenario", "tiny", "--speeds", "1", "--directions", "2",
        "--workers", "1", "--no-progress", "--out", str(out),
        cwd=tmp_path,
    )  # fmt: skip
    rows = json.loads((out / "summary.json").read_text())["rows"]
    assert rows[0]["policy"] == "basic_motion" and rows[0]["episodes"] == 2
    assert "wisar-train" in _run(venv, "wisar-train", "--help", cwd=tmp_path)
    assert "wisar-render" in _run(venv, "wisar-render", "--help", cwd=tmp_path)
    table = _run(venv, "wisar-summary", str(out), cwd=tmp_path)
    row = rows[0]
    lo, hi = (100 * c for c in row["ci95"])
    assert (
        f"| basic_motion | {row['n_rays']} | 2 | {100 * row['success_rate']:.1f} % | "
        f"{lo:.1f}–{hi:.1f} % |" in table
    ), table
    assert "| policy | rays | 25 % | 50 % | 75 % | 90 % |" in table


@pytest.mark.slow
def test_wheel_install_trains_with_the_shipped_config(venv: Path, tmp_path: Path) -> None:
    """``wisar-train`` from a wheel install finds its default config (package data) and trains
    a few hundred steps (needs the ``train`` extra: ``pip install -e ".[train]"``)."""
    pytest.importorskip(
        "stable_baselines3", reason='needs the train extra: pip install -e ".[train]"'
    )
    out = tmp_path / "run"
    _run(
        venv,
        "wisar-train", "--timesteps", "384", "--n-envs", "1", "--no-progress",
        "--set", "run.scenario=tiny", "--set", "ppo.n_steps=64", "--set", "ppo.batch_size=64",
        "--out", str(out),
        cwd=tmp_path,
    )  # fmt: skip
    assert (out / "model.json").is_file() and (out / "model.pt").is_file()  # safe format
    record = json.loads((out / "config.json").read_text())
    assert record["settings"]["env"]["n_robots"] == 6  # from the shipped default.toml
