"""The one decorator of the compiled kernels (the core's, and the model modules' below it).

A kernel is a plain function over arrays and scalars (no Python objects, no allocation in
its inner loop, no global state), written as a loop over searches ``for b in prange(B)``
with the paper's scalar steps inside. :data:`kernel` compiles it with numba
(``@njit(cache=True)``: compiled once per install and loaded from numba's cache afterwards;
where the package's folder is read-only numba keeps the cache in the user's own cache folder).

``NUMBA_DISABLE_JIT=1`` in the environment runs every kernel as the Python it is written
in: how coverage and mutation testing see inside them (``make test`` runs the core's tests
that way once more; docs/testing.md). :mod:`wisar_env.core._jit` re-exports it for the
core's modules. The same source serves ``B = 1`` and ``B = 10^5``.

Floating point stays IEEE (no ``fastmath``), so a kernel's result does not depend on the
thread count or the batch it runs in.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np
from numba import njit, prange
from numpy.typing import ArrayLike, DTypeLike, NDArray

__all__ = ["arg", "kernel", "prange"]

F = TypeVar("F", bound=Callable[..., Any])


def kernel(fn: F) -> F:
    """``fn`` compiled with ``njit(cache=True, nogil=True)`` (see the module docstring)."""
    return njit(cache=True, nogil=True)(fn)  # type: ignore[return-value,no-any-return]


def arg(x: ArrayLike, dtype: DTypeLike = np.float64) -> NDArray[Any]:
    """``x`` as a kernel's array argument: ``dtype``, C-contiguous and writable (copied only
    where it is not), so each kernel compiles for one array type (numba types a read-only or
    strided array as another)."""
    return np.require(x, dtype, ["C", "W"])
