"""One robot of ``wisar_v1`` as a Gymnasium env, made with ``gymnasium.make``.

The other robots follow a fixed rule (``others="zero"``: they stay; ``"same"``: they copy the
controlled robot's action); the reward is the shared team reward. Any single-agent library
that takes a Gymnasium id can then use it.

    python examples/gymnasium_single_robot.py
"""

from __future__ import annotations

import gymnasium
from gymnasium.utils.env_checker import check_env

import wisar_env  # noqa: F401  (registers the package's Gymnasium ids)

ENV_ID = "wisar_env/SingleRobot-v0"


def main() -> float:
    env = gymnasium.make(ENV_ID, spec="tiny", others="same")
    check_env(env.unwrapped)
    obs, info = env.reset(seed=0)
    total, done = 0.0, False
    while not done:
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        total += float(reward)
        done = terminated or truncated
    print(f"{ENV_ID}: obs {obs.shape}, episode return {total:.2f}, found={info['found']}")
    env.close()
    return total


if __name__ == "__main__":
    main()
