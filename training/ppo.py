"""Train PPO with parameter sharing on ``wisar_v0`` (console script ``wisar-train``).

Every robot of every env copy is one SB3 sub-environment (one shared network). Settings come
from a TOML file (``--config``, default ``training/configs/default.toml``) with four tables:
``[run]`` (scenario, timesteps, seed, n_envs, vec, threads, checkpoint_every, max_minutes,
progress), ``[env]`` (any ``wisar_env`` config override by field name), ``[ppo]`` (keyword
arguments of ``stable_baselines3.PPO``) and ``[policy]`` (``net_arch``, ``activation``,
``log_std_init``). ``--set table.key=value`` overrides one entry (TOML syntax for the value;
bare words are strings). Timesteps are agent-steps (one robot, one decision).

The run folder (``--out``) receives ``model.zip`` (final), ``checkpoints/ppo_<N>_steps.zip``
(periodic), ``env_config.json`` (scenario, overrides and the full env config), ``config.json``
(the resolved settings and the command), ``progress.csv`` and TensorBoard event files (SB3's
logger: ``tensorboard --logdir runs``) and ``episodes.csv`` (one row per finished episode).

Examples::

    wisar-train --out runs/demo --timesteps 200000
    wisar-train --set env.w_coverage=20 --set ppo.learning_rate=1e-4 --max-minutes 70
    wisar-train --resume runs/demo/checkpoints/ppo_100000_steps.zip --timesteps 400000
    wisar-train --out runs/q --timesteps 50000 --eval-grid 5x8   # then learned vs scripted
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
import time
from collections.abc import Sequence
from importlib.resources import files
from pathlib import Path
from typing import Any

try:
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

from training.env_spec import EnvSpec, find_env_config

__all__ = ["DEFAULTS", "build_vec_env", "load_settings", "main", "parse_set", "train"]

#: The shipped settings file (package data, so it is found from a wheel install too).
DEFAULT_CONFIG = Path(str(files("training") / "configs" / "default.toml"))

#: Built-in settings (the config file and ``--set`` override them).
DEFAULTS: dict[str, dict[str, Any]] = {
    "run": {
        "scenario": "paper_example",
        "timesteps": 1_000_000,
        "seed": 0,
        "n_envs": 1,
        "vec": "ours",
        "threads": 1,
        "checkpoint_every": 500_000,
        "max_minutes": 0.0,
        "progress": True,
    },
    "env": {},
    "ppo": {
        "learning_rate": 3e-4,
        "n_steps": 128,
        "batch_size": 1024,
        "n_epochs": 5,
        "gamma": 0.99,
        "gae_lambda": 0.95,
        "clip_range": 0.2,
        "ent_coef": 0.0,
        "vf_coef": 0.5,
        "max_grad_norm": 0.5,
    },
    "policy": {"net_arch": [128, 128], "activation": "tanh", "log_std_init": 0.0},
}

_ACTIVATIONS = ("tanh", "relu")


def parse_set(item: str) -> tuple[str, str, Any]:
    """``"table.key=value"`` -> ``(table, key, value)``; the value in TOML syntax, else a string.

    Raises:
        ValueError: Without ``=`` or a known ``table.`` prefix.
    """
    name, sep, raw = item.partition("=")
    table, dot, key = name.strip().partition(".")
    if not sep or not dot or table not in DEFAULTS or not key:
        raise ValueError(
            f"--set {item!r} is invalid: expected TABLE.KEY=VALUE with TABLE in {sorted(DEFAULTS)}"
        )
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return table, key, value


def load_settings(config: str | Path | None, sets: Sequence[str] = ()) -> dict[str, Any]:
    """:data:`DEFAULTS`, updated by the TOML file and then by the ``--set`` items.

    Raises:
        ValueError: On an unknown table or an unknown ``run``/``policy`` key.
    """
    settings = copy.deepcopy(DEFAULTS)
    updates: list[tuple[str, str, Any]] = []
    if config is not None:
        data = tomllib.loads(Path(config).read_text())
        for table, entries in data.items():
            if table not in DEFAULTS or not isinstance(entries, dict):
                raise ValueError(
                    f"{config}: unknown table [{table}]; tables are {sorted(DEFAULTS)}"
                )
            updates += [(table, k, v) for k, v in entries.items()]
    updates += [parse_set(s) for s in sets]
    for table, key, value in updates:
        if table in ("run", "policy") and key not in DEFAULTS[table]:
            raise ValueError(f"unknown setting {table}.{key}; known: {sorted(DEFAULTS[table])}")
        settings[table][key] = value
    if settings["policy"]["activation"] not in _ACTIVATIONS:
        raise ValueError(f"policy.activation must be one of {_ACTIVATIONS}")
    if settings["run"]["vec"] not in ("ours", "supersuit"):
        raise ValueError(f"run.vec={settings['run']['vec']!r} is invalid: 'ours' or 'supersuit'")
    return settings


def build_vec_env(
    spec: EnvSpec, n_envs: int, vec: str, *, seed: int | None = None, monitor: Path | None = None
) -> Any:
    """The SB3 vectorised env for ``spec`` by route ``"ours"`` or ``"supersuit"``."""
    if vec == "supersuit":
        from training.supersuit_route import make_supersuit_vec_env

        return make_supersuit_vec_env(spec, n_envs, seed=seed, monitor_path=monitor)
    from training.vec_env import WisarVecEnv

    return WisarVecEnv(spec, n_envs, seed=seed, monitor_path=monitor)


def _callbacks(settings: dict[str, Any], out: Path, num_envs: int) -> list[Any]:
    from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback

    class StopAfterMinutes(BaseCallback):
        """Stop ``learn()`` once ``minutes`` of wall time have passed since training began."""

        def __init__(self, minutes: float) -> None:
            super().__init__()
            self.deadline = time.monotonic() + 60.0 * minutes

        def _on_step(self) -> bool:
            if time.monotonic() < self.deadline:
                return True
            print(f"wall-time budget reached at {self.num_timesteps} steps; stopping", flush=True)
            return False

    run = settings["run"]
    every = max(1, int(run["checkpoint_every"]) // num_envs)
    cbs: list[Any] = [CheckpointCallback(every, str(out / "checkpoints"), name_prefix="ppo")]
    if float(run["max_minutes"]) > 0:
        cbs.append(StopAfterMinutes(float(run["max_minutes"])))
    return cbs


def train(
    settings: dict[str, Any], out: Path, *, resume: Path | None = None, argv: Sequence[str] = ()
) -> Path:
    """Train (or resume), save ``model.zip`` and the env spec in ``out``; return the model path."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.logger import configure

    run = settings["run"]
    torch.set_num_threads(int(run["threads"]))
    spec = EnvSpec(str(run["scenario"]), dict(settings["env"]))
    if resume is not None:
        found = find_env_config(resume)
        if found is not None:
            spec = EnvSpec.load(found)
    out.mkdir(parents=True, exist_ok=True)
    seed = int(run["seed"])
    venv = build_vec_env(
        spec, int(run["n_envs"]), str(run["vec"]), seed=seed, monitor=out / "episodes.csv"
    )
    env_config = venv.get_attr("config", indices=0)[0]
    spec.save(out, env_config)
    spec.save(out / "checkpoints", env_config)
    record = {"settings": settings, "resume": str(resume) if resume else None}
    record["command"] = "wisar-train " + " ".join(argv)
    (out / "config.json").write_text(json.dumps(record, indent=1) + "\n")
    if resume is not None:
        model = PPO.load(resume, env=venv, device="cpu")
    else:
        pol = settings["policy"]
        act = torch.nn.Tanh if pol["activation"] == "tanh" else torch.nn.ReLU
        arch = list(pol["net_arch"])
        policy_kwargs = {
            "net_arch": {"pi": arch, "vf": arch},
            "activation_fn": act,
            "log_std_init": float(pol["log_std_init"]),
        }
        model = PPO(
            "MlpPolicy",
            venv,
            seed=seed,
            device="cpu",
            policy_kwargs=policy_kwargs,
            verbose=0,
            **settings["ppo"],
        )
    model.set_logger(configure(str(out), ["stdout", "csv", "tensorboard"]))
    remaining = int(run["timesteps"]) - (model.num_timesteps if resume else 0)
    t0 = time.perf_counter()
    try:
        model.learn(
            max(remaining, 0),
            callback=_callbacks(settings, out, venv.num_envs),
            progress_bar=bool(run["progress"]),
            reset_num_timesteps=resume is None,
        )
    finally:
        path = out / "model.zip"
        model.save(path)
        venv.close()
    wall = time.perf_counter() - t0
    print(f"saved {path} after {model.num_timesteps} agent-steps, {wall / 60:.1f} min", flush=True)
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
    (out / "eval_summary.md").write_text(table)
    print(table)


def main(argv: Sequence[str] | None = None) -> int:
    """CLI entry point (``wisar-train --help``)."""
    parser = argparse.ArgumentParser(
        prog="wisar-train",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--config", type=Path, default=DEFAULT_CONFIG, help="TOML settings file")
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="TABLE.KEY=VALUE",
        help="override one setting, e.g. env.w_coverage=20 or ppo.learning_rate=1e-4; repeatable",
    )
    parser.add_argument("--timesteps", type=int, help="total agent-steps (run.timesteps)")
    parser.add_argument("--seed", type=int, help="seed (run.seed)")
    parser.add_argument("--n-envs", type=int, help="env copies (run.n_envs)")
    parser.add_argument("--vec", choices=["ours", "supersuit"], help="vec-env route (run.vec)")
    parser.add_argument("--threads", type=int, help="torch threads (run.threads)")
    parser.add_argument("--max-minutes", type=float, help="stop and save after this wall time")
    parser.add_argument("--out", type=Path, default=Path("runs/ppo"), help="run folder")
    parser.add_argument("--resume", type=Path, help="checkpoint .zip to continue from")
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    parser.add_argument(
        "--eval-grid", metavar="SxD", help="after training, evaluate on S speeds x D directions"
    )
    parser.add_argument("--eval-workers", type=int, default=1, help="evaluator processes")
    args = parser.parse_args(argv)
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
    try:
        settings = load_settings(args.config, sets)
    except (ValueError, OSError, tomllib.TOMLDecodeError) as exc:
        parser.error(str(exc))
    argv_list = list(argv if argv is not None else sys.argv[1:])
    try:
        model = train(settings, args.out, resume=args.resume, argv=argv_list)
    except ValueError as exc:
        parser.error(str(exc))
    if args.eval_grid:
        spec = EnvSpec.load(args.out / "env_config.json")
        _evaluate(model, spec, args.eval_grid, args.eval_workers, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
