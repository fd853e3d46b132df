"""Worker processes that play jobs, each on a pipe of its own, whose death is always seen.

``concurrent.futures.ProcessPoolExecutor`` shares one task queue and one result queue, each
behind a lock, among its workers. A worker killed while it holds one of them (an idle worker
holds the task queue's lock while it waits) leaves the pool to notice through its manager
thread, and on a loaded machine we saw an evaluation whose worker was killed hang for good
(tests/test_faults.py, in CI). Here nothing is shared: each worker has its own duplex pipe,
holds no other process's end of any pipe, and the parent waits on the pipes and the workers'
sentinels together. A dead worker's pipe reads as closed, so its death ends the wait at once
and :func:`imap_unordered` raises :class:`WorkerGone`; the results that came before were
already yielded. A worker that dies idle, after the last job it was given, loses nothing:
the run ends as usual. (A job that forks a process without exec hands that process its
worker's pipe; jobs here do not.)
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import pickle
import signal
import traceback
from collections import deque
from collections.abc import Callable, Generator, Sequence
from multiprocessing.connection import Connection, wait
from typing import Any

__all__ = ["WorkerGone", "imap_unordered"]


class WorkerGone(RuntimeError):
    """A worker process died (killed, out of memory) before it sent its result."""


def _serve(conn: Connection, inherited: list[Connection]) -> None:
    """A worker: run each ``(index, fn, args)`` received, send back ``(index, ok, value)``."""
    for c in inherited:  # the other workers' pipes, copied by fork: not ours to hold open
        c.close()
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's: it stops us
    while True:
        try:
            msg = conn.recv()
        except EOFError:
            return
        if msg is None:
            return
        i, fn, args = msg
        try:
            reply = (i, True, fn(*args))
        except BaseException as exc:
            reply = (i, False, (_portable(exc), traceback.format_exc()))
        try:
            conn.send(reply)
        except Exception as exc:  # an unpicklable result: say so instead
            conn.send((i, False, (RuntimeError(f"job {i}: cannot send its result: {exc!r}"), "")))


def _portable(exc: BaseException) -> BaseException:
    """``exc``, or a RuntimeError of its repr where it would not survive the trip (pickled
    here, rebuilt in the parent: an exception with required arguments may not)."""
    try:
        pickle.loads(pickle.dumps(exc))
    except Exception:
        return RuntimeError(f"{type(exc).__name__}: {exc}")
    return exc


def _raise(i: int, exc: BaseException, tb: str) -> None:
    if tb and hasattr(exc, "add_note"):
        exc.add_note(f"(in the worker process that ran job {i})\n{tb}")
    raise exc


def imap_unordered(fn: Callable[..., Any], jobs: Sequence[tuple[Any, ...]],
                   workers: int) -> Generator[tuple[int, Any], None, None]:  # fmt: skip
    """``(i, fn(*jobs[i]))`` for every job, as each finishes, from ``workers`` processes.

    ``fn`` and the jobs go to the workers pickled (``fn`` a module-level function or a
    ``functools.partial`` of one). On return, or on any exception (a job's own, re-raised here
    with its traceback as a note; :class:`WorkerGone`; Ctrl-C), every worker is stopped.

    Raises:
        WorkerGone: If a worker process dies before sending its result (the results that
            came before it, in the same wait too, are yielded first).
        ValueError: If ``workers`` < 1 (at the call).
    """
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    return _imap(fn, jobs, workers)


def _imap(fn: Callable[..., Any], jobs: Sequence[tuple[Any, ...]],
          workers: int) -> Generator[tuple[int, Any], None, None]:  # fmt: skip
    if not jobs:
        return
    ctx = mp.get_context()
    forked = ctx.get_start_method() == "fork"
    n = min(workers, len(jobs))
    pipes = [ctx.Pipe(duplex=True) for _ in range(n)]
    procs: list[Any] = []
    finished = False
    try:
        for _mine, theirs in pipes:
            inherited = [c for pair in pipes for c in pair if c is not theirs and not c.closed]
            p = ctx.Process(target=_serve, args=(theirs, inherited if forked else []), daemon=True)
            p.start()
            theirs.close()  # the worker's end is the worker's alone: its death closes the pipe
            procs.append(p)
        todo = deque(enumerate(jobs))
        busy: dict[int, int] = {}  # worker -> the job it runs

        def give(k: int) -> None:
            if todo:
                i, args = todo.popleft()
                busy[k] = i
                try:
                    pipes[k][0].send((i, fn, args))
                except OSError as exc:  # its end is closed: it died
                    raise WorkerGone(f"worker {k} died before job {i}: {exc}") from None

        for k in range(n):
            give(k)
        while busy:
            conns = {pipes[k][0]: k for k in busy}
            sentinels = {procs[k].sentinel: k for k in busy}
            ready = wait([*conns, *sentinels])
            replies, gone = [], None
            for k in sorted({conns[c] for c in ready if c in conns}):  # every reply first
                try:
                    replies.append((k, pipes[k][0].recv()))
                except (EOFError, OSError):  # closed, or cut off mid-message: it died
                    gone = gone or f"worker {k} died while it ran job {busy[k]}"
            for k, (i, ok, value) in replies:
                del busy[k]
                if not ok:
                    _raise(i, *value)
                yield i, value
            if gone:
                raise WorkerGone(gone)
            for k, _ in replies:
                give(k)
            for s in ready:
                dead = sentinels.get(s)  # type: ignore[arg-type]
                if dead is not None and dead in busy and not pipes[dead][0].poll(0):
                    code = procs[dead].exitcode
                    raise WorkerGone(
                        f"worker {dead} died (exit code {code}) running job {busy[dead]}"
                    )
        finished = True
    finally:
        _stop(procs, [mine for mine, _ in pipes], gently=finished)


def _stop(procs: list[Any], conns: list[Connection], gently: bool) -> None:
    """End the workers: ``gently``, each told to stop and given 5 s; else killed now."""
    for conn, p in zip(conns, procs, strict=False):
        if gently and p.is_alive():
            with contextlib.suppress(OSError):
                conn.send(None)
    for p in procs:
        if gently:
            p.join(timeout=5.0)
        if p.is_alive():
            p.kill()
        p.join()
    for conn in conns:
        conn.close()
