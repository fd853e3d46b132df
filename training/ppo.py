"""Train PPO with parameter sharing on ``wisar_v1`` (console script ``wisar-train``).

Every robot of every env copy is one SB3 sub-environment (one shared network). Settings come
from a TOML file (``--config``, default ``training/configs/default.toml``) with four tables:
``[run]`` (scenario, timesteps, seed, n_envs, vec, threads, checkpoint_every, max_minutes,
progress), ``[env]`` (any ``wisar_env`` config override by field name), ``[ppo]`` (keyword
arguments of ``stable_baselines3.PPO``) and ``[policy]`` (``net_arch``, ``activation``,
``log_std_init``). ``--set table.key=value`` overrides one entry (TOML syntax for the value;
bare words are strings). Timesteps are agent-steps (one robot, one decision).

The run folder (``--out``) receives ``model.pt`` + ``model.json`` (the final policy in the
safe checkpoint format of :mod:`training.checkpoint`: tensors and a JSON description with the
env spec, loaded without running code), ``checkpoints/ppo_<N>_steps.pt/.json`` (periodic),
``env_config.json`` (scenario, overrides and the full env config), ``config.json`` (the resolved
settings and the command), ``progress.csv`` and TensorBoard event files (SB3's logger:
``tensorboard --logdir runs``) and ``episodes.csv`` (one row per finished episode).

A non-empty ``--out`` is refused unless ``--resume`` (the logs are appended to) or
``--overwrite`` (the old run files are removed first). Ctrl-C (SIGINT) and SIGTERM stop the run
and save the model, as the ``--max-minutes`` budget does. Every file is written atomically
(temporary name + rename), so a full disk or a kill leaves the last good file.

Examples::

    wisar-train --out runs/demo --timesteps 200000
    wisar-train --set env.w_coverage=20 --set ppo.learning_rate=1e-4 --max-minutes 70
    wisar-train --resume runs/demo/checkpoints/ppo_100000_steps --out runs/demo --timesteps 400000
    wisar-train --out runs/q --timesteps 50000 --eval-grid 5x8   # then learned vs scripted
"""

# The docstring above is the --help text. The settings are in training.settings, the run folder
# (refusal, logger, model files) in training.run_folder, the callbacks and the stop signals in
# training.learn_hooks.
from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

try:
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

from baselines.evaluation.io import atomic_write_text
from training.env_spec import EnvSpec
from training.learn_hooks import Stopped, _callbacks, stop_on_signals
from training.run_folder import _logger, _save, prepare_out
from training.settings import DEFAULT_CONFIG as DEFAULT_CONFIG
from training.settings import (
    DEFAULTS,
    VEC_ROUTES,
    add_settings_arguments,
    check_settings,
    check_vec,
    load_settings,
    parse_set,
    train_terrain_overrides,
)
from training.settings import protocol_of as protocol_of

__all__ = ["DEFAULTS", "build_vec_env", "load_settings", "main", "parse_set", "train"]


def build_vec_env(
    spec: EnvSpec, n_envs: int, vec: str, *, seed: int | None = None, monitor: Path | None = None,
    terrains: Mapping[str, Any] | None = None, central_state: bool = False,
    team_sizes: Sequence[int] = (), residual: bool = False,
) -> Any:  # fmt: skip
    """The SB3 vectorised env for ``spec`` by route ``vec`` (``run.vec``): ``"core"`` (every
    copy stepped in one call on the batched core; ``terrains`` are the copies' terrain fields,
    a stack or a pool, ``central_state`` appends the team state; ``team_sizes``: ``n_envs``
    copies of each team size, :class:`training.team_mix.TeamMixVecEnv`; ``residual``: basic
    motion's action in the observation, ``teacher + action`` played) or ``"supersuit"`` (one
    ``WisarEnv`` per copy through SuperSuit).

    Raises:
        ValueError: For another route (naming the allowed ones).
    """
    if check_vec("run.vec", vec) == "core":
        if team_sizes:
            from training.team_mix import TeamMixVecEnv

            return TeamMixVecEnv(spec, n_envs, team_sizes, seed=seed, monitor_path=monitor,
                                 terrains=terrains, central_state=central_state,
                                 residual=residual)  # fmt: skip
        from training.core_vec_env import CoreVecEnv

        return CoreVecEnv(spec, n_envs, seed=seed, monitor_path=monitor, terrains=terrains,
                          central_state=central_state, residual=residual)  # fmt: skip
    from training.supersuit_route import make_supersuit_vec_env

    return make_supersuit_vec_env(spec, n_envs, seed=seed, monitor_path=monitor)


def train(
    settings: dict[str, Any],
    out: Path,
    *,
    resume: Path | None = None,
    argv: Sequence[str] = (),
    allow_sb3_zip: bool = False,
) -> Path:
    """Train (or resume), save ``model.pt``/``model.json`` in ``out``; return the JSON path.

    The stages: the settings checked, the checkpoint to resume (its env replaces the
    settings'), the vec env, the run's records (``env_config.json``, ``config.json``), the
    model, then :func:`_learn` (with the callbacks and stop signals) and the final save.

    Raises:
        Stopped: After saving, if SIGINT or SIGTERM stopped the run.
    """
    import torch

    settings = check_settings(settings)
    run = settings["run"]
    torch.set_num_threads(int(run["threads"]))
    spec = EnvSpec(str(run["scenario"]), dict(settings["env"]))
    ck = None
    if resume is not None:
        from training.checkpoint import load_checkpoint

        ck = load_checkpoint(resume, allow_sb3_zip=allow_sb3_zip)
        if ck.env_spec is not None:
            spec = ck.env_spec
    out.mkdir(parents=True, exist_ok=True)
    first_seed = episode_seed(run["seed"], ck)
    venv = build_vec_env(
        spec, int(run["n_envs"]), str(run["vec"]), seed=first_seed,
        monitor=out / "episodes.csv", terrains=train_terrain_overrides(settings),
        central_state=settings["policy"]["critic"] == "central",
        team_sizes=tuple(run["team_sizes"]), residual=residual_run(settings, ck),
    )  # fmt: skip
    env_config = _record_run(out, settings, spec, venv, resume, argv, first_seed)
    model = _model(settings, venv, ck, resume)
    model.set_logger(_logger(out))
    callbacks = _callbacks(settings, out, venv.num_envs, spec, env_config)
    return _learn(model, venv, out, spec, callbacks, run, resumed=ck is not None)


def residual_run(settings: dict[str, Any], ck: Any = None) -> bool:
    """Whether the run trains a residual over basic motion: ``policy.residual``, or the
    checkpoint resumed is one.

    Raises:
        ValueError: If ``policy.residual`` contradicts the checkpoint resumed.
    """
    wanted = bool(settings["policy"]["residual"])
    if ck is None:
        return wanted
    have = ck.description["policy"].get("residual_of") is not None
    if wanted and not have:
        raise ValueError("policy.residual = true, but the checkpoint resumed is a pure policy")
    return have


def episode_seed(seed: int, ck: Any = None) -> int:
    """The training envs' first seed: ``run.seed``, or, resuming a checkpoint of N agent-steps,
    a seed drawn from (``run.seed``, N), so a resumed run plays new episodes, not the ones it
    began with, and stays reproducible."""
    if ck is None or not ck.num_timesteps:
        return int(seed)
    return int(np.random.SeedSequence([int(seed), int(ck.num_timesteps)]).generate_state(1)[0])


def _record_run(
    out: Path, settings: dict[str, Any], spec: EnvSpec, venv: Any, resume: Path | None,
    argv: Sequence[str], first_seed: int,
) -> Any:  # fmt: skip
    """Write ``env_config.json`` and ``config.json`` (settings, resume, the envs' first seed,
    command); return the env's config."""
    env_config = venv.get_attr("config", indices=0)[0]
    spec.save(out, env_config)
    record: dict[str, Any] = {"settings": settings, "resume": str(resume) if resume else None,
                              "episode_seed": first_seed}  # fmt: skip
    record["command"] = "wisar-train " + " ".join(argv)
    atomic_write_text(out / "config.json", json.dumps(record, indent=1) + "\n")
    return env_config


def _policy(settings: dict[str, Any], venv: Any, ck: Any) -> tuple[Any, dict[str, Any]]:
    """The policy class and its keyword arguments: the checkpoint's network when resuming,
    else ``[policy]``'s (the centralised critic learns the robot's part of the observation;
    ``"GRUPolicy"``: :class:`training.gru_policy.GRUPolicy`, the torch learner's)."""
    import torch

    pol = settings["policy"]
    if ck is not None:  # the network the weights were trained with
        net = ck.description["policy"]
        arch, activation, log_std = net["net_arch"], net["activation"], net["log_std_init"]
        lstm, gru = int(net.get("lstm_hidden_size") or 0), int(net.get("gru_hidden_size") or 0)
    else:
        a = list(pol["net_arch"])
        arch, activation, log_std = {"pi": a, "vf": a}, pol["activation"], pol["log_std_init"]
        lstm, gru = int(pol["lstm_hidden_size"]), int(pol["gru_hidden_size"])
    policy_kwargs: dict[str, Any] = {
        "net_arch": arch,
        "activation_fn": torch.nn.Tanh if activation == "tanh" else torch.nn.ReLU,
        "log_std_init": float(log_std),
    }
    if gru:  # ours: an encoder, a GRU, the heads (net_arch[0] the encoder, the rest the heads)
        policy_kwargs["gru_hidden_size"] = gru
        return "GRUPolicy", policy_kwargs
    if lstm:  # sb3-contrib's RecurrentPPO: an LSTM before the actor's and critic's MLPs
        policy_kwargs["lstm_hidden_size"] = lstm
        return "MlpLstmPolicy", policy_kwargs
    policy_class: Any = "MlpPolicy"
    if pol["critic"] == "central":  # actor: own observation; critic: team state
        from training.central_critic import CentralCriticPolicy

        policy_class = CentralCriticPolicy
        policy_kwargs["obs_dim"] = int(venv.obs_dim)
    return policy_class, policy_kwargs


def _ppo_kwargs(settings: dict[str, Any]) -> dict[str, Any]:
    """``[ppo]`` as ``PPO``'s keyword arguments (``lr_schedule = "linear"``: a learning rate
    decaying to 0 at the last timestep, and 0 after it)."""
    ppo = dict(settings["ppo"])
    if ppo.pop("lr_schedule", "constant") == "linear":
        lr0 = float(ppo["learning_rate"])
        # SB3 finishes the rollout that passes ``timesteps``: its update sees a remaining
        # progress below 0, which must not turn into a negative learning rate
        ppo["learning_rate"] = lambda remaining: lr0 * max(float(remaining), 0.0)
    return ppo


def _algorithm(settings: dict[str, Any], venv: Any, ck: Any) -> Any:
    """A fresh model of ``run.learner`` on ``venv``: SB3's ``PPO`` / sb3-contrib's
    ``RecurrentPPO``, or :class:`training.torch_ppo.TorchPPO` over an SB3 feed-forward policy
    or a :class:`training.gru_policy.GRUPolicy`."""
    policy_class, policy_kwargs = _policy(settings, venv, ck)
    seed, ppo = int(settings["run"]["seed"]), _ppo_kwargs(settings)
    if settings["run"]["learner"] == "torch":
        import torch

        from training.torch_ppo import PPOSettings, TorchPPO

        torch.manual_seed(seed)
        ppo = {k: v for k, v in ppo.items() if k in PPOSettings.__dataclass_fields__}
        lr = PPOSettings(**ppo).rate(1.0)
        obs, act = venv.observation_space, venv.action_space
        if policy_class == "GRUPolicy":
            from training.gru_policy import GRUPolicy

            policy: Any = GRUPolicy(obs, act, learning_rate=lr, **policy_kwargs)
        else:
            from stable_baselines3.common.policies import ActorCriticPolicy

            policy = ActorCriticPolicy(obs, act, lambda _: lr, **policy_kwargs)
        return TorchPPO(policy, venv, PPOSettings(**ppo), seed=seed)
    if policy_class == "MlpLstmPolicy":
        from sb3_contrib import RecurrentPPO

        algo: Any = RecurrentPPO
    else:
        from stable_baselines3 import PPO

        algo = PPO
    return algo(policy_class, venv, seed=seed, device="cpu", policy_kwargs=policy_kwargs,
                verbose=0, **ppo)  # fmt: skip


def _model(settings: dict[str, Any], venv: Any, ck: Any, resume: Path | None) -> Any:
    """The model on ``venv`` (:func:`_algorithm`), with the checkpoint's weights, optimizer
    state and step count when resuming.

    Raises:
        ValueError: If the checkpoint's observation shape is not the env's (``venv`` closed).
    """
    model = _algorithm(settings, venv, ck)
    scale = float(settings["policy"].get("critic_lr_scale", 1.0))
    if scale != 1.0:  # the critic's own step size (training/keep_start.py)
        from training.keep_start import scaled_optimizer

        model.policy.optimizer = scaled_optimizer(model.policy, scale)
    if ck is not None:
        if ck.policy.observation_space.shape != venv.observation_space.shape:
            venv.close()
            raise ValueError(
                f"--resume {resume}: its observation shape {ck.policy.observation_space.shape} "
                f"differs from the env's {venv.observation_space.shape}"
            )
        model.policy.load_state_dict(ck.policy.state_dict())
        if ck.optimizer_state is not None:
            model.policy.optimizer.load_state_dict(ck.optimizer_state)
        model.num_timesteps = ck.num_timesteps
    elif settings["policy"]["init"]:
        _start_from(model, Path(settings["policy"]["init"]))
    if residual_run(settings, ck):
        model.policy.residual_of = "basic_motion"
        if ck is None and not settings["policy"]["init"]:  # the action 0: the teacher exactly
            model.policy.action_net.weight.data.zero_()
            model.policy.action_net.bias.data.zero_()
    return model


def _start_from(model: Any, path: Path) -> None:
    """``policy.init``: the weights of the checkpoint at ``path`` (e.g. an imitation run's,
    :mod:`training.imitation`), not its optimizer or step count.

    Raises:
        ValueError: If its network or observation differs from the run's.
    """
    from training.checkpoint import load_checkpoint

    ck = load_checkpoint(path)
    mine, theirs = model.policy.state_dict(), ck.policy.state_dict()
    shapes = {k: tuple(v.shape) for k, v in mine.items()}
    if shapes != {k: tuple(v.shape) for k, v in theirs.items()}:
        raise ValueError(
            f"policy.init={str(path)!r}: its network differs from [policy]'s "
            "(net_arch, critic, the memory and the observation must match)"
        )
    model.policy.load_state_dict(theirs)


def _learn(
    model: Any, venv: Any, out: Path, spec: EnvSpec, callbacks: list[Any], run: dict[str, Any],
    *, resumed: bool,
) -> Path:  # fmt: skip
    """``model.learn`` up to ``run.timesteps`` under the stop signals; then (also when stopped)
    save ``out/model.*`` and close ``venv``; return the model's JSON path.

    Raises:
        Stopped: After saving, if SIGINT or SIGTERM stopped the run.
    """
    remaining = int(run["timesteps"]) - model.num_timesteps
    t0 = time.perf_counter()
    path = out / "model.json"
    try:
        with stop_on_signals() as request:
            model.learn(max(remaining, 0), callback=[*callbacks, request.callback()],
                        progress_bar=bool(run["progress"]),
                        reset_num_timesteps=not resumed)  # fmt: skip
            request.raise_if_stopped()
    except Stopped as stop:
        print(f"{stop.args[0]}: stopping at {model.num_timesteps} agent-steps", flush=True)
        raise
    finally:
        path = _save(out / "model", model, spec)
        try:
            venv.close()
        except Exception as exc:  # pragma: no cover - a worker already gone after a signal
            print(f"closing the envs failed: {exc}", file=sys.stderr)
        wall = time.perf_counter() - t0
        print(f"saved {path} after {model.num_timesteps} agent-steps, {wall / 60:.1f} min",
              flush=True)  # fmt: skip
    return path


def _evaluate(model: Path, spec: EnvSpec, grid: str, workers: int, out: Path) -> None:
    from baselines.evaluate import evaluate, markdown_table, summarise

    speeds, _, directions = grid.lower().partition("x")
    results = evaluate(
        [f"ppo:{model}", "basic_motion", "nonprobabilistic"],
        scenario=spec.scenario,
        overrides=spec.overrides,
        n_speeds=int(speeds),
        n_directions=int(directions),
        workers=workers,
    )
    table = markdown_table(summarise(results))
    atomic_write_text(out / "eval_summary.md", table)
    print(table)


def _parser() -> argparse.ArgumentParser:
    """``wisar-train``'s arguments (the module docstring is the description)."""
    parser = argparse.ArgumentParser(
        prog="wisar-train",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_settings_arguments(parser, "env.w_coverage=20 or ppo.learning_rate=1e-4")
    parser.add_argument("--timesteps", type=int, help="total agent-steps (run.timesteps)")
    parser.add_argument("--seed", type=int, help="seed (run.seed)")
    parser.add_argument("--n-envs", type=int, help="env copies (run.n_envs)")
    parser.add_argument("--vec", help=f"vec-env route (run.vec): {' | '.join(VEC_ROUTES)}")
    parser.add_argument("--threads", type=int, help="torch threads (run.threads)")
    parser.add_argument("--max-minutes", type=float, help="stop and save after this wall time")
    parser.add_argument("--out", type=Path, default=Path("runs/ppo"), help="run folder")
    parser.add_argument(
        "--resume", type=Path, help="checkpoint to continue from (stem, .json/.pt or run folder)"
    )
    parser.add_argument(
        "--overwrite", action="store_true", help="replace the run in a non-empty --out folder"
    )
    parser.add_argument(
        "--allow-sb3-zip",
        action="store_true",
        help="let --resume load a stable-baselines3 .zip (unpickled: only files you trust)",
    )
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    parser.add_argument(
        "--eval-grid", metavar="SxD", help="after training, evaluate on S speeds x D directions"
    )
    parser.add_argument("--eval-workers", type=int, default=1, help="evaluator processes")
    return parser


def _set_items(args: argparse.Namespace) -> list[str]:
    """The ``--set`` items, then the ``run.*`` shortcut flags as ``--set`` items."""
    cli = {
        "timesteps": args.timesteps,
        "seed": args.seed,
        "n_envs": args.n_envs,
        "vec": args.vec,
        "threads": args.threads,
        "max_minutes": args.max_minutes,
    }
    sets = [*args.set, *(f"run.{k}={v!r}" for k, v in cli.items() if v is not None)]
    if args.no_progress:
        sets.append("run.progress=false")
    return sets


def main(argv: Sequence[str] | None = None) -> int:
    """CLI entry point (``wisar-train --help``)."""
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        settings = load_settings(args.config, _set_items(args))
    except (ValueError, OSError, tomllib.TOMLDecodeError) as exc:
        parser.error(str(exc))
    argv_list = list(argv if argv is not None else sys.argv[1:])
    try:
        prepare_out(args.out, resume=args.resume is not None, overwrite=args.overwrite)
        model = train(settings, args.out, resume=args.resume, argv=argv_list,
                      allow_sb3_zip=args.allow_sb3_zip)  # fmt: skip
    except (ValueError, FileNotFoundError) as exc:
        parser.error(str(exc))
    except Stopped as stop:
        return 128 + stop.signum
    if args.eval_grid:
        spec = EnvSpec.load(args.out / "env_config.json")
        _evaluate(model, spec, args.eval_grid, args.eval_workers, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
