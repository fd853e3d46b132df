"""Every script in examples/ runs (small settings). SB3 and Gymnasium ones run by default; the
heavy stacks (RLlib, TorchRL, BenchMARL) only in the ``slow`` run, each skipped with the extra
to install when its framework is missing, except for the stacks named in the comma-separated
``WISAR_REQUIRE_STACKS`` (``.ci/stacks`` sets it): there a missing framework fails the test."""

from __future__ import annotations

import importlib
import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
_mentions = Path(__file__).read_text().count  # how often this file names a string


def _main(name: str) -> Any:
    """The script's ``main``, imported as module ``examples_<name>`` (registered in
    ``sys.modules``, so that what it defines pickles, as BenchMARL's task class must)."""
    module = f"examples_{name}"
    if module not in sys.modules:
        spec = importlib.util.spec_from_file_location(module, EXAMPLES / f"{name}.py")
        assert spec is not None and spec.loader is not None
        sys.modules[module] = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(sys.modules[module])
    return sys.modules[module].main


def _stack(module: str, extra: str) -> None:
    """Import the stack's ``module``; skip when it is missing, unless CI requires ``extra``."""
    if extra in os.environ.get("WISAR_REQUIRE_STACKS", "").split(","):
        importlib.import_module(module)  # fails the test, loudly, when the stack is broken
    else:
        pytest.importorskip(module, reason=f'needs the {extra} extra: pip install -e ".[{extra}]"')


def test_every_example_is_listed_and_tested() -> None:
    scripts = sorted(p.stem for p in EXAMPLES.glob("*.py"))
    readme = (EXAMPLES / "README.md").read_text()
    for s in scripts:
        assert f"`{s}.py`" in readme, f"examples/README.md does not list {s}.py"
        assert _mentions(f'_main("{s}")') == 1, f"{s}.py has no test"


def test_sb3_ppo_vecenv() -> None:
    pytest.importorskip(
        "stable_baselines3", reason='needs the train extra: pip install -e ".[train]"'
    )
    assert _main("sb3_ppo_vecenv")(["--timesteps", "256"]) >= 256


def test_sb3_ppo_supersuit() -> None:
    pytest.importorskip("supersuit", reason='needs the train extra: pip install -e ".[train]"')
    assert _main("sb3_ppo_supersuit")(["--timesteps", "256"]) >= 256


def test_gymnasium_single_robot() -> None:
    import gymnasium

    total = _main("gymnasium_single_robot")()
    assert isinstance(total, float)
    assert "wisar_env/SingleRobot-v0" in gymnasium.registry


@pytest.mark.slow
def test_rllib_shared_policy() -> None:
    """One iteration with two env runners on a local Ray (3 CPUs). Run as a script: Ray's
    workers must be able to load the env creator (``__main__`` is pickled by value)."""
    _stack("ray.rllib", "rllib")
    assert _mentions('_main("rllib_shared_policy")') == 1  # this test runs it as a script:
    args = ["--env-runners", "2", "--batch", "128"]
    done = subprocess.run(
        [sys.executable, str(EXAMPLES / "rllib_shared_policy.py"), *args],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    steps = re.search(r"iteration 1: ([0-9.]+) env steps", done.stdout)
    assert steps is not None and float(steps.group(1)) >= 128
    assert "policies trained: ['shared']" in done.stdout


@pytest.mark.slow
def test_torchrl_rollout() -> None:
    _stack("torchrl", "torchrl")
    rollout = _main("torchrl_rollout")(["--steps", "70"])  # tiny: 60 steps an episode at most
    assert tuple(rollout["agents", "observation"].shape[:3]) == (4, 70, 4)  # B, steps, robots
    assert int(rollout["next", "done"].sum()) >= 4  # every search ran on past an episode's end
    assert (rollout["next", "time_s"] >= 600.0).all()  # tiny's head start: the search's clock


@pytest.mark.slow
def test_benchmarl_task() -> None:
    _stack("benchmarl", "benchmarl")
    experiment = _main("benchmarl_task")(["--frames", "240"])
    assert experiment.total_frames == 240
