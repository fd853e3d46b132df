"""A TorchRL rollout of ``wisar_v0`` through ``PettingZooWrapper``.

TorchRL groups agents with the same spaces; all robots share one group (``"robot"``), so the
rollout's tensors carry a leading agent dimension: ``("robot", "observation")`` has shape
``(steps, n_robots, obs_dim)``.

    python examples/torchrl_rollout.py --steps 50
"""

from __future__ import annotations

import argparse
from typing import Any

from torchrl.envs.libs.pettingzoo import PettingZooWrapper

import wisar_env


def main(argv: list[str] | None = None) -> Any:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--scenario", default="tiny")
    parser.add_argument("--steps", type=int, default=20)
    args = parser.parse_args(argv)

    env = PettingZooWrapper(
        env=wisar_env.parallel_env(args.scenario),
        use_mask=True,  # robots leave when the search ends; the mask says which are live
        categorical_actions=False,
        seed=0,
    )
    rollout = env.rollout(args.steps)  # random actions from the env's action spec
    groups = list(env.group_map)
    obs = rollout[groups[0], "observation"]
    print(f"groups {env.group_map}; observation {tuple(obs.shape)}; "
          f"reward {tuple(rollout['next', groups[0], 'reward'].shape)}")  # fmt: skip
    env.close()
    return rollout


if __name__ == "__main__":
    main()
