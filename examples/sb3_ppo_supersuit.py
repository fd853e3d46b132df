"""SB3 PPO with parameter sharing through SuperSuit.

SuperSuit's ``pettingzoo_env_to_vec_env_v1`` + ``concat_vec_envs_v1`` is the route most
PettingZoo users try first; :mod:`training.supersuit_route` wraps it with the fixes it needs
under SB3 2.x / Gymnasium 1.x (seeding, attribute access, final infos, time-limit truncation).

    python examples/sb3_ppo_supersuit.py --timesteps 20000
"""

from __future__ import annotations

import argparse

from stable_baselines3 import PPO

from training.env_spec import EnvSpec
from training.supersuit_route import make_supersuit_vec_env


def main(argv: list[str] | None = None) -> float:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--scenario", default="tiny")
    parser.add_argument("--timesteps", type=int, default=512, help="agent-steps")
    parser.add_argument("--n-envs", type=int, default=2, help="env copies")
    args = parser.parse_args(argv)

    venv = make_supersuit_vec_env(EnvSpec(args.scenario), args.n_envs, seed=0)
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=128, seed=0, device="cpu")
    model.learn(args.timesteps)
    print(f"trained {model.num_timesteps} agent-steps on {venv.num_envs} robots (SuperSuit)")
    venv.close()
    return float(model.num_timesteps)


if __name__ == "__main__":
    main()
