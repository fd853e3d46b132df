"""The settings of a ``wisar-train`` run: defaults, the TOML file, ``--set`` items, checks.

Five tables: ``[run]``, ``[env]`` (``wisar_env`` config overrides by field name), ``[ppo]``,
``[policy]`` and ``[imitation]`` (:mod:`training.imitation`'s rounds, which ``wisar-train``
ignores); :data:`DEFAULTS` holds the built-in values, :func:`load_settings` updates them from
a TOML file and ``--set table.key=value`` items, :func:`check_settings` checks every entry.
Used by :mod:`training.ppo`, which re-exports these names.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Sequence
from importlib.resources import files
from pathlib import Path
from typing import Any

try:
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

from wisar_env._checks import check_bool, check_choice, check_int, check_real

__all__ = [
    "DEFAULTS",
    "DEFAULT_CONFIG",
    "LEARNERS",
    "VEC_ROUTES",
    "add_settings_arguments",
    "check_settings",
    "check_vec",
    "load_settings",
    "parse_set",
    "protocol_of",
    "train_terrain_overrides",
]

#: The shipped settings file (package data, so it is found from a wheel install too).
DEFAULT_CONFIG = Path(str(files("training") / "configs" / "default.toml"))

#: Built-in settings (the config file and ``--set`` override them).
DEFAULTS: dict[str, dict[str, Any]] = {
    "run": {
        "scenario": "paper_example",
        "timesteps": 1_000_000,
        "seed": 0,
        "n_envs": 1,
        "vec": "core",
        "threads": 1,
        "checkpoint_every": 500_000,
        "max_minutes": 0.0,
        "progress": True,
        "train_terrains": [],
        "val_terrains": [],
        "test_terrains": [],
        "val_episodes": 10,
        "val_every": 1_000_000,
        "train_pool": 0,
        "train_pool_first": 10_000,
        "train_roughness": [],
        "team_sizes": [],
        "actor_warmup": 0,
        "learner": "sb3",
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
        "lstm_hidden_size": 0,
        "gru_hidden_size": 0,
        "residual": False,
        "init": "",
        "anchor": 0.0,
        "critic_lr_scale": 1.0,
    },
    # python -m training.imitation (DAgger on basic motion); wisar-train ignores this table
    "imitation": {
        "rounds": 8,
        "steps_per_round": 128,
        "beta": 0.5,
        "epochs": 4,
        "batch_size": 4096,
        "learning_rate": 1e-3,
        "max_samples": 1_000_000,
    },
}

_ACTIVATIONS = ("tanh", "relu")

#: The SB3 routes of ``run.vec`` (:func:`training.ppo.build_vec_env`): the batched core
#: (:class:`training.core_vec_env.CoreVecEnv`) or one ``WisarEnv`` per copy through SuperSuit
#: (:mod:`training.supersuit_route`).
VEC_ROUTES = ("core", "supersuit")

#: The learners of ``run.learner``: SB3's PPO / sb3-contrib's RecurrentPPO, or our own loop in
#: torch (:mod:`training.torch_ppo`, feed-forward or with ``policy.gru_hidden_size``).
LEARNERS = ("sb3", "torch")

#: ``[ppo]`` entries that only SB3's learner reads, and the value that means "off" for ours.
SB3_ONLY_PPO = {"clip_range_vf": None, "normalize_advantage": True, "target_kl": None}


def _pos(name: str, v: Any) -> float:
    return check_real(name, v, lo=0.0, lo_open=True, hi=1e6)


def _unit(name: str, v: Any) -> float:
    return check_real(name, v, lo=0.0, hi=1.0)


def _optional_pos(name: str, v: Any) -> float | None:
    return None if v is None else _pos(name, v)


def check_vec(name: str, v: Any) -> str:
    """One of :data:`VEC_ROUTES`, or a ValueError naming ``name`` and them (and, for the
    removed ``"ours"``, what replaced it)."""
    if v == "ours":
        raise ValueError(
            f"{name}='ours' is invalid: must be one of {VEC_ROUTES}. The 'ours' route (one "
            "WisarEnv per copy, stepped one by one) was removed: 'core' has its layout and "
            "infos on the batched core; 'supersuit' steps one WisarEnv per copy "
            "(docs/training.md)"
        )
    return str(check_choice(name, v, VEC_ROUTES))


#: Every accepted setting and its check (a value in range, or ValueError naming it).
_CHECKS: dict[str, dict[str, Callable[[str, Any], Any]]] = {
    "run": {
        "scenario": lambda n, v: _scenario(n, v),
        "timesteps": lambda n, v: check_int(n, v, lo=1, hi=10**12),
        "seed": lambda n, v: check_int(n, v, lo=0, hi=2**32 - 1),
        "n_envs": lambda n, v: check_int(n, v, lo=1, hi=1024),
        "vec": check_vec,
        "threads": lambda n, v: check_int(n, v, lo=1, hi=1024),
        "checkpoint_every": lambda n, v: check_int(n, v, lo=1, hi=10**12),
        "max_minutes": lambda n, v: check_real(n, v, lo=0.0, hi=1e7),
        "progress": check_bool,
        "train_terrains": lambda n, v: _seeds(n, v),
        "val_terrains": lambda n, v: _seeds(n, v),
        "test_terrains": lambda n, v: _seeds(n, v),
        "val_episodes": lambda n, v: check_int(n, v, lo=1, hi=500),
        "val_every": lambda n, v: check_int(n, v, lo=1, hi=10**12),
        "train_pool": lambda n, v: check_int(n, v, lo=0, hi=100_000),
        "train_pool_first": lambda n, v: check_int(n, v, lo=0, hi=2**62),
        "train_roughness": lambda n, v: _reals(n, v, lo=1.0, hi=4.0),
        "team_sizes": lambda n, v: _sizes(n, v),
        "actor_warmup": lambda n, v: check_int(n, v, lo=0, hi=10**12),
        "learner": lambda n, v: check_choice(n, v, LEARNERS),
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
        "lstm_hidden_size": lambda n, v: check_int(n, v, lo=0, hi=4096),
        "gru_hidden_size": lambda n, v: check_int(n, v, lo=0, hi=4096),
        "residual": check_bool,
        "init": lambda n, v: _path(n, v),
        "anchor": lambda n, v: check_real(n, v, lo=0.0, hi=1.0),
        "critic_lr_scale": lambda n, v: check_real(n, v, lo=1e-3, hi=1e3),
    },
    "imitation": {
        "rounds": lambda n, v: check_int(n, v, lo=1, hi=1000),
        "steps_per_round": lambda n, v: check_int(n, v, lo=1, hi=100_000),
        "beta": _unit,
        "epochs": lambda n, v: check_int(n, v, lo=1, hi=1000),
        "batch_size": lambda n, v: check_int(n, v, lo=1, hi=10**6),
        "learning_rate": _pos,
        "max_samples": lambda n, v: check_int(n, v, lo=1, hi=20_000_000),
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


def _reals(name: str, v: Any, *, lo: float, hi: float) -> list[float]:
    if not isinstance(v, list | tuple) or len(v) > 64:
        raise ValueError(f"{name}={v!r} is invalid: must be a list of at most 64 numbers")
    return [check_real(f"{name}[{i}]", x, lo=lo, hi=hi) for i, x in enumerate(v)]


def _sizes(name: str, v: Any) -> list[int]:
    if not isinstance(v, list | tuple) or len(v) > 16:
        raise ValueError(f"{name}={v!r} is invalid: must be a list of at most 16 team sizes")
    sizes = [check_int(f"{name}[{i}]", n, lo=1, hi=1000) for i, n in enumerate(v)]
    if len(set(sizes)) != len(sizes):
        raise ValueError(f"{name}={sizes} is invalid: the team sizes must differ")
    return sizes


def _path(name: str, v: Any) -> str:
    if not isinstance(v, str) or len(v) > 4096:
        raise ValueError(f"{name}={v!r} is invalid: must be a checkpoint path (a string) or ''")
    return v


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
    if out["policy"]["lstm_hidden_size"] and out["policy"]["critic"] == "central":
        raise ValueError(
            "policy.lstm_hidden_size > 0 (a recurrent policy) needs policy.critic = 'shared'"
        )
    if out["policy"]["critic"] == "central" and run["vec"] != "core":
        raise ValueError("policy.critic = 'central' needs run.vec = 'core' (the team state)")
    if out["policy"]["residual"] and run["vec"] != "core":
        raise ValueError("policy.residual = true needs run.vec = 'core' (the batched teacher)")
    if out["policy"]["residual"] and out["policy"]["lstm_hidden_size"]:
        raise ValueError("policy.residual = true needs policy.lstm_hidden_size = 0")
    _check_learner(out)
    for key in ("train_terrains", "train_pool", "team_sizes"):
        if run[key] and run["vec"] != "core":
            raise ValueError(f"run.{key} needs run.vec = 'core' (the batched copies)")
    if run["train_terrains"] and run["train_pool"]:
        raise ValueError("run.train_terrains and run.train_pool are invalid together: give one")
    if run["train_roughness"] and not run["train_pool"]:
        raise ValueError("run.train_roughness needs run.train_pool (the pool's roughness mix)")
    if run["train_pool"]:
        try:  # the pool's memory and seeds, as the env checks them
            make_config(out["run"]["scenario"], **{**out["env"], **_pool(run)})
        except ValueError as exc:
            raise ValueError(f"run.train_pool: {exc}") from None
    if run["val_terrains"]:
        protocol_of(out)  # disjoint seeds, or a ValueError naming them
    return out


def _check_learner(settings: dict[str, Any]) -> None:
    """The networks and ``[ppo]`` entries each ``run.learner`` trains.

    Raises:
        ValueError: Naming the setting that the learner cannot train.
    """
    pol, learner = settings["policy"], settings["run"]["learner"]
    if learner == "sb3":
        if pol["gru_hidden_size"]:
            raise ValueError("policy.gru_hidden_size > 0 (a GRU policy) needs run.learner = "
                             "'torch' (SB3 has no GRU policy; its recurrent one is "
                             "policy.lstm_hidden_size)")  # fmt: skip
        return
    for key in ("lstm_hidden_size", "critic"):
        if pol[key] != DEFAULTS["policy"][key]:
            raise ValueError(f"policy.{key} = {pol[key]!r} needs run.learner = 'sb3' (the "
                             "torch learner trains a feed-forward or a GRU policy with a "
                             "shared critic)")  # fmt: skip
    for key, off in SB3_ONLY_PPO.items():
        if settings["ppo"].get(key, off) != off:
            raise ValueError(f"ppo.{key} needs run.learner = 'sb3' (the torch learner does not "
                             f"read it; leave it at {off!r})")  # fmt: skip


def _pool(run: dict[str, Any]) -> dict[str, Any]:
    """``run.train_pool``'s env fields."""
    return {"terrain_pool": int(run["train_pool"]), "terrain_seed": int(run["train_pool_first"]),
            "pool_roughness": tuple(run["train_roughness"])}  # fmt: skip


def train_terrain_overrides(settings: dict[str, Any]) -> dict[str, Any]:
    """The training env's terrain fields: ``run.train_pool``'s pool, ``run.train_terrains``'
    stack, or none (the scenario's terrain)."""
    run = settings["run"]
    if run["train_pool"]:
        return _pool(run)
    return {"terrain_seeds": tuple(run["train_terrains"])} if run["train_terrains"] else {}


def protocol_of(settings: dict[str, Any]) -> Any:
    """The run's :class:`training.protocol.Protocol` (None without validation terrains)."""
    from training.protocol import Protocol

    run = settings["run"]
    if not run["val_terrains"]:
        return None
    if not (run["train_terrains"] or run["train_pool"]):
        raise ValueError(
            "run.val_terrains needs run.train_terrains or run.train_pool too (disjoint "
            "terrain seeds)"
        )
    if not run["test_terrains"]:
        raise ValueError("run.val_terrains needs run.test_terrains too (disjoint terrain seeds)")
    train = tuple(run["train_terrains"]) or (int(run["train_pool_first"]),)
    return Protocol(
        train_terrains=train, val_terrains=tuple(run["val_terrains"]),
        test_terrains=tuple(run["test_terrains"]), val_episodes=int(run["val_episodes"]),
        val_every=int(run["val_every"]), train_pool=int(run["train_pool"]),
        train_pool_first=int(run["train_pool_first"]),
        train_roughness=tuple(run["train_roughness"]), val_robots=tuple(run["team_sizes"]),
    )  # fmt: skip


def add_settings_arguments(parser: Any, example: str) -> None:
    """``--config FILE`` and the repeatable ``--set TABLE.KEY=VALUE`` (``example``: one such
    item for the help) on an ``argparse`` parser: the settings of every training command."""
    parser.add_argument("--config", type=Path, default=DEFAULT_CONFIG, help="TOML settings file")
    parser.add_argument("--set", action="append", default=[], metavar="TABLE.KEY=VALUE",
                        help=f"override one setting, e.g. {example}; repeatable")  # fmt: skip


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
