"""The package's Gymnasium ids work in user code: registered by ``import wisar_env``, or by
naming the module in the id, each in a fresh interpreter (nothing registered before)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

MADE = (
    "import sys, gymnasium\n"
    "e = gymnasium.make({id!r}, spec='tiny', others='same')\n"
    "from gymnasium.utils.env_checker import check_env\n"
    "check_env(e.unwrapped)\n"
    "obs, info = e.reset(seed=0)\n"
    "obs, r, term, trunc, info = e.step(e.action_space.sample())\n"
    "print(obs.shape == e.observation_space.shape, type(e.unwrapped).__name__,\n"
    "      'torch' in sys.modules)\n"
)


def _fresh(code: str) -> list[str]:
    env = os.environ | {"PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                          cwd=ROOT, check=False)  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout.split()


@pytest.mark.parametrize(
    ("prelude", "env_id"),
    [
        ("import wisar_env\n", "wisar_env/SingleRobot-v0"),
        ("", "wisar_env:wisar_env/SingleRobot-v0"),
    ],
    ids=["import-first", "module-in-the-id"],
)
def test_gymnasium_make_works_in_user_code(prelude: str, env_id: str) -> None:
    assert _fresh(prelude + MADE.format(id=env_id)) == ["True", "SingleAgentView", "False"]


def test_importing_registers_once_and_imports_nothing_of_training() -> None:
    out = _fresh(
        "import sys, gymnasium, wisar_env\n"
        "from wisar_env.gym_ids import IDS, register_ids\n"
        "register_ids()\n"
        "print(sorted(IDS) == sorted(k for k in gymnasium.registry if k.startswith('wisar_env/')),"
        " any(m == 'training' or m.startswith('training.') for m in sys.modules))\n"
    )
    assert out == ["True", "False"]


def test_a_users_training_module_does_not_hide_the_env(tmp_path: Path) -> None:
    """A ``training.py`` in the user's folder (which hides this project's ``training``) does
    not stop the id: its env lives in ``wisar_env``."""
    (tmp_path / "training.py").write_text("X = 1\n")
    env = os.environ | {"PYTHONPATH": f"{tmp_path}{os.pathsep}{ROOT}"}
    code = ("import gymnasium, wisar_env, training\n"
            "e = gymnasium.make('wisar_env/SingleRobot-v0', spec='tiny')\n"
            "print(type(e.unwrapped).__name__, training.X)\n")  # fmt: skip
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=env, cwd=tmp_path, check=False)  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.split() == ["SingleAgentView", "1"]


def test_the_old_path_still_imports_with_a_warning() -> None:
    out = _fresh(
        "import warnings\n"
        "with warnings.catch_warnings(record=True) as w:\n"
        "    warnings.simplefilter('always')\n"
        "    from training.single_agent import SingleAgentView\n"
        "import wisar_env.single_agent as new\n"
        "print(SingleAgentView is new.SingleAgentView,"
        " any('wisar_env.single_agent' in str(x.message) for x in w))\n"
    )
    assert out == ["True", "True"]
