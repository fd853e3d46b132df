"""Writing files so that a crash, a kill or a full disk never leaves a half-written one.

Every file the package, the evaluator and the trainer write goes through :func:`atomic_write`:
the content goes to a temporary file in the same folder, is flushed and ``fsync``-ed, and only
then renamed over the target with ``os.replace`` (atomic on POSIX and Windows). If anything
fails on the way the temporary file is removed and the previous file, if any, is untouched.
Append-only logs (episode records) use :class:`JsonLines`, which writes one complete line per
call and flushes it, so a crash loses at most the line being written.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Callable, Hashable, Iterator, Mapping
from pathlib import Path
from typing import IO, Any, TypeVar

__all__ = [
    "JsonLines",
    "atomic_write",
    "atomic_write_text",
    "check_writable",
    "complete_groups",
    "read_json_lines",
]


K = TypeVar("K", bound=Hashable)


def atomic_write(path: str | Path, write: Callable[[IO[bytes]], Any]) -> Path:
    """Write ``path`` all at once: ``write(f)`` fills a temporary file that replaces ``path``.

    Args:
        path: The target file; its folder must exist.
        write: Called with the temporary binary file.

    Returns:
        ``path`` as a :class:`~pathlib.Path`.

    Raises:
        OSError: If the temporary file cannot be written (e.g. a full disk); ``path`` keeps its
            previous content.
    """
    target = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        os.chmod(tmp, _mode_for(target))
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return target


def _mode_for(target: Path) -> int:
    """The existing file's permissions, or what ``open()`` would give a new one."""
    try:
        return target.stat().st_mode & 0o7777
    except OSError:
        mask = os.umask(0)
        os.umask(mask)
        return 0o666 & ~mask


def atomic_write_text(path: str | Path, text: str) -> Path:
    """:func:`atomic_write` of a UTF-8 text."""
    data = text.encode("utf-8")
    return atomic_write(path, lambda f: f.write(data))


def check_writable(folder: str | Path) -> Path:
    """Create ``folder`` if needed and prove a file can be written there, before any work.

    Raises:
        OSError: With the folder named, if it cannot be created or written.
    """
    p = Path(folder)
    try:
        p.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".write-check.", dir=p)
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        raise OSError(exc.errno, f"output folder {p} is not writable: {exc.strerror}") from None
    return p


class JsonLines:
    """An append-only file of JSON records, one per line, each flushed and synced on write."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        _drop_torn_tail(self.path)
        self._f: IO[str] | None = self.path.open("a", encoding="utf-8")

    def write(self, record: dict[str, Any]) -> None:
        """Append one record as one line."""
        assert self._f is not None, "closed"
        self._f.write(json.dumps(record, sort_keys=True) + "\n")
        self._f.flush()
        os.fsync(self._f.fileno())

    def close(self) -> None:
        if self._f is not None:
            self._f.close()
            self._f = None

    def __enter__(self) -> JsonLines:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _drop_torn_tail(path: Path) -> None:
    """Cut a last line without its newline (the writer died mid-line) before appending."""
    if not path.is_file() or path.stat().st_size == 0:
        return
    with path.open("rb+") as f:
        data = f.read()
        if not data.endswith(b"\n"):
            f.truncate(data.rfind(b"\n") + 1)


def read_json_lines(path: str | Path) -> Iterator[dict[str, Any]]:
    """The complete records of a :class:`JsonLines` file (a torn last line is skipped)."""
    with Path(path).open(encoding="utf-8") as f:
        for line in f:
            if not line.endswith("\n"):
                return  # the line being written when the writer died
            with contextlib.suppress(json.JSONDecodeError):
                rec = json.loads(line)
                if isinstance(rec, dict):
                    yield rec


def complete_groups(
    path: str | Path,
    sizes: Mapping[K, int],
    key: Callable[[dict[str, Any]], K],
    whole: Callable[[dict[str, Any]], bool] = lambda record: False,
) -> tuple[list[dict[str, Any]], set[K]]:
    """Resume a stream of grouped records (:class:`JsonLines`): the records of the groups
    an earlier run finished, and their keys.

    A group is finished when the file holds ``sizes[key]`` of its records, or one record
    for which ``whole`` is true (e.g. a note that the group was skipped). The records of a
    group left short (a run killed while writing it) are dropped from the file, which is
    rewritten atomically, so the group runs again whole. No file: nothing finished.
    """
    records = list(read_json_lines(path)) if Path(path).exists() else []
    count: dict[K, int] = {}
    for r in records:
        count[key(r)] = count.get(key(r), 0) + 1
    marked = {key(r) for r in records if whole(r)}
    done = {k for k, n in count.items() if n == sizes.get(k) or k in marked}
    kept = [r for r in records if key(r) in done]
    if len(kept) < len(records):
        atomic_write_text(path, "".join(json.dumps(r) + "\n" for r in kept))
    return kept, done
