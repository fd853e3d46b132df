"""numpy's summation order as a kernel: a sum that equals ``ndarray.sum()`` bit for bit.

numpy adds a float64 array pairwise (blocks of up to 128 terms, each with 8 accumulators; a
longer run as the sum of its halves), so a plain loop rounds differently. Kernels whose
results must equal numpy's (the density of the curves, the swept mass, a policy's mean
radius) sum with :func:`pairwise_sum`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from wisar_env._jit import kernel

__all__ = ["pairwise_sum"]

F64 = NDArray[np.float64]


@kernel
def _block_sum(a: F64, lo: int, n: int) -> float:
    """``a[lo:lo + n].sum()`` for ``n <= 128`` as numpy adds it: a plain loop below 8 terms,
    else 8 accumulators over the multiple of 8, then the rest."""
    if n < 8:
        s = 0.0
        for i in range(lo, lo + n):
            s += a[i]
        return s
    s0, s1, s2, s3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    s4, s5, s6, s7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    end = lo + n - n % 8
    for i in range(lo + 8, end, 8):
        s0 += a[i]
        s1 += a[i + 1]
        s2 += a[i + 2]
        s3 += a[i + 3]
        s4 += a[i + 4]
        s5 += a[i + 5]
        s6 += a[i + 6]
        s7 += a[i + 7]
    s = ((s0 + s1) + (s2 + s3)) + ((s4 + s5) + (s6 + s7))
    for i in range(end, lo + n):
        s += a[i]
    return s


@kernel
def pairwise_sum(a: F64, lo: int, n: int) -> float:
    """``a[lo:lo + n].sum()`` as numpy adds it, bit for bit: blocks of up to 128 terms
    (:func:`_block_sum`), a longer run as the sum of its halves (split at a multiple of 8).
    The halving runs on an explicit stack (numba's cache does not keep recursive kernels)."""
    if n <= 128:
        return _block_sum(a, lo, n)
    start = np.empty(64, dtype=np.int64)  # a frame per halving: at most log2(n) deep
    size = np.empty(64, dtype=np.int64)
    stage = np.empty(64, dtype=np.int64)  # 0: sum the left half next, 1: the right, 2: add
    left = np.empty(64)
    start[0], size[0], stage[0] = lo, n, 0
    top, ret = 1, 0.0
    while top > 0:
        f = top - 1
        m = size[f]
        if m <= 128:
            ret = _block_sum(a, start[f], m)
            top -= 1
            continue
        h = m // 2
        h -= h % 8
        if stage[f] == 0:
            stage[f] = 1
            start[top], size[top], stage[top] = start[f], h, 0
            top += 1
        elif stage[f] == 1:
            left[f] = ret
            stage[f] = 2
            start[top], size[top], stage[top] = start[f] + h, m - h, 0
            top += 1
        else:
            ret = left[f] + ret
            top -= 1
    return ret
