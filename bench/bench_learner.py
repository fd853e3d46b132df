"""Where a PPO iteration's time goes, for the four learners of ``wisar-train``, in one run.

SB3's PPO and sb3-contrib's RecurrentPPO (``run.learner = "sb3"``) and our own loop
(``run.learner = "torch"``, :mod:`training.torch_ppo`) with its feed-forward and its GRU policy.
Each is built as ``wisar-train`` builds it, on the any-size training setting
(``training/configs/anysize.toml``: ``--n-envs`` copies of 6, 10 and 19 robots on the terrain
pool, 64 steps a rollout, 4 minibatches, 3 epochs), and a few iterations are timed, cut into
parts by timing the calls the learner makes:

* ``collect``: the rollout (env steps, the policy's forward pass, the buffer, callbacks);
  ``env`` is the vec env's ``step_wait`` alone, inside it;
* ``minibatches``: SB3's rollout buffer's ``get`` (sampling and, for the recurrent one, padding
  the sequences); ours indexes its tensors inside the update (counted in ``other``);
* ``forward``: ``policy.evaluate_actions`` (SB3; for the recurrent one the LSTM over the padded
  sequences, then the heads) or ``evaluate_sequence`` (ours; for the GRU the whole rollout);
* ``backward``: ``torch.autograd.backward``;
* ``optimiser``: Adam's step and the gradient clipping;
* ``other``: the rest of the update (losses, statistics, logging).

The end-to-end figure is the iterations' samples over their wall time. Run::

    python bench/bench_learner.py [--n-envs 16] [--iterations 3] [--threads 1]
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
from training.settings import check_settings, load_settings, train_terrain_overrides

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


#: The learners measured: a label and the ``--set`` items over ``training/configs/anysize.toml``.
LEARNERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("SB3 PPO, MLP 2 x 128", ()),
    ("sb3-contrib RecurrentPPO, LSTM 128", ("policy.lstm_hidden_size=128",)),
    ("ours (run.learner = torch), MLP 2 x 128", ("run.learner='torch'",)),
    ("ours (run.learner = torch), GRU 64", ("run.learner='torch'", "policy.gru_hidden_size=64",
                                             "policy.net_arch=[128, 64]")),
)  # fmt: skip


def profile(sets: tuple[str, ...], n_envs: int, iterations: int) -> dict[str, float]:
    """Seconds per part over ``iterations`` PPO iterations of the learner that ``sets`` choose
    (built as ``wisar-train`` builds it, :func:`training.ppo._algorithm`), and their samples."""
    from training.ppo import _algorithm

    settings = check_settings(load_settings(CONFIG, [f"run.n_envs={n_envs}", *sets]))
    spec = EnvSpec(str(settings["run"]["scenario"]), dict(settings["env"]))
    venv = build_vec_env(spec, n_envs, "core", seed=0, terrains=train_terrain_overrides(settings),
                         team_sizes=tuple(settings["run"]["team_sizes"]))  # fmt: skip
    samples = int(settings["ppo"]["n_steps"]) * venv.num_envs
    model = _algorithm(settings, venv, None)
    ours = settings["run"]["learner"] == "torch"
    if ours:
        from stable_baselines3.common.logger import Logger

        model.set_logger(Logger(folder=None, output_formats=[]))
    else:
        model.verbose = 0
    model.learn(samples)  # warm-up: the first iteration (kernel compilation, allocations)
    timer = Timer()
    opt = model.policy.optimizer
    with contextlib.ExitStack() as stack:
        stack.enter_context(patched(venv, "step_wait", timer.wrap("env", venv.step_wait)))
        if ours:  # its minibatches are index tensors, made inside the update
            net = model.net
            stack.enter_context(patched(net, "evaluate_sequence",
                                        timer.wrap("forward", net.evaluate_sequence)))  # fmt: skip
            stack.enter_context(patched(model, "update", timer.wrap("train", model.update)))
        else:
            buffer, pol = model.rollout_buffer, model.policy
            get = timer.wrap_generator("minibatches", buffer.get)
            stack.enter_context(patched(buffer, "get", get))
            forward = timer.wrap("forward", pol.evaluate_actions)
            stack.enter_context(patched(pol, "evaluate_actions", forward))
            stack.enter_context(patched(model, "train", timer.wrap("train", model.train)))
        stack.enter_context(
            patched(torch.autograd, "backward", timer.wrap("backward", torch.autograd.backward))
        )
        stack.enter_context(patched(opt, "step", timer.wrap("optimiser", opt.step)))
        clip = torch.nn.utils.clip_grad_norm_
        stack.enter_context(patched(torch.nn.utils, "clip_grad_norm_",
                                    timer.wrap("optimiser", clip)))  # fmt: skip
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
    parser.add_argument("--iterations", type=int, default=3, help="timed iterations each")
    parser.add_argument("--threads", type=int, default=1, help="torch threads")
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    print(f"{platform.processor() or platform.machine()}, torch {torch.__version__}, "
          f"{args.threads} thread(s), {args.n_envs} copies of 6 + 10 + 19 robots, "
          "n_steps 64, 4 minibatches, 3 epochs")  # fmt: skip
    print("| learner | agent-steps/s end to end | collect (env) | minibatches | forward | "
          "backward | optimiser | other | µs a sample |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|")
    for name, sets in LEARNERS:
        s = profile(sets, args.n_envs, args.iterations)
        share = {k: 100 * s.get(k, 0.0) / s["wall"] for k in PARTS}
        print(f"| {name} | {s['samples'] / s['wall']:,.0f} | {share['collect']:.0f} % "
              f"({share['env']:.0f} %) | {share['minibatches']:.0f} % | {share['forward']:.0f} % "
              f"| {share['backward']:.0f} % | {share['optimiser']:.0f} % | "
              f"{share['other']:.0f} % | {1e6 * s['wall'] / s['samples']:.1f} |",
              flush=True)  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
