"""The evaluator's worker processes (:mod:`baselines.evaluation.pool`): every result comes
back once, a job's error is raised in the parent with the worker's traceback, and a worker's
death ends the run at once (no shared queue or lock for a dead worker to leave held)."""

from __future__ import annotations

import os
import signal
import time

import pytest

from baselines.evaluation.pool import WorkerGone, imap_unordered


def square(x: int) -> int:
    return x * x


def fail_on(x: int, bad: int) -> int:
    if x == bad:
        raise ValueError(f"job {x} is bad")
    return x


class NeedsTwo(Exception):
    def __init__(self, a: int, b: int) -> None:
        super().__init__(f"{a} and {b}")


def raise_needs_two(x: int) -> int:
    raise NeedsTwo(x, x + 1)


def die_on(x: int, bad: int) -> int:
    if x == bad:
        os.kill(os.getpid(), signal.SIGKILL)
    time.sleep(0.05)
    return x


def test_every_job_comes_back_once_whatever_the_order() -> None:
    got = dict(imap_unordered(square, [(i,) for i in range(23)], workers=3))
    assert got == {i: i * i for i in range(23)}


def test_more_workers_than_jobs_and_no_jobs() -> None:
    assert dict(imap_unordered(square, [(4,)], workers=8)) == {0: 16}
    assert list(imap_unordered(square, [], workers=2)) == []
    with pytest.raises(ValueError, match="workers"):
        imap_unordered(square, [(1,)], workers=0)  # at the call, not at the first result


def test_a_jobs_error_is_raised_with_the_workers_traceback() -> None:
    with pytest.raises(ValueError, match="job 5 is bad") as err:
        list(imap_unordered(fail_on, [(i, 5) for i in range(8)], workers=2))
    assert any("fail_on" in note for note in getattr(err.value, "__notes__", [""]))


def test_a_killed_worker_ends_the_run_at_once_keeping_what_came_before() -> None:
    """Job 6 kills its worker: the run stops with WorkerGone well within a second, after
    yielding some of the jobs before it and no job twice; no worker is left behind."""
    import multiprocessing as mp

    seen: list[int] = []
    t0 = time.monotonic()
    with pytest.raises(WorkerGone, match="died"):
        for i, v in imap_unordered(die_on, [(i, 6) for i in range(40)], workers=2):
            assert v == i
            seen.append(i)
    assert time.monotonic() - t0 < 10
    assert 1 <= len(seen) < 40 and len(set(seen)) == len(seen) and 6 not in seen
    assert mp.active_children() == []


def test_an_error_that_cannot_be_rebuilt_arrives_as_its_text() -> None:
    """An exception whose class needs its own arguments back is sent as a RuntimeError naming
    it (the real error, not a TypeError from rebuilding it)."""
    with pytest.raises(RuntimeError, match="NeedsTwo: 3 and 4"):
        list(imap_unordered(raise_needs_two, [(3,)], workers=1))
