"""A TorchRL rollout of ``wisar_v1`` on the native batched env (``wisar_env.torchrl``).

``WisarEnv(num_envs=B)`` is one TorchRL env over ``B`` searches of the batched core, as
``VmasEnv`` is over VMAS's: its tensors carry the searches first and, in the ``"agents"``
group, the robots second, so ``("agents", "observation")`` of a rollout has shape
``(B, steps, n_robots, obs_dim)``. The rollout runs on across episodes: a search that ends
reports ``done`` and TorchRL resets it in place (its ``"_reset"`` mask), to the episode the
vector env's auto-reset would start.

    python examples/torchrl_rollout.py --envs 8 --steps 50
"""

from __future__ import annotations

import argparse
from typing import Any

import torch

from wisar_env.torchrl import GROUP, WisarEnv


def main(argv: list[str] | None = None) -> Any:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--scenario", default="tiny")
    parser.add_argument("--envs", type=int, default=4, help="searches stepped together")
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0, help="env seed and torch's (actions)")
    args = parser.parse_args(argv)

    torch.manual_seed(args.seed)  # the random actions come from torch's generator
    env = WisarEnv(num_envs=args.envs, scenario=args.scenario, seed=args.seed)
    # random actions from the env's action spec, on past the end of an episode
    rollout = env.rollout(args.steps, break_when_any_done=False)
    obs = rollout[GROUP, "observation"]
    ended = int(rollout["next", "done"].sum())
    print(
        f"batch {tuple(env.batch_size)}; observation {tuple(obs.shape)}; "
        f"reward {tuple(rollout['next', GROUP, 'reward'].shape)}; "
        f"state {tuple(rollout['state'].shape)}; episodes ended {ended}"
    )
    env.close()
    return rollout


if __name__ == "__main__":
    main()
