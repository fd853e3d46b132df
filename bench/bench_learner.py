"""Where a PPO iteration's time goes: SB3's PPO and sb3-contrib's RecurrentPPO, in one run.

For each learner, on the any-size training setting (``training/configs/anysize.toml``'s env,
``--n-envs`` copies of 6, 10 and 19 robots on the terrain pool; one torch thread), a few
iterations of ``collect_rollouts`` + ``train`` are timed, and the update is cut into its parts
by timing the calls SB3 makes:

* ``collect``: the rollout (env steps, the policy's forward pass, the rollout buffer, callbacks);
  ``env`` is the vec env's ``step_wait`` alone, inside it;
* ``minibatches``: the rollout buffer's ``get`` (sampling and, for the recurrent one, padding the
  sequences);
* ``forward``: ``policy.evaluate_actions`` (for the recurrent one: the LSTM over the padded
  sequences, then the heads);
* ``backward``: ``torch.autograd.backward``;
* ``optimiser``: Adam's step and the gradient clipping;
* ``other``: the rest of ``train`` (losses, statistics, logging).

The end-to-end figure is the iteration's samples over its wall time. Run::

    python bench/bench_learner.py [--n-envs 16] [--iterations 3] [--recurrent-n-steps 64]
"""

from __future__ import annotations

import argparse
import contextlib
import platform
import sys
import time
from collections import defaultdict
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import torch

from training.env_spec import EnvSpec
from training.ppo import build_vec_env
from training.settings import load_settings, train_terrain_overrides

CONFIG = Path(__file__).resolve().parents[1] / "training" / "configs" / "anysize.toml"
PARTS = ("env", "collect", "minibatches", "forward", "backward", "optimiser", "other")


class Timer:
    """Seconds spent per named part, summed over calls."""

    def __init__(self) -> None:
        self.secs: dict[str, float] = defaultdict(float)

    def wrap(self, name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        def timed(*args: Any, **kwargs: Any) -> Any:
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                self.secs[name] += time.perf_counter() - t0

        return timed

    def wrap_generator(self, name: str, fn: Callable[..., Iterator[Any]]) -> Callable[..., Any]:
        def timed(*args: Any, **kwargs: Any) -> Iterator[Any]:
            it = fn(*args, **kwargs)
            while True:
                t0 = time.perf_counter()
                try:
                    item = next(it)
                except StopIteration:
                    self.secs[name] += time.perf_counter() - t0
                    return
                self.secs[name] += time.perf_counter() - t0
                yield item

        return timed


@contextlib.contextmanager
def patched(obj: Any, name: str, value: Any) -> Iterator[None]:
    old = getattr(obj, name)
    setattr(obj, name, value)
    try:
        yield
    finally:
        setattr(obj, name, old)


def profile(recurrent: bool, n_envs: int, n_steps: int, iterations: int) -> dict[str, float]:
    """Seconds per part over ``iterations`` PPO iterations, and the samples they made."""
    settings = load_settings(CONFIG, [f"run.n_envs={n_envs}"])
    spec = EnvSpec(str(settings["run"]["scenario"]), dict(settings["env"]))
    venv = build_vec_env(spec, n_envs, "core", seed=0, terrains=train_terrain_overrides(settings),
                         team_sizes=tuple(settings["run"]["team_sizes"]))  # fmt: skip
    samples = n_steps * venv.num_envs
    kwargs: dict[str, Any] = {"n_steps": n_steps, "batch_size": samples // 4, "n_epochs": 3,
                              "device": "cpu", "verbose": 0, "seed": 0}  # fmt: skip
    policy_kwargs: dict[str, Any] = {"net_arch": [128, 128], "activation_fn": torch.nn.Tanh}
    if recurrent:
        from sb3_contrib import RecurrentPPO

        policy_kwargs["lstm_hidden_size"] = 128
        model: Any = RecurrentPPO("MlpLstmPolicy", venv, policy_kwargs=policy_kwargs, **kwargs)
    else:
        from stable_baselines3 import PPO

        model = PPO("MlpPolicy", venv, policy_kwargs=policy_kwargs, **kwargs)
    model.learn(samples)  # warm-up: the first iteration (kernel compilation, allocations)
    timer = Timer()
    buffer = model.rollout_buffer
    opt = model.policy.optimizer
    with contextlib.ExitStack() as stack:
        stack.enter_context(patched(venv, "step_wait", timer.wrap("env", venv.step_wait)))
        stack.enter_context(patched(buffer, "get", timer.wrap_generator("minibatches", buffer.get)))
        stack.enter_context(
            patched(
                model.policy,
                "evaluate_actions",
                timer.wrap("forward", model.policy.evaluate_actions),
            )
        )
        stack.enter_context(
            patched(torch.autograd, "backward", timer.wrap("backward", torch.autograd.backward))
        )
        stack.enter_context(patched(opt, "step", timer.wrap("optimiser", opt.step)))
        clip = torch.nn.utils.clip_grad_norm_
        stack.enter_context(patched(torch.nn.utils, "clip_grad_norm_",
                                    timer.wrap("optimiser", clip)))  # fmt: skip
        stack.enter_context(patched(model, "train", timer.wrap("train", model.train)))
        t0 = time.perf_counter()
        model.learn(iterations * samples, reset_num_timesteps=False)
        wall = time.perf_counter() - t0
    secs = dict(timer.secs)
    done = model.num_timesteps - samples
    parts = sum(secs.get(k, 0.0) for k in ("minibatches", "forward", "backward", "optimiser"))
    secs["other"] = secs["train"] - parts  # the update's losses, statistics and logging
    secs["collect"] = wall - secs["train"]  # the rest of learn() is the rollout
    secs["wall"], secs["samples"] = wall, float(done)
    venv.close()
    return secs


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--n-envs", type=int, default=16, help="copies of each team size")
    parser.add_argument("--n-steps", type=int, default=64, help="PPO's n_steps")
    parser.add_argument("--recurrent-n-steps", type=int, default=64, help="RecurrentPPO's")
    parser.add_argument("--iterations", type=int, default=3, help="timed iterations each")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    print(f"{platform.processor() or platform.machine()}, torch {torch.__version__}, 1 thread, "
          f"{args.n_envs} copies of 6 + 10 + 19 robots")  # fmt: skip
    print("| learner | agent-steps/s end to end | collect (env) | minibatches | forward | "
          "backward | optimiser | other | µs a sample |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|")
    for name, recurrent, n_steps in (("SB3 PPO, MLP 2 x 128", False, args.n_steps),
                                     ("sb3-contrib RecurrentPPO, LSTM 128", True,
                                      args.recurrent_n_steps)):  # fmt: skip
        s = profile(recurrent, args.n_envs, n_steps, args.iterations)
        share = {k: 100 * s.get(k, 0.0) / s["wall"] for k in PARTS}
        print(f"| {name} | {s['samples'] / s['wall']:,.0f} | {share['collect']:.0f} % "
              f"({share['env']:.0f} %) | {share['minibatches']:.0f} % | {share['forward']:.0f} % "
              f"| {share['backward']:.0f} % | {share['optimiser']:.0f} % | "
              f"{share['other']:.0f} % | {1e6 * s['wall'] / s['samples']:.1f} |")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
