"""Circular obstacles of the search area (known a priori to the team or not). All lengths are
metres; a scenario's layout is checked against them by :func:`wisar_env.layout.validate_layout`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wisar_env._checks import finite_float, finite_points, fmt_point, readonly

__all__ = ["Obstacles"]


@dataclass(frozen=True, slots=True, eq=False)
class Obstacles:
    """Circular non-traversable obstacles; each is known a priori to the search team or not.

    Attributes:
        centers_m: (n, 2) circle centres (x, y), m.
        radii_m: (n,) radii, m, > 0.
        known: (n,) bool, True if the obstacle is on the team's a-priori map.
    """

    centers_m: NDArray[np.float64]
    radii_m: NDArray[np.float64]
    known: NDArray[np.bool_]

    def __post_init__(self) -> None:
        c = np.array(self.centers_m, dtype=np.float64, copy=True)
        c = c.reshape(0, 2) if c.size == 0 else c
        if c.ndim != 2 or c.shape[1] != 2:
            raise ValueError(f"centers_m must have shape (n, 2), got {c.shape}")
        r = np.array(self.radii_m, dtype=np.float64, copy=True)
        k = np.array(self.known, copy=True)
        if k.dtype != np.bool_:
            raise TypeError(f"known must be a bool array, got dtype {k.dtype}")
        for name, arr in (("radii_m", r), ("known", k)):
            if arr.shape != (len(c),):
                raise ValueError(
                    f"{name} must have shape ({len(c)},) like centers_m, got {arr.shape}"
                )
        bad = np.flatnonzero(~np.isfinite(c).all(axis=1))
        if bad.size:
            raise ValueError(f"centers_m[{bad[0]}]={fmt_point(c[bad[0]])} must be finite")
        bad = np.flatnonzero(~(np.isfinite(r) & (r > 0.0)))
        if bad.size:
            raise ValueError(f"radii_m[{bad[0]}]={r[bad[0]]} must be finite and > 0")
        object.__setattr__(self, "centers_m", readonly(c))
        object.__setattr__(self, "radii_m", readonly(r))
        object.__setattr__(self, "known", readonly(k))

    def __reduce__(self) -> tuple[Any, ...]:
        return (Obstacles, (self.centers_m, self.radii_m, self.known))

    @classmethod
    def empty(cls) -> Obstacles:
        """No obstacles."""
        return cls(np.zeros((0, 2)), np.zeros(0), np.zeros(0, dtype=bool))

    @classmethod
    def from_lists(
        cls, centers_m: ArrayLike, radii_m: ArrayLike, known: ArrayLike | None = None
    ) -> Obstacles:
        """Build from sequences; a scalar radius applies to all; ``known=None`` means all known."""
        c = np.asarray(centers_m, dtype=np.float64)
        n = 0 if c.size == 0 else (c.shape[0] if c.ndim == 2 else -1)
        r = np.asarray(radii_m, dtype=np.float64)
        if r.ndim == 0 and n >= 0:
            r = np.full(n, float(r))
        k = np.ones(max(n, 0), dtype=bool) if known is None else np.asarray(known)
        return cls(c, r, k)

    def __len__(self) -> int:
        return int(self.radii_m.shape[0])

    def _selector(self, sel: ArrayLike, name: str) -> NDArray[Any]:
        s = np.asarray(sel)
        n = len(self)
        if s.dtype == np.bool_:
            if s.shape != (n,):
                raise ValueError(f"{name} bool mask must have shape ({n},), got {s.shape}")
            return s
        if s.dtype.kind not in "iu" or s.ndim > 1:
            raise TypeError(f"{name} must be an int index/array or a bool mask, got {s.dtype}")
        if s.size and (s.min() < -n or s.max() >= n):
            raise ValueError(f"{name} indices must be in [{-n}, {n - 1}], got {s.tolist()}")
        return s

    def select(self, mask: ArrayLike) -> Obstacles:
        """Subset by bool mask (n,) or integer indices, e.g. ``obs.select(obs.known)``."""
        s = np.atleast_1d(self._selector(mask, "mask"))
        return Obstacles(self.centers_m[s], self.radii_m[s], self.known[s])

    def mark_known(self, index_or_mask: ArrayLike) -> Obstacles:
        """Copy with the selected obstacles (int, int array or bool mask) marked known."""
        k = self.known.copy()
        k[self._selector(index_or_mask, "index_or_mask")] = True
        return Obstacles(self.centers_m, self.radii_m, k)

    def signed_distance(self, points_m: ArrayLike) -> NDArray[np.float64]:
        """(..., n) distance, m, from (..., 2) points (x, y) to each circle (negative inside)."""
        pts = finite_points(points_m)[..., None, :]
        c = self.centers_m
        return np.hypot(pts[..., 0] - c[:, 0], pts[..., 1] - c[:, 1]) - self.radii_m

    def contains(self, points_m: ArrayLike, margin_m: float = 0.0) -> NDArray[np.bool_]:
        """(...) True where a point is strictly inside any circle grown by ``margin_m`` (>= 0) m."""
        margin = finite_float(margin_m, "margin_m", nonneg=True)
        pts = finite_points(points_m)
        if len(self) == 0:
            return np.zeros(pts.shape[:-1], dtype=bool)
        dx = pts[..., None, 0] - self.centers_m[:, 0]
        dy = pts[..., None, 1] - self.centers_m[:, 1]
        rr = (self.radii_m + margin) ** 2
        return np.asarray((dx * dx + dy * dy < rr).any(axis=-1))
