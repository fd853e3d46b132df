"""The decorators of the compiled kernels (the core's, and the model modules' below it), and
the thread count they run on.

A kernel is a plain function over arrays and scalars (no Python objects, no allocation in
its inner loop, no global state), written as a loop over searches ``for b in prange(B)``
with the paper's scalar steps inside. :func:`kernel` compiles it with numba
(``@njit(cache=True)``: compiled once per install and loaded from numba's cache afterwards;
where the package's folder is read-only numba keeps the cache in the user's own cache folder).
A kernel that the Python layer calls, whose outer loop is a ``prange`` over independent
searches, is a :func:`batched` kernel: it runs that loop on :func:`set_threads` threads. A
long kernel reads as named steps, each a :func:`stage`: a kernel that numba inlines into its
callers, so the steps cost no calls.

``NUMBA_DISABLE_JIT=1`` in the environment runs every kernel as the Python it is written
in: how coverage and mutation testing see inside them (``make test`` runs the core's tests
that way once more; docs/testing.md). The same source serves ``B = 1`` and ``B = 10^5``.
They live below ``core/`` so that the model modules' kernels (the ray advance of
:mod:`wisar_env.rays`) use them without importing the core. Numba's cache stamps a kernel
with a hash of every module of the project that defines kernels (not only its own file,
numba's default), so a kernel may call helper kernels of other modules and a change to
either recompiles it.

Floating point stays IEEE (no ``fastmath``) and a search never reads another's results, so
a kernel's output does not depend on the thread count or on the batch it runs in.
"""

from __future__ import annotations

import functools
import hashlib
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, Generic, TypeVar

import numba
import numpy as np
from numba import njit, prange
from numpy.typing import ArrayLike, DTypeLike, NDArray

__all__ = ["arg", "batched", "get_threads", "kernel", "prange", "set_threads", "stage"]

F = TypeVar("F", bound=Callable[..., Any])
_THREADS = [1]  # the thread count of batched kernels (set_threads); one by default
#: Batches smaller than this run on one thread whatever the setting (starting threads costs
#: more than a few searches' work).
MIN_PARALLEL_BATCH = 8


_ROOTS = (Path(__file__).resolve().parent, Path(__file__).resolve().parent.parent / "baselines")


@functools.lru_cache(maxsize=1)
def _kernel_sources_stamp() -> bytes:
    """One hash of every module of the project that defines kernels (imports this one)."""
    digest = hashlib.sha256()
    for root in _ROOTS:
        for path in sorted(root.rglob("*.py")):
            text = path.read_bytes()
            if b"_jit import" in text:
                digest.update(path.relative_to(root.parent).as_posix().encode())
                digest.update(text)
    return digest.digest()


def _stamp_whole_project() -> None:
    """Make numba's cache stamp each of our kernels with the hash of every kernel module.

    Numba stamps a cached kernel with its own file only, so a kernel compiled against a helper
    kernel of another file would survive a change to that helper. Our locators (numba's own,
    in the same order: ``NUMBA_CACHE_DIR``, the package's ``__pycache__``, the user-wide cache
    for a read-only install) differ only in that stamp; other code keeps numba's. Where a
    numba release has no such locators, its own rule applies.
    """
    try:
        from numba.core import caching
    except ImportError:  # pragma: no cover
        return
    names = ("UserProvidedCacheLocator", "InTreeCacheLocator", "UserWideCacheLocator")
    bases = [getattr(caching, n, None) or getattr(caching, "_" + n, None) for n in names]
    impl = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl", None)
    if impl is None or None in bases:  # pragma: no cover
        return

    def ours(py_file: str) -> bool:
        path = Path(py_file).resolve()
        return any(root in path.parents for root in _ROOTS)

    made = []
    for base in bases:

        class Locator(base):  # type: ignore[valid-type, misc]
            @classmethod
            def from_function(cls, py_func: Any, py_file: str) -> Any:
                return super().from_function(py_func, py_file) if ours(py_file) else None

            def get_source_stamp(self) -> Any:
                return _kernel_sources_stamp()

        made.append(Locator)
    impl._locator_classes = [*made, *[c for c in impl._locator_classes if c not in made]]


_stamp_whole_project()


def kernel(fn: F) -> F:
    """``fn`` compiled with ``njit(cache=True, nogil=True)`` (see the module docstring)."""
    return njit(cache=True, nogil=True)(fn)  # type: ignore[return-value,no-any-return]


def stage(fn: F) -> F:
    """A kernel that its calling kernels inline (``njit(cache=True, nogil=True,
    inline="always")``): a named step of a longer kernel at no call cost (a call passes each
    array as several machine words, and a kernel split into called steps ran 20-25 % slower).
    Called from Python it is an ordinary kernel."""
    return njit(cache=True, nogil=True, inline="always")(fn)  # type: ignore[return-value,no-any-return]


def arg(x: ArrayLike, dtype: DTypeLike = np.float64) -> NDArray[Any]:
    """``x`` as a kernel's array argument: ``dtype``, C-contiguous and writable (copied only
    where it is not), so each kernel compiles for one array type (numba types a read-only or
    strided array as another)."""
    if type(x) is np.ndarray and x.dtype == dtype:
        flags = x.flags
        if flags.c_contiguous and flags.writeable:
            return x  # the common case, without np.require's ~3 us
    return np.require(x, dtype, ["C", "W"])


class _Batched(Generic[F]):
    """A kernel compiled twice, on demand: serial, and with its ``prange`` loop on threads."""

    def __init__(self, fn: F) -> None:
        self.py_func = fn
        self.serial = kernel(fn)
        self._parallel: Any = None
        self.__doc__ = fn.__doc__
        self.__name__ = fn.__name__
        self.__wrapped__ = fn

    def __call__(self, *args: Any) -> Any:
        if _THREADS[0] > 1 and args and _batch(args[0]) >= MIN_PARALLEL_BATCH:
            if self._parallel is None:
                self._parallel = njit(cache=True, nogil=True, parallel=True)(self.py_func)
            return self._parallel(*args)
        return self.serial(*args)


def _batch(first: Any) -> int:
    shape = getattr(first, "shape", ())
    return int(shape[0]) if shape else 1


def batched(fn: F) -> F:
    """A kernel called from Python whose outer ``prange`` loop runs over independent searches
    (the first argument's leading axis): serial, or on :func:`set_threads` threads."""
    return _Batched(fn)  # type: ignore[return-value]


def set_threads(n: int | None) -> int:
    """Run batched kernels on ``n`` threads (``None``: every core numba sees); returns the
    count now in force. It is process-wide, like numba's own thread pool, and changes no
    result (see the module docstring)."""
    avail = int(numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]
    if n is None:
        n = avail
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= avail:
        raise ValueError(f"num_threads={n!r} is invalid: must be an int in [1, {avail}]")
    if n != _THREADS[0] and n > 1 and os.environ.get("NUMBA_DISABLE_JIT", "0") == "0":
        numba.set_num_threads(n)
    _THREADS[0] = n
    return n


def get_threads() -> int:
    """The thread count of batched kernels."""
    return _THREADS[0]
