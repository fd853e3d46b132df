"""Train PPO with parameter sharing on ``wisar_v0`` (console script ``wisar-train``).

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

from __future__ import annotations

import argparse
import copy
import json
import shutil
import signal
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from importlib.resources import files
from pathlib import Path
from typing import Any

try:
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

from training.env_spec import EnvSpec
from wisar_env._checks import check_bool, check_choice, check_int, check_real
from wisar_env.io import atomic_write_text, check_writable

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
        "train_terrains": [],
        "val_terrains": [],
        "test_terrains": [],
        "val_episodes": 10,
        "val_every": 1_000_000,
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
        "lr_schedule": "constant",
    },
    "policy": {
        "net_arch": [128, 128],
        "activation": "tanh",
        "log_std_init": 0.0,
        "critic": "shared",
    },
}

_ACTIVATIONS = ("tanh", "relu")


def _pos(name: str, v: Any) -> float:
    return check_real(name, v, lo=0.0, lo_open=True, hi=1e6)


def _unit(name: str, v: Any) -> float:
    return check_real(name, v, lo=0.0, hi=1.0)


def _optional_pos(name: str, v: Any) -> float | None:
    return None if v is None else _pos(name, v)


#: Every accepted setting and its check (a value in range, or ValueError naming it).
_CHECKS: dict[str, dict[str, Callable[[str, Any], Any]]] = {
    "run": {
        "scenario": lambda n, v: _scenario(n, v),
        "timesteps": lambda n, v: check_int(n, v, lo=1, hi=10**12),
        "seed": lambda n, v: check_int(n, v, lo=0, hi=2**32 - 1),
        "n_envs": lambda n, v: check_int(n, v, lo=1, hi=1024),
        "vec": lambda n, v: check_choice(n, v, ("ours", "supersuit", "core")),
        "threads": lambda n, v: check_int(n, v, lo=1, hi=1024),
        "checkpoint_every": lambda n, v: check_int(n, v, lo=1, hi=10**12),
        "max_minutes": lambda n, v: check_real(n, v, lo=0.0, hi=1e7),
        "progress": check_bool,
        "train_terrains": lambda n, v: _seeds(n, v),
        "val_terrains": lambda n, v: _seeds(n, v),
        "test_terrains": lambda n, v: _seeds(n, v),
        "val_episodes": lambda n, v: check_int(n, v, lo=1, hi=500),
        "val_every": lambda n, v: check_int(n, v, lo=1, hi=10**12),
    },
    "ppo": {
        "learning_rate": _pos,
        "n_steps": lambda n, v: check_int(n, v, lo=1, hi=10**7),
        "batch_size": lambda n, v: check_int(n, v, lo=2, hi=10**8),
        "n_epochs": lambda n, v: check_int(n, v, lo=1, hi=10_000),
        "gamma": _unit,
        "gae_lambda": _unit,
        "clip_range": _pos,
        "clip_range_vf": _optional_pos,
        "normalize_advantage": check_bool,
        "ent_coef": lambda n, v: check_real(n, v, lo=-1e6, hi=1e6),
        "vf_coef": lambda n, v: check_real(n, v, lo=0.0, hi=1e6),
        "max_grad_norm": _pos,
        "target_kl": _optional_pos,
        "lr_schedule": lambda n, v: check_choice(n, v, ("constant", "linear")),
    },
    "policy": {
        "net_arch": lambda n, v: _net_arch(n, v),
        "activation": lambda n, v: check_choice(n, v, _ACTIVATIONS),
        "log_std_init": lambda n, v: check_real(n, v, lo=-20.0, hi=20.0),
        "critic": lambda n, v: check_choice(n, v, ("shared", "central")),
    },
}


def _scenario(name: str, v: Any) -> str:
    import wisar_env

    return str(check_choice(name, v, tuple(wisar_env.SCENARIOS)))


def _seeds(name: str, v: Any) -> list[int]:
    if not isinstance(v, list | tuple) or len(v) > 1024:
        raise ValueError(f"{name}={v!r} is invalid: must be a list of at most 1024 terrain seeds")
    seeds = [check_int(f"{name}[{i}]", s, lo=0, hi=2**63 - 1) for i, s in enumerate(v)]
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"{name}={seeds} is invalid: the seeds must differ")
    return seeds


def _net_arch(name: str, v: Any) -> list[int]:
    if not isinstance(v, list | tuple) or not 1 <= len(v) <= 16:
        raise ValueError(f"{name}={v!r} is invalid: must be a list of 1 to 16 layer widths")
    return [check_int(f"{name}[{i}]", w, lo=1, hi=65_536) for i, w in enumerate(v)]


def check_settings(settings: dict[str, Any]) -> dict[str, Any]:
    """Every entry checked (and normalised: ``10.0`` -> ``10`` for integers); the env overrides
    are checked by building the config.

    Raises:
        ValueError: Naming ``table.key`` and the allowed range.
    """
    from wisar_env.scenarios import make_config

    out = copy.deepcopy(settings)
    for table, checks in _CHECKS.items():
        for key, value in settings[table].items():
            if key not in checks:
                raise ValueError(f"unknown setting {table}.{key}; known: {sorted(checks)}")
            out[table][key] = checks[key](f"{table}.{key}", value)
    try:
        make_config(out["run"]["scenario"], **out["env"])
    except ValueError as exc:
        raise ValueError(f"env: {exc}") from None
    run = out["run"]
    if out["policy"]["critic"] == "central" and run["vec"] != "core":
        raise ValueError("policy.critic = 'central' needs run.vec = 'core' (the team state)")
    if run["train_terrains"] and run["vec"] != "core":
        raise ValueError("run.train_terrains needs run.vec = 'core' (copies on several terrains)")
    if run["val_terrains"]:
        protocol_of(out)  # disjoint seeds, or a ValueError naming them
    return out


def protocol_of(settings: dict[str, Any]) -> Any:
    """The run's :class:`training.protocol.Protocol` (None without validation terrains)."""
    from training.protocol import Protocol

    run = settings["run"]
    if not run["val_terrains"]:
        return None
    for name in ("train_terrains", "test_terrains"):
        if not run[name]:
            raise ValueError(f"run.val_terrains needs run.{name} too (disjoint terrain seeds)")
    return Protocol(
        train_terrains=tuple(run["train_terrains"]), val_terrains=tuple(run["val_terrains"]),
        test_terrains=tuple(run["test_terrains"]), val_episodes=int(run["val_episodes"]),
        val_every=int(run["val_every"]),
    )  # fmt: skip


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
        ValueError: On an unknown table or key, or a value out of range (named).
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
        settings[table][key] = value
    return check_settings(settings)


def build_vec_env(
    spec: EnvSpec, n_envs: int, vec: str, *, seed: int | None = None, monitor: Path | None = None,
    terrain_seeds: Sequence[int] | None = None, central_state: bool = False,
) -> Any:  # fmt: skip
    """The SB3 vectorised env for ``spec`` by route ``"ours"``, ``"supersuit"`` or ``"core"``
    (every copy stepped in one call on the batched core; ``terrain_seeds`` spreads the copies
    over those terrains)."""
    if vec == "core":
        from training.core_vec_env import CoreVecEnv

        return CoreVecEnv(spec, n_envs, seed=seed, monitor_path=monitor,
                          terrain_seeds=terrain_seeds or None,
                          central_state=central_state)  # fmt: skip
    if vec == "supersuit":
        from training.supersuit_route import make_supersuit_vec_env

        return make_supersuit_vec_env(spec, n_envs, seed=seed, monitor_path=monitor)
    from training.vec_env import WisarVecEnv

    return WisarVecEnv(spec, n_envs, seed=seed, monitor_path=monitor)


def _callbacks(
    settings: dict[str, Any], out: Path, num_envs: int, spec: EnvSpec, env_config: Any
) -> list[Any]:
    from stable_baselines3.common.callbacks import BaseCallback

    class SafeCheckpoint(BaseCallback):
        """Every ``every`` calls, ``checkpoints/ppo_<N>_steps.pt/.json`` (safe format)."""

        def __init__(self, every: int) -> None:
            super().__init__()
            self.every = every

        def _on_step(self) -> bool:
            if self.n_calls % self.every == 0:
                _save(out / "checkpoints" / f"ppo_{self.num_timesteps}_steps", self.model, spec)
            return True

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
    cbs: list[Any] = [SafeCheckpoint(every)]
    if float(run["max_minutes"]) > 0:
        cbs.append(StopAfterMinutes(float(run["max_minutes"])))
    protocol = protocol_of(settings)
    if protocol is not None:
        from training.protocol import validation_callback

        protocol.save(out)
        cbs.append(validation_callback(protocol, env_config, out,
                                       lambda stem, model: _save(stem, model, spec)))  # fmt: skip
    return cbs


def _save(stem: Path, model: Any, spec: EnvSpec) -> Path:
    from training.checkpoint import save_checkpoint

    return save_checkpoint(stem, model.policy, num_timesteps=model.num_timesteps, env_spec=spec)


class Stopped(KeyboardInterrupt):
    """SIGINT or SIGTERM during training (the model is saved before it propagates)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


@contextmanager
def _stop_on_signals() -> Iterator[None]:
    """SIGINT and SIGTERM raise :class:`Stopped` (one save path for both)."""

    def handler(signum: int, frame: Any) -> None:
        raise Stopped(signum)

    old = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)


_RUN_FILES = ("model.pt", "model.json", "model.zip", "config.json", "env_config.json",
              "progress.csv", "episodes.csv")  # fmt: skip


def prepare_out(out: Path, *, resume: bool, overwrite: bool) -> None:
    """Refuse a non-empty run folder unless resuming or overwriting (then clear our files).

    Raises:
        ValueError: If ``out`` holds files and neither flag is given.
    """
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} is a file, not a folder")
    busy = out.is_dir() and any(out.iterdir())
    if busy and not (resume or overwrite):
        raise ValueError(
            f"--out {out} is not empty: pass --resume CHECKPOINT to continue that run (its "
            "logs are appended to) or --overwrite to replace it"
        )
    if busy and overwrite and not resume:
        for name in _RUN_FILES:
            (out / name).unlink(missing_ok=True)
        for f in out.glob("events.out.tfevents.*"):
            f.unlink()
        shutil.rmtree(out / "checkpoints", ignore_errors=True)
    try:
        check_writable(out)
    except OSError as exc:
        raise ValueError(str(exc)) from None


def _logger(out: Path) -> Any:
    """SB3's stdout + CSV + TensorBoard logger; the CSV is appended to, not truncated."""
    from stable_baselines3.common.logger import CSVOutputFormat, Logger, make_output_format

    class AppendingCSV(CSVOutputFormat):
        def __init__(self, filename: Path) -> None:
            self.separator, self.quotechar = ",", '"'
            if filename.is_file() and filename.stat().st_size > 0:
                data = filename.read_bytes()
                if not data.endswith(b"\n"):  # a row torn by a kill
                    filename.write_bytes(data[: data.rfind(b"\n") + 1])
                self.file = filename.open("r+")
                header = self.file.readline().rstrip("\n")
                self.keys = header.split(",") if header else []
                self.file.seek(0, 2)
            else:
                self.file = filename.open("w+")
                self.keys = []

    formats = [make_output_format("stdout", str(out)), AppendingCSV(out / "progress.csv"),
               make_output_format("tensorboard", str(out))]  # fmt: skip
    return Logger(str(out), formats)


def train(
    settings: dict[str, Any],
    out: Path,
    *,
    resume: Path | None = None,
    argv: Sequence[str] = (),
    allow_sb3_zip: bool = False,
) -> Path:
    """Train (or resume), save ``model.pt``/``model.json`` in ``out``; return the JSON path.

    Raises:
        Stopped: After saving, if SIGINT or SIGTERM stopped the run.
    """
    import torch
    from stable_baselines3 import PPO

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
    seed = int(run["seed"])
    venv = build_vec_env(
        spec, int(run["n_envs"]), str(run["vec"]), seed=seed, monitor=out / "episodes.csv",
        terrain_seeds=run["train_terrains"],
        central_state=settings["policy"]["critic"] == "central",
    )  # fmt: skip
    env_config = venv.get_attr("config", indices=0)[0]
    spec.save(out, env_config)
    record = {"settings": settings, "resume": str(resume) if resume else None}
    record["command"] = "wisar-train " + " ".join(argv)
    atomic_write_text(out / "config.json", json.dumps(record, indent=1) + "\n")
    pol = settings["policy"]
    if ck is not None:  # the network the weights were trained with
        net = ck.description["policy"]
        arch, activation, log_std = net["net_arch"], net["activation"], net["log_std_init"]
    else:
        a = list(pol["net_arch"])
        arch, activation, log_std = {"pi": a, "vf": a}, pol["activation"], pol["log_std_init"]
    policy_kwargs = {
        "net_arch": arch,
        "activation_fn": torch.nn.Tanh if activation == "tanh" else torch.nn.ReLU,
        "log_std_init": float(log_std),
    }
    ppo = dict(settings["ppo"])
    if ppo.pop("lr_schedule", "constant") == "linear":  # decays to 0 at the last timestep
        lr0 = float(ppo["learning_rate"])
        ppo["learning_rate"] = lambda remaining: lr0 * remaining
    policy_class: Any = "MlpPolicy"
    if settings["policy"]["critic"] == "central":  # actor: own observation; critic: team state
        from training.central_critic import CentralCriticPolicy

        policy_class = CentralCriticPolicy
        policy_kwargs["obs_dim"] = int(venv.obs_dim)
    model = PPO(policy_class, venv, seed=seed, device="cpu", policy_kwargs=policy_kwargs,
                verbose=0, **ppo)  # fmt: skip
    if ck is not None:
        if ck.policy.observation_space.shape != model.observation_space.shape:
            venv.close()
            raise ValueError(
                f"--resume {resume}: its observation shape {ck.policy.observation_space.shape} "
                f"differs from the env's {model.observation_space.shape}"
            )
        model.policy.load_state_dict(ck.policy.state_dict())
        if ck.optimizer_state is not None:
            model.policy.optimizer.load_state_dict(ck.optimizer_state)
        model.num_timesteps = ck.num_timesteps
    model.set_logger(_logger(out))
    remaining = int(run["timesteps"]) - model.num_timesteps
    t0 = time.perf_counter()
    path = out / "model.json"
    try:
        with _stop_on_signals():
            model.learn(
                max(remaining, 0),
                callback=_callbacks(settings, out, venv.num_envs, spec, env_config),
                progress_bar=bool(run["progress"]),
                reset_num_timesteps=ck is None,
            )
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
    parser.add_argument(
        "--vec", choices=["ours", "supersuit", "core"], help="vec-env route (run.vec)"
    )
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
