"""Running an evaluation: the episodes of a grid spread over worker processes (or played
in batches on the batched core), each finished episode streamed to the caller at once, and a
dead worker reported with the episodes it had finished kept (:class:`WorkerDied`)."""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Callable, Generator, Mapping, Sequence
from pathlib import Path
from typing import Any

from baselines import make_policy
from baselines.evaluation.episodes import EpisodeResult, EpisodeSpec, episode_grid, stratified_slice
from baselines.evaluation.pool import WorkerGone, imap_unordered
from baselines.evaluation.ray_backend import run_tasks
from baselines.evaluation.tasks import RunEnv, Task, TaskKey
from baselines.evaluation.worker import batchable, core_params, play_chunk

__all__ = ["AUTO_BATCH", "WorkerDied", "evaluate", "progress_bar", "stream_groups"]

#: Episodes of a scripted policy stepped together by default (``evaluate(batch=None)``): a
#: batch of 16 plays ~3x faster than one env per episode, the gain levels off beyond.
AUTO_BATCH = 16


def _chunks(tasks: list[Task], size: int, batch: int, loaded: bool = True) -> list[list[Task]]:
    """Consecutive tasks in chunks of ``size``; with ``batch`` > 1, chunks of up to ``batch``
    tasks that share policy and env (policies loaded from a path only if ``loaded``)."""
    if batch <= 1:
        return [tasks[i : i + size] for i in range(0, len(tasks), size)]
    out: list[list[Task]] = []
    for t in tasks:
        if out and len(out[-1]) < batch and batchable([*out[-1][:1], t], loaded):
            out[-1].append(t)
        else:
            out.append([t])
    return out


class WorkerDied(RuntimeError):
    """A worker process died; the episodes finished before are kept (``done`` of them)."""

    def __init__(self, done: int, total: int) -> None:
        super().__init__(f"a worker process died after {done} of {total} episodes")
        self.done, self.total = done, total


Sink = Callable[[Task, EpisodeResult], None]


def _run_local(
    tasks: list[Task], workers: int, bar: Any, sink: Sink, allow_sb3_zip: bool,
    batch: int = 1, loaded: bool = True,
) -> None:  # fmt: skip
    """Run ``tasks`` in this process (``workers`` <= 1) or a pool of ``workers`` processes,
    handing each result to ``sink`` as soon as it is finished (with ``batch`` > 1, as soon as
    its batch is).

    Raises:
        WorkerDied: If a worker process dies (every result finished before went to ``sink``).
    """
    if workers <= 1:
        for chunk in _chunks(tasks, 1, batch, loaded):
            results = play_chunk(chunk, allow_sb3_zip, batch > 1, loaded)
            for t, r in zip(chunk, results, strict=True):
                sink(t, r)
                bar.update(1)
        return
    size = max(1, min(4, len(tasks) // (8 * workers)))
    chunks = _chunks(tasks, size, batch, loaded)
    done = 0
    try:
        jobs = [(c, allow_sb3_zip, batch > 1, loaded) for c in chunks]
        with contextlib.closing(imap_unordered(play_chunk, jobs, workers)) as finished:
            for i, results in finished:  # a sink's error or Ctrl-C: closed, workers stopped
                for t, r in zip(chunks[i], results, strict=True):
                    sink(t, r)
                done += len(results)
                bar.update(len(results))
    except WorkerGone:
        raise WorkerDied(done, len(tasks)) from None


def _run_on_ray(tasks: list[Task], bar: Any, sink: Sink, address: str | None,
                workers: int) -> None:  # fmt: skip
    """Run ``tasks`` as Ray tasks (:mod:`baselines.evaluation.ray_backend`), then hand the results
    to ``sink`` in task order."""
    results = run_tasks(tasks, address=address, num_cpus=workers, on_result=lambda _: bar.update(1))
    for t, r in zip(tasks, results, strict=True):
        sink(t, r)


def evaluate(
    policies: Sequence[str],
    *,
    scenario: str = "paper_example",
    rays: Sequence[int] | None = None,
    overrides: Mapping[str, Any] | None = None,
    n_speeds: int = 10,
    n_directions: int = 50,
    episodes: int | None = None,
    seed: int = 0,
    workers: int = 1,
    progress: bool = True,
    fixed_target: tuple[float, float] | None = None,
    sink: Sink | None = None,
    done: Mapping[TaskKey, EpisodeResult] | None = None,
    allow_sb3_zip: bool = False,
    batch: int | None = None,
    backend: str = "local",
    address: str | None = None,
) -> list[EpisodeResult]:
    """Run every policy (and ray count) on the same episode grid.

    Args:
        policies: policy specs (names or ``PREFIX:PATH``, e.g. ``ppo:PATH``).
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
        done: Results already finished, by :attr:`Task.key <baselines.evaluation.tasks.Task.key>`
            (``--resume``); not run again.
        allow_sb3_zip: Let ``ppo:`` load stable-baselines3 zips (unpickled: trusted only).
        batch: Episodes of one policy stepped together per worker on the batched core
            (:func:`baselines.evaluation.batch.run_batch`); 1: each in its own env. The scripted
            policies give the same results either way (episode by episode); a checkpoint's
            agree to float32 rounding of its observations. None (default): ``AUTO_BATCH``
            for the scripted policies where the core runs the scenario (not a terrain drawn
            per episode), each episode of a loaded policy (``ppo:``) in its own env.
        backend: ``"local"`` (this process or ``workers`` processes) or ``"ray"`` (Ray tasks,
            :mod:`baselines.evaluation.ray_backend`; ``workers`` CPUs for a local Ray instance).
        address: Ray cluster address for ``backend="ray"`` (None: a local instance).

    Returns:
        Results ordered by (policy, rays, episode index); identical for any worker count.

    Raises:
        WorkerDied: If a worker process dies (results finished before went to ``sink``).
    """
    env = RunEnv.of(scenario, overrides)
    batch, loaded = _batch_size(env, batch)
    specs = _episodes(env, n_speeds, n_directions, episodes, seed, fixed_target)
    tasks = _tasks(policies, env, rays, specs, allow_sb3_zip)
    if backend not in ("local", "ray"):
        raise ValueError(f"backend={backend!r} is invalid: must be 'local' or 'ray'")
    by_key = dict(done or {})
    todo = [t for t in tasks if t.key not in by_key]

    def keep(task: Task, result: EpisodeResult) -> None:
        by_key[task.key] = result
        if sink is not None:
            sink(task, result)

    bar = progress_bar(len(todo), progress)
    try:
        if backend == "ray":
            _run_on_ray(todo, bar, keep, address, workers)
        else:
            _run_local(todo, workers, bar, keep, allow_sb3_zip, batch, loaded)
    finally:
        bar.close()
    return [by_key[t.key] for t in tasks]


def _batch_size(env: RunEnv, batch: int | None) -> tuple[int, bool]:
    """``(batch, loaded)``: the episodes stepped together, and whether the policies loaded from
    a path are batched too (only when ``batch`` is given).

    Raises:
        ValueError: If ``batch`` is not an integer >= 1, or is > 1 for an env the core cannot
            run (a terrain drawn per episode).
    """
    if batch is None:
        try:
            core_params(env)
        except ValueError:  # not on the core (a terrain drawn per episode), or a bad config
            return 1, False
        return AUTO_BATCH, False
    if isinstance(batch, bool) or not isinstance(batch, int) or batch < 1:
        raise ValueError(f"batch={batch!r} is invalid: must be an integer >= 1")
    if batch > 1:
        core_params(env)  # the core runs it (else its ValueError says why)
    return batch, True


def _episodes(env: RunEnv, n_speeds: int, n_directions: int, episodes: int | None, seed: int,
              fixed_target: tuple[float, float] | None) -> list[EpisodeSpec]:  # fmt: skip
    """The episodes every policy plays: the (sliced) grid of the env's speed PDF, or
    ``episodes`` seeds (default 100) of one fixed target."""
    pdf = env.config().target.person_speed_pdf
    if fixed_target is not None:
        v, h = fixed_target
        return [EpisodeSpec(i, seed + i, float(v), float(h)) for i in range(episodes or 100)]
    grid = episode_grid(pdf, n_speeds, n_directions, seed)
    return stratified_slice(grid, n_speeds, n_directions, episodes)


def _tasks(policies: Sequence[str], env: RunEnv, rays: Sequence[int] | None,
           specs: list[EpisodeSpec], allow_sb3_zip: bool) -> list[Task]:  # fmt: skip
    """Every episode of every policy and ray count, in that order (each policy made once
    first, to fail fast on a bad name or checkpoint)."""
    envs = [env.with_rays(n) for n in rays] if rays else [env]
    tasks: list[Task] = []
    for p in policies:
        make_policy(p, allow_sb3_zip=allow_sb3_zip)
        tasks += [Task(p, e, s) for e in envs for s in specs]
    return tasks


def progress_bar(total: int, enabled: bool) -> Any:
    """A tqdm bar of ``total`` episodes on stderr, or one that shows nothing."""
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


def stream_groups(
    todo: Sequence[Any], play: Callable[[Any], list[dict[str, Any]]], path: Path, *,
    workers: int, progress: bool, size: Callable[[Any], int],
) -> list[dict[str, Any]]:  # fmt: skip
    """Play every group of ``todo`` (``play(group)``: its records; in ``workers`` processes
    when more than one, in this one otherwise), appending each group's records to the
    :class:`~baselines.evaluation.io.JsonLines` file ``path`` as it finishes, in order, with a
    progress bar of ``size(group)`` episodes per group; the new records."""
    from baselines.evaluation.io import JsonLines

    records: list[dict[str, Any]] = []
    bar = progress_bar(sum(size(g) for g in todo), progress)
    finished: Generator[tuple[int, list[dict[str, Any]]], None, None]
    if workers > 1:
        finished = imap_unordered(play, [(g,) for g in todo], workers)
    else:
        finished = ((i, play(g)) for i, g in enumerate(todo))
    early: dict[int, list[dict[str, Any]]] = {}  # finished before a group ahead of them
    nxt = 0
    try:
        with contextlib.closing(finished), JsonLines(path) as sink:  # closed: workers stopped
            for i, out in finished:
                early[i] = out
                while nxt in early:  # in order: the file is the groups one after another
                    group_records = early.pop(nxt)
                    for r in group_records:
                        sink.write(r)
                    records += group_records
                    bar.update(size(todo[nxt]))
                    nxt += 1
    except WorkerGone:
        raise WorkerDied(len(records), sum(size(g) for g in todo)) from None
    finally:
        bar.close()
    return records
