"""wisar_env: multi-robot wilderness search and rescue as a PettingZoo environment.

After Macwan, Nejat & Benhabib, "Target-Motion Prediction for Robotic Search and Rescue in
Wilderness Environments", IEEE Trans. SMC-B 41(5), 2011 ([M11]).

Quick start::

    import wisar_env

    env = wisar_env.parallel_env()  # the paper's example, 19 robots
    obs, infos = env.reset(seed=0)

The package imports without matplotlib, torch or a display.
"""

from __future__ import annotations

from wisar_env import _moved
from wisar_env.config import EnvConfig
from wisar_env.env import env, parallel_env, raw_env
from wisar_env.gym_ids import register_ids
from wisar_env.scenarios import SCENARIOS, make_config, register_scenario
from wisar_env.vector import VectorEnv, vector_env

__version__ = "0.2.0"

_moved.install()  # the old paths of moved modules, with a DeprecationWarning
register_ids()  # gymnasium.make("wisar_env/SingleRobot-v0") in user code

__all__ = [
    "SCENARIOS",
    "EnvConfig",
    "VectorEnv",
    "__version__",
    "env",
    "make_config",
    "parallel_env",
    "raw_env",
    "register_scenario",
    "vector_env",
]
