"""An honest protocol for learned teams: train, select and test on disjoint terrains.

A run trains on the procedural terrains ``train_terrains``: either copy ``i`` of the batched env
on ``train_terrains[i % G]`` all run long (the scenario's ``terrain_seeds``), or, with
``train_pool = K``, every episode draws its terrain from the ``K`` seeds ``train_pool_first`` ..
``train_pool_first + K - 1`` (the scenario's ``terrain_pool``; ``train_roughness`` mixes the
pool's roughness settings). It is validated every ``val_every`` agent-steps on ``val_terrains``
(deterministic actions, the same episodes every time, at every team size of ``val_robots``),
keeps the validation-best policy as ``best/model.pt`` + ``best/model.json`` (most episodes found,
then shortest median time to find), and is tested on ``test_terrains``, which neither training
nor selection saw. The episodes of a terrain are a stratified slice of the paper's 10 x 50 grid
of speeds and directions (:func:`baselines.evaluation.episodes.stratified_slice`) with seeds offset
per terrain; the test takes the whole 500-episode grid spread over the test terrains (episode ``i``
on terrain ``i mod T``), so every terrain meets every speed.

The protocol, the seeds and the selection rule are saved with the run (``protocol.json``)
and every validation is appended to ``validation.jsonl`` (the learning curve of the selection).
"""

from __future__ import annotations

import functools
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from baselines.evaluation.episodes import (
    EpisodeResult,
    EpisodeSpec,
    episode_grid,
    grid_on_terrains,
    stratified_slice,
)
from baselines.evaluation.io import JsonLines, atomic_write_text
from wisar_env._checks import check_int
from wisar_env.config import EnvConfig

__all__ = [
    "SELECTION_RULE",
    "Protocol",
    "ValidationScore",
    "grid_on_terrains",
    "main",
    "on_terrain",
    "run_episodes",
    "score",
    "terrain_specs",
    "validation_baselines",
    "validation_callback",
    "validation_set",
]

SELECTION_RULE = (
    "the validation check with the most episodes found over every validation team size "
    "(deterministic actions, the same episodes at every check); ties go to the shorter median "
    "time to find, then the earlier check"
)


@dataclass(frozen=True, slots=True)
class Protocol:
    """Disjoint terrain seeds for training, selection and test.

    Attributes:
        train_terrains: Terrains of the training env copies.
        val_terrains: Terrains of the validation episodes (checkpoint selection).
        test_terrains: Terrains of the final test (the 500-episode grid spread over them).
        val_episodes: Validation episodes per validation terrain (and team size).
        val_every: Agent-steps between validations.
        train_pool: ``K`` > 0: every training episode draws its terrain from ``K`` seeds from
            ``train_pool_first`` (then ``train_terrains`` is that range); 0: the copies stay on
            ``train_terrains``.
        train_pool_first: The first seed of the pool.
        train_roughness: The pool's roughness settings (``pool_roughness``); empty: the
            scenario's roughness.
        val_robots: Team sizes of every validation check; empty: the training env's.
    """

    train_terrains: tuple[int, ...] = tuple(range(100, 108))
    val_terrains: tuple[int, ...] = (200, 201, 202, 203)
    test_terrains: tuple[int, ...] = tuple(range(300, 310))
    val_episodes: int = 10
    val_every: int = 1_000_000
    train_pool: int = 0
    train_pool_first: int = 10_000
    train_roughness: tuple[float, ...] = ()
    val_robots: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        pool = check_int("train_pool", self.train_pool, lo=0, hi=100_000)
        first = check_int("train_pool_first", self.train_pool_first, lo=0, hi=2**62)
        object.__setattr__(self, "train_pool", pool)
        object.__setattr__(self, "train_pool_first", first)
        if pool:
            object.__setattr__(self, "train_terrains", tuple(range(first, first + pool)))
        object.__setattr__(self, "train_roughness", tuple(map(float, self.train_roughness)))
        if self.train_roughness and not pool:
            raise ValueError("train_roughness is invalid without train_pool (the pool's mix)")
        robots = tuple(check_int(f"val_robots[{i}]", n, lo=1, hi=1000)
                       for i, n in enumerate(self.val_robots))  # fmt: skip
        if len(set(robots)) != len(robots):
            raise ValueError(f"val_robots={list(robots)} is invalid: give distinct team sizes")
        object.__setattr__(self, "val_robots", robots)
        for name in ("train_terrains", "val_terrains", "test_terrains"):
            seeds = tuple(check_int(f"{name}[{i}]", s, lo=0, hi=2**63 - 1)
                          for i, s in enumerate(getattr(self, name)))  # fmt: skip
            if not seeds or len(set(seeds)) != len(seeds):
                raise ValueError(f"{name}={list(seeds)} is invalid: give distinct seeds")
            object.__setattr__(self, name, seeds)
        sets = [set(self.train_terrains), set(self.val_terrains), set(self.test_terrains)]
        if sets[0] & sets[1] or sets[0] & sets[2] or sets[1] & sets[2]:
            raise ValueError("train, validation and test terrains must be disjoint")
        object.__setattr__(self, "val_episodes",
                           check_int("val_episodes", self.val_episodes, lo=1, hi=500))  # fmt: skip
        object.__setattr__(self, "val_every",
                           check_int("val_every", self.val_every, lo=1, hi=10**12))  # fmt: skip

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready, with the selection rule."""
        out = {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}
        out["selection_rule"] = SELECTION_RULE
        return out

    def save(self, out: Path) -> Path:
        """Write ``protocol.json`` (atomically) into the run folder."""
        path = out / "protocol.json"
        atomic_write_text(path, json.dumps(self.as_dict(), indent=1) + "\n")
        return path

    @classmethod
    def load(cls, path: Path) -> Protocol:
        """A run's ``protocol.json`` (the fields checked again).

        Raises:
            ValueError: On an unknown field or an invalid value (named).
        """
        data = json.loads(path.read_text())
        data.pop("selection_rule", None)
        names = {f.name for f in fields(cls)}
        if not isinstance(data, dict) or set(data) - names:
            raise ValueError(f"{path}: unknown protocol fields {sorted(set(data) - names)}")
        values: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v
                                  for k, v in data.items()}  # fmt: skip
        return cls(**values)


def terrain_specs(config: EnvConfig, episodes: int, offset: int) -> list[EpisodeSpec]:
    """``episodes`` episodes of the 10 x 50 grid spread over speeds and directions, seeded
    ``offset + grid index`` (so two terrains never share a seed)."""
    grid = episode_grid(config.target.person_speed_pdf, 10, 50, seed=offset)
    return stratified_slice(grid, 10, 50, episodes)


def on_terrain(config: EnvConfig, seed: int) -> EnvConfig:
    """``config`` on the one procedural terrain ``seed`` (a training env's stack or pool
    dropped, with the pool's roughness mix)."""
    return config.replace(terrain_seed=int(seed), terrain_seeds=(), terrain_pool=0,
                          pool_roughness=())  # fmt: skip


def run_episodes(
    config: EnvConfig, make_policy: Callable[[], Any], by_terrain: dict[int, list[EpisodeSpec]]
) -> list[EpisodeResult]:
    """Every terrain's episodes as one batch on the core
    (:func:`baselines.evaluation.batch.run_batch`),
    each on its own terrain alone (:func:`on_terrain`)."""
    from baselines.evaluation.batch import run_batch

    results: list[EpisodeResult] = []
    for terrain, specs in by_terrain.items():
        results += run_batch(on_terrain(config, terrain), make_policy, specs)
    return results


@dataclass(frozen=True, slots=True)
class ValidationScore:
    """One validation check: success over the episodes and the median time to find."""

    agent_steps: int
    episodes: int
    found: int
    median_time_to_find_s: float | None

    @property
    def success_rate(self) -> float:
        return self.found / self.episodes

    @classmethod
    def of(cls, record: dict[str, Any]) -> ValidationScore:
        """The score of one line of ``validation.jsonl``."""
        return cls(int(record["agent_steps"]), int(record["episodes"]), int(record["found"]),
                   record["median_time_to_find_s"])  # fmt: skip

    def better_than(self, other: ValidationScore | None) -> bool:
        """The selection rule (:data:`SELECTION_RULE`)."""
        if other is None:
            return True
        if self.found != other.found:
            return self.found > other.found
        a = math.inf if self.median_time_to_find_s is None else self.median_time_to_find_s
        b = math.inf if other.median_time_to_find_s is None else other.median_time_to_find_s
        return a < b


def score(results: Sequence[EpisodeResult], agent_steps: int) -> ValidationScore:
    """The validation score of a set of episodes."""
    times = [r.time_to_find_s for r in results if r.time_to_find_s is not None]
    return ValidationScore(
        agent_steps=int(agent_steps), episodes=len(results), found=sum(r.found for r in results),
        median_time_to_find_s=float(np.median(times)) if times else None,
    )  # fmt: skip


def validation_set(
    protocol: Protocol, config: EnvConfig
) -> tuple[dict[int, EnvConfig], dict[int, list[EpisodeSpec]]]:
    """The validation episodes: a config per team size (``val_robots``, else the training
    env's) and per validation terrain its ``val_episodes`` episodes (seeds offset
    ``1,000,000 (k + 1)`` on the ``k``-th terrain), the same at every check."""
    specs = {
        t: terrain_specs(config, protocol.val_episodes, offset=1_000_000 * (k + 1))
        for k, t in enumerate(protocol.val_terrains)
    }
    sizes = protocol.val_robots or (config.robots.n_robots,)
    return {n: config.replace(n_robots=n) for n in sizes}, specs


def validation_baselines(
    protocol: Protocol, config: EnvConfig, policies: Sequence[str]
) -> dict[str, dict[str, int]]:
    """Each scripted policy's finds on the validation episodes (all sizes together): the
    reference lines of the learning curve (``baselines_validation.json``)."""
    from baselines import make_policy

    configs, specs = validation_set(protocol, config)
    out: dict[str, dict[str, int]] = {}
    for name in policies:
        factory = functools.partial(make_policy, name)
        results = [r for c in configs.values() for r in run_episodes(c, factory, specs)]
        out[name] = {"found": sum(r.found for r in results), "episodes": len(results)}
    return out


def _kept_check(path: Path) -> ValidationScore | None:
    """The best check already in a run's ``validation.jsonl`` (None: no file or none kept)."""
    if not path.is_file():
        return None
    from baselines.evaluation.io import read_json_lines

    kept = [c for c in read_json_lines(path) if c.get("best")]
    if not kept:
        return None
    return ValidationScore.of(kept[-1])


def validation_callback(
    protocol: Protocol, config: EnvConfig, out: Path, save: Callable[[Path, Any], Path]
) -> Any:
    """An SB3 callback that validates every ``val_every`` agent-steps and keeps the best.

    Args:
        protocol: The seeds.
        config: The training env's config (its ``terrain_seed`` is replaced per terrain).
        out: The run folder (``validation.jsonl``, ``best/``).
        save: ``save(stem, model)`` writes a safe checkpoint.
    """
    from stable_baselines3.common.callbacks import BaseCallback

    from training.policy import PPOPolicy

    configs, specs = validation_set(protocol, config)

    class Validate(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.best = _kept_check(out / "validation.jsonl")  # a resumed run's best so far
            self.next_at = protocol.val_every
            self.log = JsonLines(out / "validation.jsonl")

        def _on_training_start(self) -> None:
            self.next_at = self.num_timesteps + protocol.val_every

        def _on_step(self) -> bool:
            if self.num_timesteps >= self.next_at:
                self.check()
                self.next_at = self.num_timesteps + protocol.val_every
            return True

        def _on_training_end(self) -> None:
            self.check()
            self.log.close()

        def check(self) -> None:
            policy = PPOPolicy(self.model.policy, name="ppo")
            by_size = {n: run_episodes(c, lambda: policy, specs) for n, c in configs.items()}
            s = score([r for rs in by_size.values() for r in rs], self.num_timesteps)
            best = s.better_than(self.best)
            if best:
                self.best = s
                save(out / "best" / "model", self.model)
            found = {str(n): sum(r.found for r in rs) for n, rs in by_size.items()}
            self.log.write({**asdict(s), "success_rate": s.success_rate, "best": best,
                            "found_by_robots": found})  # fmt: skip
            self.logger.record("validation/success_rate", s.success_rate)
            if s.median_time_to_find_s is not None:
                self.logger.record("validation/median_time_to_find_s", s.median_time_to_find_s)

    return Validate()


# ----------------------------------------------------------------------------- the test stage
def _test_task(
    task: tuple[str, str, dict[str, Any], int, list[EpisodeSpec]],
) -> list[dict[str, Any]]:
    """One (policy, team, terrain) group of the test, played as one batch."""
    from baselines import make_policy
    from wisar_env.scenarios import make_config

    policy_spec, scenario, overrides, terrain, specs = task
    config = make_config(scenario, **overrides)
    if policy_spec.startswith("ppo:"):  # one network for the batch
        loaded = make_policy(policy_spec)
        factory: Callable[[], Any] = lambda: loaded  # noqa: E731
    else:
        factory = lambda: make_policy(policy_spec)  # noqa: E731
    results = run_episodes(config, factory, {terrain: specs})
    n = config.robots.n_robots
    return [{**asdict(r), "policy": policy_spec, "robots": n, "terrain": terrain} for r in results]


def _write_validation_baselines(
    run: Path, out: Path, config: EnvConfig, policies: Sequence[str]
) -> int:
    """``--validation-baselines``: write ``out/baselines_validation.json``."""
    protocol = Protocol.load(run / "protocol.json")
    counts = validation_baselines(protocol, config, policies)
    sizes = list(protocol.val_robots) or [config.robots.n_robots]
    record = {
        "what": f"the scripted baselines on the run's validation episodes ({run}/protocol.json: "
        f"terrains {list(protocol.val_terrains)}, {protocol.val_episodes} episodes each, team "
        f"sizes {sizes}, as the checks of validation.jsonl); drawn by python -m "
        "training.plot_curve ... --ref-file",
        "env": "env_config.json of the run",
        "policies": counts,
    }
    atomic_write_text(out / "baselines_validation.json", json.dumps(record, indent=1) + "\n")
    for name, c in counts.items():
        print(f"{name}: {c['found']} of {c['episodes']} validation episodes found")
    return 0


def _parser() -> Any:
    """``python -m training.protocol``'s arguments."""
    import argparse

    parser = argparse.ArgumentParser(
        prog="python -m training.protocol",
        description="Test a protocol run's validation-best policy on its test terrains (the "
        "500-episode grid spread over them) beside scripted policies, at several team sizes; "
        "streams every episode to OUT/test_episodes.jsonl and writes OUT/test_summary.md.",
    )
    parser.add_argument("run", type=Path, help="run folder (protocol.json, best/, env_config.json)")
    parser.add_argument("--robots", type=int, nargs="+", default=[19], help="team sizes")
    parser.add_argument("--policies", nargs="+",
                        default=["basic_motion", "nonprobabilistic", "random"],
                        help="scripted policies beside the learned one")  # fmt: skip
    parser.add_argument("--checkpoint", default="best", help="checkpoint in the run folder")
    parser.add_argument(
        "--episodes",
        type=int,
        default=500,
        help="episodes per policy and team (a stratified slice of the grid)",
    )
    parser.add_argument("--workers", type=int, default=1, help="processes (one group each)")
    parser.add_argument("--out", type=Path, help="output folder (default: the run folder)")
    parser.add_argument("--resume", action="store_true", help="keep the groups already done")
    parser.add_argument("--validation-baselines", action="store_true",
                        help="instead of the test: the scripted --policies on the run's "
                        "validation episodes, written to OUT/baselines_validation.json (the "
                        "learning curve's reference lines)")  # fmt: skip
    parser.add_argument("--overwrite", action="store_true",
                        help="replace an earlier test's episodes in the output folder")  # fmt: skip
    return parser


def _earlier(path: Path, resume: bool, overwrite: bool) -> list[dict[str, Any]]:
    """The records of an earlier test in ``path`` to keep (``--resume``), or none (the file
    removed with ``--overwrite``).

    Raises:
        ValueError: If the file exists and neither flag is given.
    """
    from baselines.evaluation.io import read_json_lines

    if resume and path.exists():
        return list(read_json_lines(path))
    if path.exists():
        if not overwrite:
            raise ValueError(f"{path} exists: pass --resume to keep its groups or --overwrite")
        path.unlink()
    return []


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m training.protocol``: the test stage of a protocol run."""
    import sys
    from concurrent.futures import ProcessPoolExecutor

    from baselines.evaluation.io import check_writable
    from baselines.evaluation.report import summarise_teams, teams_markdown
    from training.env_spec import EnvSpec

    parser = _parser()
    args = parser.parse_args(argv)
    out = args.out or args.run
    try:
        proto = json.loads((args.run / "protocol.json").read_text())
        spec = EnvSpec.load(args.run / "env_config.json")
        check_writable(out)
        for n in args.robots:
            check_int("--robots", n, lo=1, hi=1000)
        check_int("--workers", args.workers, lo=1, hi=256)
        check_int("--episodes", args.episodes, lo=1, hi=500)
    except (OSError, ValueError) as exc:
        parser.error(str(exc))
    base = on_terrain(spec.make().unwrapped.config, int(proto["test_terrains"][0]))
    if args.validation_baselines:
        return _write_validation_baselines(args.run, out, base, args.policies)
    by_terrain = grid_on_terrains(base, [int(t) for t in proto["test_terrains"]], args.episodes)
    learned = f"ppo:{args.run / args.checkpoint}"
    path = out / "test_episodes.jsonl"
    try:
        records = _earlier(path, args.resume, args.overwrite)
    except ValueError as exc:
        parser.error(str(exc))
    done = {(r["policy"], r["robots"], r["terrain"]) for r in records}
    tasks = [
        (p, spec.scenario, {**spec.overrides, "n_robots": n}, t, by_terrain[t])
        for n in args.robots for p in [learned, *args.policies] for t in by_terrain
        if (p, n, t) not in done
    ]  # fmt: skip
    with JsonLines(path) as sink, ProcessPoolExecutor(args.workers) as pool:
        for i, group in enumerate(pool.map(_test_task, tasks), 1):
            for r in group:
                sink.write(r)
            records += group
            print(f"[{i}/{len(tasks)}] {group[0]['policy']} robots={group[0]['robots']} "
                  f"terrain={group[0]['terrain']}", file=sys.stderr, flush=True)  # fmt: skip
    limit = float(base.episode.time_limit_s)
    table = teams_markdown(summarise_teams(records, limit), limit)
    atomic_write_text(out / "test_summary.md", table)
    print(table)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
