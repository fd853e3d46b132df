"""RLlib multi-agent PPO on ``wisar_v1`` with one policy shared by every robot.

RLlib's ``ParallelPettingZooEnv`` wraps the PettingZoo parallel env as it is; every agent id
maps to the one policy ``"shared"`` (parameter sharing, as in ``wisar-train``). Env runners
collect the episodes in parallel, on this machine or on a Ray cluster.

    python examples/rllib_shared_policy.py                        # local Ray, 1 iteration
    python examples/rllib_shared_policy.py --env-runners 8 --iterations 50 \\
        --address ray://head-node:10001                           # on a running Ray cluster

On a cluster every node needs the same Python environment (``pip install "wisar-env[rllib]"``);
``--address auto`` joins the cluster this machine belongs to (started with ``ray start``).
"""

from __future__ import annotations

import argparse
from typing import Any

import ray
from ray.rllib.algorithms.ppo import PPOConfig
from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv
from ray.tune.registry import register_env

import wisar_env


def make_env(env_config: dict[str, Any]) -> ParallelPettingZooEnv:
    """The RLlib env: ``env_config`` holds ``scenario`` and any config overrides."""
    cfg = dict(env_config)
    return ParallelPettingZooEnv(wisar_env.parallel_env(cfg.pop("scenario", "tiny"), **cfg))


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--scenario", default="tiny")
    parser.add_argument("--iterations", type=int, default=1)
    parser.add_argument("--env-runners", type=int, default=1, help="parallel env runners")
    parser.add_argument("--address", default=None, help="Ray cluster address (default: local)")
    parser.add_argument("--batch", type=int, default=256, help="agent-steps per iteration")
    args = parser.parse_args(argv)

    if args.address:
        ray.init(address=args.address)
    else:
        ray.init(num_cpus=max(2, args.env_runners + 1), include_dashboard=False)
    register_env("wisar_v1", make_env)
    config = (
        PPOConfig()
        .environment("wisar_v1", env_config={"scenario": args.scenario, "time_limit_s": 600.0})
        .multi_agent(
            policies={"shared"},
            policy_mapping_fn=lambda agent_id, episode, **kwargs: "shared",
        )
        .env_runners(num_env_runners=args.env_runners, rollout_fragment_length="auto")
        .training(train_batch_size_per_learner=args.batch, minibatch_size=64, num_epochs=1)
    )
    algo = config.build_algo()
    result: dict[str, Any] = {}
    for i in range(args.iterations):
        result = algo.train()
        runners = result.get("env_runners", {})
        print(
            f"iteration {i + 1}: {runners.get('num_env_steps_sampled_lifetime')} env steps, "
            f"episode return mean {runners.get('episode_return_mean')}"
        )
    trained = sorted(set(result.get("learners", {})) - {"__all_modules__"})
    print(f"policies trained: {trained}")  # one, shared by every robot
    algo.stop()
    ray.shutdown()
    return result


if __name__ == "__main__":
    main()
