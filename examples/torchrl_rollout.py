"""A TorchRL rollout of ``wisar_v1`` through ``PettingZooWrapper``.

TorchRL groups agents with the same spaces; all robots share one group (``"robot"``), so the
rollout's tensors carry a leading agent dimension: ``("robot", "observation")`` has shape
``(steps, n_robots, obs_dim)``. The rollout runs on across episodes (an ended search is reset
in place), and each robot's infos come along under ``("robot", "info")``: their spec is read
from ``reset()``'s infos, which carry the same keys as every step's (docs/env.md).

    python examples/torchrl_rollout.py --steps 50
"""

from __future__ import annotations

import argparse
from typing import Any

import torch
from torchrl.envs.libs.pettingzoo import PettingZooWrapper

import wisar_env


def main(argv: list[str] | None = None) -> Any:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--scenario", default="tiny")
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0, help="env seed and torch's (actions)")
    args = parser.parse_args(argv)

    torch.manual_seed(args.seed)  # the random actions come from torch's generator

    env = PettingZooWrapper(
        env=wisar_env.parallel_env(args.scenario),
        use_mask=True,  # robots leave when the search ends; the mask says which are live
        categorical_actions=False,
        seed=args.seed,
    )
    # random actions from the env's action spec, on past the end of an episode
    rollout = env.rollout(args.steps, break_when_any_done=False)
    group = next(iter(env.group_map))
    obs = rollout[group, "observation"]
    ended = int(rollout["next", "done"].sum())
    print(
        f"groups {env.group_map}; observation {tuple(obs.shape)}; "
        f"reward {tuple(rollout['next', group, 'reward'].shape)}; "
        f"infos {sorted(rollout['next', group, 'info'].keys())}; episodes ended {ended}"
    )
    env.close()
    return rollout


if __name__ == "__main__":
    main()
