"""The core's name for the kernels' one decorator (:mod:`wisar_env._jit`).

The decorator lives below ``core/`` so that the model modules' kernels (the ray advance of
:mod:`wisar_env.rays`, shared by :class:`~wisar_env.prediction.IsoprobabilityModel` and the
batched core) use it without importing the core (the package graph is one-way).
"""

from __future__ import annotations

from wisar_env._jit import arg, kernel, prange

__all__ = ["arg", "kernel", "prange"]
