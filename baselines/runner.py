"""Running an evaluation: the episodes of a grid spread over worker processes (or played
in batches on the batched core), each finished episode streamed to the caller at once, and a
dead worker reported with the episodes it had finished kept (:class:`WorkerDied`)."""

from __future__ import annotations

import json
import sys
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

import wisar_env
from baselines import POLICIES, make_policy
from baselines.episodes import (
    EpisodeResult,
    EpisodeSpec,
    episode_grid,
    run_episode,
    stratified_slice,
)

__all__ = ["AUTO_BATCH", "Task", "WorkerDied", "evaluate", "progress_bar", "run_task", "task_key"]

_WORKER: dict[str, Any] = {}

#: Episodes of a scripted policy stepped together by default (``evaluate(batch=None)``): a
#: batch of 16 plays ~3x faster than one env per episode, the gain levels off beyond.
AUTO_BATCH = 16


Task = tuple[str, str, dict[str, Any], EpisodeSpec]


def run_task(task: Task) -> EpisodeResult:
    policy_spec, scenario, overrides, spec = task
    key = (scenario, json.dumps(overrides, sort_keys=True))
    if _WORKER.get("key") != key:
        _WORKER["env"] = wisar_env.parallel_env(scenario=scenario, **overrides)
        _WORKER["key"] = key
    if _WORKER.get("policy_spec") != policy_spec:
        allow = bool(_WORKER.get("allow_sb3_zip", False))
        _WORKER["policy"] = make_policy(policy_spec, allow_sb3_zip=allow)
        _WORKER["policy_spec"] = policy_spec
    return run_episode(_WORKER["env"], _WORKER["policy"], spec)[0]


def _worker_chunk(
    chunk: list[Task], allow_sb3_zip: bool = False, batch: bool = False, ppo: bool = True
) -> list[EpisodeResult]:
    _WORKER["allow_sb3_zip"] = allow_sb3_zip
    if batch and _batchable(chunk, ppo):
        from baselines.batch import run_batch

        policy, scenario, overrides, _ = chunk[0]
        params = _core_params(scenario, overrides)
        if policy in POLICIES:
            factory = POLICIES[policy]
        else:  # a checkpoint: loaded once, shared by the batch
            loaded = make_policy(policy, allow_sb3_zip=allow_sb3_zip)
            factory = lambda: loaded  # noqa: E731
        return run_batch(params.config, factory, [t[3] for t in chunk], params=params)
    return [run_task(t) for t in chunk]


def _batchable(chunk: list[Task], ppo: bool = True) -> bool:
    """All of one scripted policy or checkpoint (``ppo``: checkpoints too), scenario and
    overrides (one batch on the core)."""
    p, sc, ov, _ = chunk[0]
    known = p in POLICIES or (ppo and p.startswith("ppo:"))
    return known and all(t[0] == p and t[1] == sc and t[2] == ov for t in chunk)


def _chunks(tasks: list[Task], size: int, batch: int, ppo: bool = True) -> list[list[Task]]:
    """Consecutive tasks in chunks of ``size``; with ``batch`` > 1, chunks of up to
    ``batch`` tasks that share policy, scenario and overrides (checkpoints only if ``ppo``)."""
    if batch <= 1:
        return [tasks[i : i + size] for i in range(0, len(tasks), size)]
    out: list[list[Task]] = []
    for t in tasks:
        if out and len(out[-1]) < batch and _batchable([*out[-1][:1], t], ppo):
            out[-1].append(t)
        else:
            out.append([t])
    return out


class WorkerDied(RuntimeError):
    """A worker process died; the episodes finished before are kept (``done`` of them)."""

    def __init__(self, done: int, total: int) -> None:
        super().__init__(
            f"a worker process died (BrokenProcessPool) after {done} of {total} episodes"
        )
        self.done, self.total = done, total


def task_key(task: Task) -> tuple[str, int | None, int, int]:
    """What identifies a task in the stream: (policy spec, ray override, index, seed)."""
    policy, _, overrides, spec = task
    n = overrides.get("n_rays") if "n_rays" in overrides else None
    return (policy, None if n is None else int(n), spec.index, spec.seed)


def _run_tasks(
    tasks: list[Task],
    workers: int,
    bar: Any,
    sink: Callable[[Task, EpisodeResult], None],
    allow_sb3_zip: bool,
    batch: int = 1,
    ppo: bool = True,
) -> None:
    """Run ``tasks``, handing each result to ``sink`` as soon as it is finished (with
    ``batch`` > 1, as soon as its batch is).

    Raises:
        WorkerDied: If a worker process dies (every result finished before went to ``sink``).
    """
    if workers <= 1:
        _WORKER["allow_sb3_zip"] = allow_sb3_zip
        for chunk in _chunks(tasks, 1, batch, ppo):
            results = _worker_chunk(chunk, allow_sb3_zip, batch > 1, ppo)
            for t, r in zip(chunk, results, strict=True):
                sink(t, r)
                bar.update(1)
        return
    size = max(1, min(4, len(tasks) // (8 * workers)))
    chunks = _chunks(tasks, size, batch, ppo)
    done = 0
    pool = ProcessPoolExecutor(max_workers=workers)
    try:
        pending = {pool.submit(_worker_chunk, c, allow_sb3_zip, batch > 1, ppo): c for c in chunks}
        while pending:
            finished, _ = wait(pending, return_when=FIRST_COMPLETED)
            broken = False
            for fut in finished:
                chunk = pending.pop(fut)
                try:
                    results = fut.result()
                except BrokenProcessPool:
                    broken = True
                    continue
                for t, r in zip(chunk, results, strict=True):
                    sink(t, r)
                done += len(results)
                bar.update(len(results))
            if broken:
                for fut in list(pending):  # keep whatever else had finished
                    if fut.done() and fut.exception() is None:
                        for t, r in zip(pending[fut], fut.result(), strict=True):
                            sink(t, r)
                        done += len(pending[fut])
                raise WorkerDied(done, len(tasks))
    except BaseException:  # a dead worker, Ctrl-C: do not wait for the queued episodes
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()


def evaluate(
    policies: Sequence[str],
    *,
    scenario: str = "paper_example",
    rays: Sequence[int] | None = None,
    overrides: dict[str, Any] | None = None,
    n_speeds: int = 10,
    n_directions: int = 50,
    episodes: int | None = None,
    seed: int = 0,
    workers: int = 1,
    progress: bool = True,
    fixed_target: tuple[float, float] | None = None,
    sink: Callable[[Task, EpisodeResult], None] | None = None,
    done: dict[tuple[str, int | None, int, int], EpisodeResult] | None = None,
    allow_sb3_zip: bool = False,
    batch: int | None = None,
    backend: str = "local",
    address: str | None = None,
) -> list[EpisodeResult]:
    """Run every policy (and ray count) on the same episode grid.

    Args:
        policies: policy specs (names or ``ppo:PATH``).
        scenario: a key of ``wisar_env.SCENARIOS``.
        rays: ray counts to sweep (None: the scenario's).
        overrides: further config overrides by field name.
        n_speeds, n_directions: grid size.
        episodes: run only ``episodes`` of the grid, stratified over speeds and directions
            (:func:`stratified_slice`).
        seed: base seed.
        workers: processes (1 runs in this process).
        progress: show a progress bar.
        fixed_target: ``(speed_mps, heading_rad)`` for every episode instead of the grid
            (e.g. the §VI example, 0.17 m/s at -150 deg, over many seeds); ``episodes``
            episodes (default 100) with seeds ``seed + i``.
        sink: Called with ``(task, result)`` as each episode finishes (streaming).
        done: Results already finished, by :func:`task_key` (``--resume``); not run again.
        allow_sb3_zip: Let ``ppo:`` load stable-baselines3 zips (unpickled: trusted only).
        batch: Episodes of one policy stepped together per worker on the batched core
            (:func:`baselines.batch.run_batch`); 1: each in its own env. The scripted
            policies give the same results either way (episode by episode); a checkpoint's
            agree to float32 rounding of its observations. None (default): ``AUTO_BATCH``
            for the scripted policies where the core runs the scenario (not a terrain drawn
            per episode), each ``ppo:`` episode in its own env.
        backend: ``"local"`` (this process or ``workers`` processes) or ``"ray"`` (Ray tasks,
            :mod:`baselines.ray_backend`; ``workers`` CPUs for a local Ray instance).
        address: Ray cluster address for ``backend="ray"`` (None: a local instance).

    Returns:
        Results ordered by (policy, rays, episode index); identical for any worker count.

    Raises:
        WorkerDied: If a worker process dies (results finished before went to ``sink``).
    """
    overrides = dict(overrides or {})
    ppo = batch is not None
    if batch is None:
        try:
            _core_params(scenario, overrides)
            batch = AUTO_BATCH
        except ValueError:  # not on the core (a terrain drawn per episode), or a bad config
            batch = 1
    elif isinstance(batch, bool) or not isinstance(batch, int) or batch < 1:
        raise ValueError(f"batch={batch!r} is invalid: must be an integer >= 1")
    elif batch > 1:
        _core_params(scenario, overrides)  # the core runs it (else its ValueError says why)
    pdf = wisar_env.make_config(scenario, **overrides).target.profile.speed_pdf
    if fixed_target is not None:
        v, h = fixed_target
        specs = [EpisodeSpec(i, seed + i, float(v), float(h)) for i in range(episodes or 100)]
    else:
        grid = episode_grid(pdf, n_speeds, n_directions, seed)
        specs = stratified_slice(grid, n_speeds, n_directions, episodes)
    ray_list: list[int | None] = list(rays) if rays else [None]
    tasks = []
    for p in policies:
        make_policy(p, allow_sb3_zip=allow_sb3_zip)  # fail fast on a bad name or checkpoint
        for n in ray_list:
            ov = dict(overrides) if n is None else {**overrides, "n_rays": int(n)}
            tasks += [(p, scenario, ov, s) for s in specs]
    if backend not in ("local", "ray"):
        raise ValueError(f"backend={backend!r} is invalid: must be 'local' or 'ray'")
    by_key = dict(done or {})
    todo = [t for t in tasks if task_key(t) not in by_key]

    def keep(task: Task, result: EpisodeResult) -> None:
        by_key[task_key(task)] = result
        if sink is not None:
            sink(task, result)

    bar = progress_bar(len(todo), progress)
    try:
        if backend == "ray":
            from baselines.ray_backend import run_tasks

            ray_results = run_tasks(
                todo, address=address, num_cpus=workers, on_result=lambda _: bar.update(1)
            )
            for t, r in zip(todo, ray_results, strict=True):
                keep(t, r)
        else:
            _run_tasks(todo, workers, bar, keep, allow_sb3_zip, batch, ppo)
    finally:
        bar.close()
    return [by_key[task_key(t)] for t in tasks]


def _core_params(scenario: str, overrides: dict[str, Any]) -> Any:
    """The batched core's parameters of a scenario, built once per process (the terrain and
    model cost ~20 ms; every batch of a run reuses them).

    Raises:
        ValueError: If the core cannot run the scenario (a terrain drawn per episode).
    """
    from wisar_env.core import make_params

    key = (scenario, json.dumps(overrides, sort_keys=True))
    cache = _WORKER.setdefault("params", {})
    if key not in cache:
        if len(cache) >= 8:  # a few scenarios / ray counts per run
            cache.clear()
        cache[key] = make_params(wisar_env.make_config(scenario, **overrides))
    return cache[key]


def progress_bar(total: int, enabled: bool) -> Any:
    try:
        from tqdm.auto import tqdm
    except ImportError:  # pragma: no cover - tqdm is a dependency
        enabled = False
    if not enabled:

        class _Null:
            def update(self, n: int) -> None: ...

            def close(self) -> None: ...

        return _Null()
    return tqdm(total=total, desc="episodes", unit="ep", file=sys.stderr)
