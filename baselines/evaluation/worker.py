"""The worker side of an evaluation: how one process plays its tasks, its env, policy and core
parameters cached across them (the local pool's processes and Ray's alike).

:func:`run_task` plays one :class:`~baselines.evaluation.tasks.Task` in its own env;
:func:`play_chunk` a
chunk of tasks, as one batch on the batched core where they share policy and env
(:func:`batchable`), else one by one.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from baselines import POLICIES, make_policy, policy_source
from baselines.evaluation.episodes import EpisodeResult, run_episode
from baselines.evaluation.tasks import RunEnv, Task

__all__ = ["batchable", "core_params", "play_chunk", "run_task"]


@dataclass
class _Cache:
    """What a worker process keeps between tasks."""

    run_env: RunEnv | None = None
    env: Any = None
    policy_spec: str | None = None
    policy: Any = None
    allow_sb3_zip: bool = False
    params: dict[RunEnv, Any] = field(default_factory=dict)


_CACHE = _Cache()


def run_task(task: Task) -> EpisodeResult:
    """Play one task in this process's env for its :class:`RunEnv` (built on first use)."""
    if _CACHE.run_env != task.env:
        _CACHE.env = task.env.parallel_env()
        _CACHE.run_env = task.env
    if _CACHE.policy_spec != task.policy:
        _CACHE.policy = make_policy(task.policy, allow_sb3_zip=_CACHE.allow_sb3_zip)
        _CACHE.policy_spec = task.policy
    return run_episode(_CACHE.env, _CACHE.policy, task.episode)[0]


def play_chunk(
    chunk: list[Task], allow_sb3_zip: bool = False, batch: bool = False, loaded: bool = True
) -> list[EpisodeResult]:
    """The results of ``chunk``: with ``batch``, one batch on the core if :func:`batchable`
    (``loaded``: policies loaded from a path too), else each task in its own env."""
    _CACHE.allow_sb3_zip = allow_sb3_zip
    if batch and batchable(chunk, loaded):
        from baselines.evaluation.batch import run_batch

        first = chunk[0]
        params = core_params(first.env)
        if first.policy in POLICIES:
            factory = POLICIES[first.policy]
        else:  # a loaded policy (a checkpoint): loaded once, shared by the batch
            one = make_policy(first.policy, allow_sb3_zip=allow_sb3_zip)
            factory = lambda: one  # noqa: E731
        return run_batch(params.config, factory, [t.episode for t in chunk], params=params)
    return [run_task(t) for t in chunk]


def batchable(chunk: list[Task], loaded: bool = True) -> bool:
    """All of one scripted policy (``loaded``: or one policy loaded from a path) on one env
    (one batch on the core)."""
    first = chunk[0]
    known = first.policy in POLICIES or (loaded and policy_source(first.policy) is not None)
    return known and all(t.policy == first.policy and t.env == first.env for t in chunk)


def core_params(env: RunEnv) -> Any:
    """The batched core's parameters of ``env``, built once per process (the terrain and model
    cost ~20 ms; every batch of a run reuses them).

    Raises:
        ValueError: If the core cannot run the scenario (a terrain drawn per episode).
    """
    from baselines.evaluation.batch import scoring_config
    from wisar_env.core import make_params

    cache = _CACHE.params
    if env not in cache:
        if len(cache) >= 8:  # a few scenarios / ray counts per run
            cache.clear()
        cache[env] = make_params(scoring_config(env.config()))
    return cache[env]
