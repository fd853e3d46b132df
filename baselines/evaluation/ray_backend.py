"""The evaluator's episode grid as Ray tasks (``wisar-eval --backend ray [--address ADDR]``).

Each Ray task plays a chunk of episodes with the same worker function as the local backend
(:func:`baselines.evaluation.worker.run_task`: one env and one policy cached per worker process), so
every episode is seeded exactly as locally and the results are identical, in the same order,
whatever the cluster. Chunks are gathered as they finish (``ray.wait``), which drives the
progress bar and the optional per-episode callback.

Without ``address`` a local Ray instance is started with ``num_cpus`` CPUs and shut down at
the end; ``address="auto"`` joins the cluster this machine belongs to, ``"ray://HOST:10001"``
connects a Ray client. Every node needs the same environment (``pip install
"wisar-env[ray]"``, plus ``[train]`` for ``ppo:`` policies) and, for ``ppo:PATH``, the
checkpoint at the same path (a shared file system).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from baselines.evaluation.episodes import EpisodeResult
from baselines.evaluation.tasks import Task
from baselines.evaluation.worker import run_task
from wisar_env._optional import require_extra

__all__ = ["run_tasks"]


def _chunks(n: int, n_chunks: int) -> list[range]:
    size = max(1, -(-n // max(1, n_chunks)))
    return [range(i, min(n, i + size)) for i in range(0, n, size)]


def run_tasks(
    tasks: Sequence[Task],
    *,
    address: str | None = None,
    num_cpus: int | None = None,
    chunks_per_cpu: int = 4,
    on_result: Callable[[EpisodeResult], None] | None = None,
) -> list[EpisodeResult]:
    """Run evaluator tasks on Ray; the results in task order.

    Args:
        tasks: The tasks, as :func:`baselines.evaluation.runner.evaluate` plans them.
        address: A Ray address (``"auto"``, ``"ray://host:10001"``, ``"host:6379"``); None
            starts a local instance.
        num_cpus: CPUs of the local instance (ignored with ``address``).
        chunks_per_cpu: Chunks per cluster CPU (more: better balance, more overhead).
        on_result: Called with each result as its chunk finishes (completion order).

    Raises:
        MissingExtraError: Without the ``ray`` extra.
    """
    require_extra("ray", "wisar-eval --backend ray")
    import ray

    started = not ray.is_initialized()
    if started:
        if address is None:
            ray.init(num_cpus=num_cpus, include_dashboard=False, log_to_driver=False)
        else:
            ray.init(address=address, log_to_driver=False)
    try:
        cpus = max(1, int(ray.cluster_resources().get("CPU", 1)))

        @ray.remote(num_cpus=1)
        def play(chunk: list[Task]) -> list[EpisodeResult]:
            return [run_task(t) for t in chunk]

        parts = _chunks(len(tasks), cpus * chunks_per_cpu)
        pending = {play.remote([tasks[i] for i in r]): k for k, r in enumerate(parts)}
        done: dict[int, list[EpisodeResult]] = {}
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                k = pending.pop(ref)
                done[k] = ray.get(ref)
                if on_result is not None:
                    for r in done[k]:
                        on_result(r)
        return [r for k in range(len(parts)) for r in done[k]]
    finally:
        if started:
            ray.shutdown()
