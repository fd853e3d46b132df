"""The files the baselines' commands write: atomic, and a failure names the file.

Every output goes through :func:`baselines.evaluation.io.atomic_write` (a temporary file beside the
target, then renamed), so a full disk or a kill leaves the previous file or none, never half of one.
A failed write raises a :class:`WriteError` (an :class:`OSError` with the errno of the cause)
whose ``filename`` is the target (not the temporary file, and not the nameless error of the
library that was writing, e.g. Pillow's), and the commands turn it into one line
(:func:`failure_line`) and a non-zero exit status.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any

from baselines.evaluation.io import atomic_write

__all__ = ["WriteError", "failure_line", "naming", "open_run", "write_file", "write_text"]


class WriteError(OSError):
    """An output file could not be written: ``filename`` names it, ``strerror`` the cause."""


@contextlib.contextmanager
def naming(path: str | Path) -> Iterator[None]:
    """Re-raise an :class:`OSError` of the block as a :class:`WriteError` naming ``path``."""
    try:
        yield
    except WriteError:
        raise
    except OSError as exc:
        raise WriteError(exc.errno, exc.strerror or str(exc), str(path)) from exc


def write_file(path: str | Path, write: Callable[[IO[bytes]], Any]) -> Path:
    """:func:`baselines.evaluation.io.atomic_write`, a failure naming ``path``."""
    with naming(path):
        return atomic_write(path, write)


def write_text(path: str | Path, text: str) -> Path:
    """:func:`write_file` of a UTF-8 text."""
    data = text.encode("utf-8")
    return write_file(path, lambda f: f.write(data))


def failure_line(prog: str, exc: WriteError) -> str:
    """``PROG: error: cannot write FILE: CAUSE`` (one line, for stderr: a cause of several
    lines, e.g. ffmpeg's report, gives its first)."""
    cause = (str(exc.strerror).strip().splitlines() or ["unknown cause"])[0]
    return f"{prog}: error: cannot write {exc.filename}: {cause}"


def open_run(out: Path, plan: dict[str, Any], *, resume: bool, overwrite: bool) -> None:
    """Make ``out`` ready for a streamed run (``episodes.jsonl`` beside ``plan.json``): it is
    writable; with ``resume`` an earlier run there must have the same ``plan``; without, an
    earlier stream is removed only with ``overwrite``. Nothing is written.

    Raises:
        OSError: If the folder cannot be created or written (naming it).
        ValueError: If an earlier run would be resumed under another plan, or replaced
            without ``overwrite``.
    """
    import json

    from baselines.evaluation.io import check_writable

    check_writable(out)
    stream, plan_file = out / "episodes.jsonl", out / "plan.json"
    if resume:
        if plan_file.exists() and json.loads(plan_file.read_text()) != plan:
            raise ValueError(f"{plan_file} is another run's plan: resume with its settings")
    elif stream.exists():
        if not overwrite:
            raise ValueError(f"{stream} exists: pass --resume to continue it or --overwrite")
        stream.unlink()
