"""Isoprobability curves: where the lost person may be at time t ([M11] §III, §V-A).

The model casts ``N`` rays from the origin (the LKP, or the latest clue). On every ray it places
one *control point* per cumulative level ``p_k``: the distance a walker at the contour speed
``V_k`` covers in the elapsed time (Eqs. (1)-(4)), scaled by the average terrain slope met on
the way (Steps 1-6 with Eqs. (5)-(7)), by the likely travel direction (Eq. (8)), and wrapped
around known obstacles without stretching. Connecting equal levels with a periodic cubic spline
gives the closed isoprobability curves.

State is an immutable :class:`~wisar_env.contours.Curves` snapshot;
:class:`IsoprobabilityModel` builds, propagates and relocates snapshots. The settings are
:class:`PredictionConfig` (:mod:`wisar_env.prediction_config`); the per-ray work, Steps 1-6 and
the wrapping around obstacles, is in :mod:`wisar_env.rays`.
Everything is vectorised over rays x contours, float64.

Shapes: ``N`` rays, ``K`` contours, ``M`` polyline samples per contour, ``P`` query points.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wisar_env.contours import (
    Curves,
    contour_polylines,
    curve_fit_error,
    density_grid,
    points_in_contours,
    points_in_union,
    resample_curves,
)
from wisar_env.lost_person import (
    DirectionPrior,
    LostPersonProfile,
    SlopeSpeedLaw,
    SpeedPDF,
    direction_speed_factor,
)
from wisar_env.prediction_config import RAY_FACTOR_MAX, RAY_FACTOR_MIN, PredictionConfig
from wisar_env.rays import _advance, wrap_rays
from wisar_env.terrain import HeightMap, Obstacles

__all__ = [
    "Curves",
    "IsoprobabilityModel",
    "PredictionConfig",
    "contour_polylines",
    "curve_fit_error",
    "density_grid",
    "location_moments",
    "points_in_contours",
    "points_in_union",
    "ray_speed_factors",
    "rays_for_error",
    "resample_curves",
    "wrap_rays",
]

TWO_PI = 2.0 * math.pi


def ray_speed_factors(
    n_rays: int, jitter_3sigma: float, rng: np.random.Generator
) -> NDArray[np.float64]:
    """(N,) per-ray contour-speed factors: ``1 + (j / 3) z``, ``z`` standard normal, clipped to
    [0.5, 1.5] (``PredictionConfig.ray_speed_jitter_3sigma`` = ``j``: three standard
    deviations). Draws ``n_rays`` normals from ``rng``; ``j = 0`` gives ones."""
    z = rng.standard_normal(int(n_rays))
    return np.clip(1.0 + (float(jitter_3sigma) / 3.0) * z, RAY_FACTOR_MIN, RAY_FACTOR_MAX)


def location_moments(
    mean_speed_mps: ArrayLike, std_speed_mps: ArrayLike, t_s: ArrayLike, r0_m: ArrayLike = 0.0
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Eqs. (1)-(4) of [M11]: mean and std of ``r = r0 + v t`` along a ray.

    Returns:
        ``(mu_r, sigma_r)`` in m, broadcast over the inputs.
    """
    t = np.asarray(t_s, dtype=np.float64)
    mu = np.asarray(mean_speed_mps, dtype=np.float64) * t + np.asarray(r0_m, dtype=np.float64)
    return mu, np.abs(t) * np.asarray(std_speed_mps, dtype=np.float64)


@dataclass(frozen=True, slots=True, eq=False)
class IsoprobabilityModel:
    """Builds, propagates and relocates isoprobability curves ([M11] §III).

    Attributes:
        heightmap: terrain for the slope law.
        contour_speeds_mps: (K,) nominal contour speeds ``V_k`` (Table III), m/s.
        max_speed_mps: ``V_max`` for clues of unknown drop time, m/s.
        slope_law: Eq. (6) parameters.
        direction: likely-direction prior of Eq. (8), or None.
        obstacles: obstacles known to the search team (rays wrap around all of them).
        config: construction settings.
        ray_speed_factors: optional (N,) factors multiplying every contour speed of ray ``i``
            (:func:`ray_speed_factors`; None: all 1). They follow the ray index, so they are
            kept through propagations and relocations (which keep the rays).
    """

    heightmap: HeightMap
    contour_speeds_mps: NDArray[np.float64]
    max_speed_mps: float
    slope_law: SlopeSpeedLaw = field(default_factory=SlopeSpeedLaw)
    direction: DirectionPrior | None = None
    obstacles: Obstacles | None = None
    config: PredictionConfig = field(default_factory=PredictionConfig)
    ray_speed_factors: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        speeds = np.array(self.contour_speeds_mps, dtype=np.float64)
        if speeds.shape != (len(self.config.levels),):
            raise ValueError(
                f"contour_speeds_mps must have one speed per level ({len(self.config.levels)}), "
                f"got shape {speeds.shape}"
            )
        if not np.all(np.isfinite(speeds)) or np.any(speeds < 0) or np.any(np.diff(speeds) < 0):
            raise ValueError(f"contour_speeds_mps must be finite, >= 0, non-decreasing: {speeds}")
        if not (math.isfinite(self.max_speed_mps) and self.max_speed_mps > 0):
            raise ValueError(f"max_speed_mps must be > 0, got {self.max_speed_mps}")
        speeds.setflags(write=False)
        object.__setattr__(self, "contour_speeds_mps", speeds)
        if self.ray_speed_factors is not None:
            f = np.array(self.ray_speed_factors, dtype=np.float64)
            if f.ndim != 1 or not np.all(np.isfinite(f)) or np.any(f <= 0):
                raise ValueError(
                    f"ray_speed_factors must be a (N,) array of finite factors > 0, got {f}"
                )
            f.setflags(write=False)
            object.__setattr__(self, "ray_speed_factors", f)

    @classmethod
    def from_profile(
        cls,
        heightmap: HeightMap,
        profile: LostPersonProfile,
        config: PredictionConfig | None = None,
        *,
        obstacles: Obstacles | None = None,
        contour_speeds_mps: ArrayLike | None = None,
    ) -> IsoprobabilityModel:
        """Model for a peer-group profile; explicit contour speeds override the PDF's."""
        cfg = config or PredictionConfig()
        pdf: SpeedPDF = profile.speed_pdf
        speeds = (
            pdf.contour_speeds(cfg.levels) if contour_speeds_mps is None else contour_speeds_mps
        )
        return cls(
            heightmap=heightmap,
            contour_speeds_mps=np.asarray(speeds, dtype=np.float64),
            max_speed_mps=pdf.max_speed_mps,
            slope_law=profile.slope_law,
            direction=profile.direction,
            obstacles=obstacles,
            config=cfg,
        )

    def with_obstacles(self, obstacles: Obstacles | None) -> IsoprobabilityModel:
        """The same model wrapping around a new set of known obstacles."""
        return replace(self, obstacles=obstacles)

    def rewrap(self, curves: Curves) -> Curves:
        """The same control points re-placed around this model's obstacles (e.g. one just
        discovered); arc lengths are unchanged."""
        return replace(
            curves,
            points_m=wrap_rays(
                curves.origin_m, curves.ray_angles_rad, curves.arc_m, self.obstacles
            ),
        )

    def ray_angles(self, rng: np.random.Generator | None = None) -> NDArray[np.float64]:
        """(N,) ray directions: ``offset + 2 pi j / N``; random offset when configured so."""
        offset = self.config.ray_offset_rad
        if offset is None:
            if rng is None:
                raise ValueError("ray_offset_rad is None (random), so an rng is required")
            offset = float(rng.uniform(0.0, TWO_PI / self.config.n_rays))
        return offset + TWO_PI * np.arange(self.config.n_rays) / self.config.n_rays

    def _speeds(self, angles: NDArray[np.float64]) -> NDArray[np.float64]:
        """(N, K) per-ray contour speeds, scaled by Eq. (8) (and the per-ray factors)."""
        speeds = (
            direction_speed_factor(angles, self.direction)[:, None]
            * self.contour_speeds_mps[None, :]
        )
        f = self.ray_speed_factors
        if f is None:
            return speeds
        if f.shape != angles.shape:
            raise ValueError(
                f"ray_speed_factors has {f.shape[0]} factors for {angles.shape[0]} rays"
            )
        return speeds * f[:, None]

    def _step(
        self,
        origin: NDArray[np.float64],
        angles: NDArray[np.float64],
        arc0: NDArray[np.float64],
        dt_s: float,
    ) -> tuple[NDArray[np.float64], NDArray[np.bool_], NDArray[np.int64]]:
        """Advance every control point by ``dt_s`` from arc lengths ``arc0`` (N, K).

        Every point moves at its nominal speed scaled by the slope ahead of it: a point held
        by an impassable slope in an earlier update starts afresh (Step 4 of [M11] ends that
        update's iteration only).
        """
        u = np.stack([np.cos(angles), np.sin(angles)], axis=-1)
        n, k = arc0.shape
        speeds = self._speeds(angles).reshape(-1)
        if not arc0.any():  # from the origin: one height profile per ray
            starts = np.broadcast_to(origin, (n, 2))
            dirs = u
            profile_of = np.repeat(np.arange(n), k)
        else:  # from each control point's previous position
            starts = (origin + arc0[..., None] * u[:, None, :]).reshape(-1, 2)
            dirs = np.repeat(u, k, axis=0)
            profile_of = np.arange(n * k)
        dist, stop, iters = _advance(
            self.heightmap, starts, dirs, profile_of, speeds, dt_s, self.slope_law, self.config
        )
        arc = arc0 + dist.reshape(n, k)
        # A faster walker on the same ray is never behind a slower one: keep contours nested.
        arc = np.maximum.accumulate(arc, axis=1)
        return arc, stop.reshape(n, k), iters.reshape(n, k)

    def _snapshot(
        self,
        origin: NDArray[np.float64],
        origin_time_s: float,
        t_s: float,
        angles: NDArray[np.float64],
        arc: NDArray[np.float64],
        stopped: NDArray[np.bool_],
        iters: NDArray[np.int64],
    ) -> Curves:
        return Curves(
            origin_m=origin,
            origin_time_s=float(origin_time_s),
            time_s=float(t_s),
            ray_angles_rad=angles,
            levels=np.asarray(self.config.levels, dtype=np.float64),
            arc_m=arc,
            stopped=stopped,
            iterations=iters,
            points_m=wrap_rays(origin, angles, arc, self.obstacles),
        )

    def build(
        self,
        origin_m: ArrayLike,
        t_s: float,
        *,
        origin_time_s: float = 0.0,
        rng: np.random.Generator | None = None,
        ray_angles_rad: ArrayLike | None = None,
    ) -> Curves:
        """Construct the curves from scratch at time ``t_s`` (Steps 1-6 from the origin).

        Args:
            origin_m: (2,) LKP or clue position, m.
            t_s: snapshot time, s (>= ``origin_time_s``).
            origin_time_s: time the person was at the origin, s.
            rng: draws the ray offset when ``config.ray_offset_rad`` is None.
            ray_angles_rad: explicit (N,) ray directions (overrides the config's).

        Raises:
            ValueError: if ``origin_m`` is not a finite (2,) point or ``t_s < origin_time_s``.
        """
        origin = _point("origin_m", origin_m)
        if not (math.isfinite(t_s) and math.isfinite(origin_time_s)) or t_s < origin_time_s:
            raise ValueError(f"t_s={t_s} must be finite and >= origin_time_s={origin_time_s}")
        angles = (
            self.ray_angles(rng)
            if ray_angles_rad is None
            else np.asarray(ray_angles_rad, dtype=np.float64)
        )
        zeros = np.zeros((angles.shape[0], len(self.config.levels)))
        arc, stopped, iters = self._step(origin, angles, zeros, t_s - origin_time_s)
        return self._snapshot(origin, origin_time_s, t_s, angles, arc, stopped, iters)

    def propagate(self, curves: Curves, t_s: float) -> Curves:
        """Advance the curves to ``t_s`` (§III-B: iterate only over the added distance).

        Each control point starts from its previous position and covers the added distance
        with the slope of the terrain ahead of it; a point stopped by an impassable slope in
        an earlier update is not held for good.

        Raises:
            ValueError: if ``t_s`` is earlier than the snapshot.
        """
        if not math.isfinite(t_s) or t_s < curves.time_s:
            raise ValueError(f"t_s={t_s} must be finite and >= curves.time_s={curves.time_s}")
        arc, stopped, iters = self._step(
            curves.origin_m,
            curves.ray_angles_rad,
            curves.arc_m,
            t_s - curves.time_s,
        )
        return self._snapshot(
            curves.origin_m, curves.origin_time_s, t_s, curves.ray_angles_rad, arc, stopped, iters
        )

    def clue_time(
        self, curves: Curves, clue_m: ArrayLike, *, lkp_m: ArrayLike | None = None
    ) -> float:
        """``T_d,est`` of §III-D: the earliest time the person could have dropped the clue.

        Straight line from the current origin at ``V_max`` ([M11]); with ``lkp_m`` (the
        original LKP, where the person was at t = 0) also from there, and the earlier of the
        two is taken. The paper argues that a clue found nearer the LKP gets a larger
        ``T_rem``, so the 100 % curve still holds the person whatever order the clues are
        found in; measured from the latest origin alone that fails when an older clue is found
        after a newer one (its estimate lands after the newer clue's). Never later than the
        snapshot.
        """
        c = _point("clue_m", clue_m)
        t = curves.origin_time_s + float(np.linalg.norm(c - curves.origin_m)) / self.max_speed_mps
        if lkp_m is not None:
            t = min(t, float(np.linalg.norm(c - _point("lkp_m", lkp_m))) / self.max_speed_mps)
        return min(t, curves.time_s)

    def relocate(
        self,
        curves: Curves,
        clue_m: ArrayLike,
        t_s: float,
        *,
        drop_time_s: float | None = None,
        lkp_m: ArrayLike | None = None,
    ) -> Curves:
        """Rebuild the curves from a clue found at ``t_s`` (§III-D of [M11], Fig. 6).

        With a known drop time the curves restart from the clue with the time since the drop;
        without one, ``T_rem = t_s - T_d,est`` (see :meth:`clue_time`, which ``lkp_m`` is
        passed to). The ray directions are kept.
        """
        now = replace(curves, time_s=float(t_s)) if t_s > curves.time_s else curves
        t_drop = (
            self.clue_time(now, clue_m, lkp_m=lkp_m) if drop_time_s is None else float(drop_time_s)
        )
        if not math.isfinite(t_drop) or t_drop > t_s:
            raise ValueError(f"drop_time_s={drop_time_s} must be finite and <= t_s={t_s}")
        return self.build(clue_m, t_s, origin_time_s=t_drop, ray_angles_rad=curves.ray_angles_rad)

    def relocate_uncertain(
        self, curves: Curves, clue_m: ArrayLike, t_s: float, *, drop_time_s: float | None = None
    ) -> tuple[Curves, Curves]:
        """A clue that may not be the person's: both hypotheses (§III-D).

        Returns:
            ``(not_theirs, theirs)``: the old curves propagated to ``t_s`` and the relocated
            ones. Their union (:func:`points_in_union`) is the conservative prediction.
        """
        return self.propagate(curves, t_s), self.relocate(
            curves, clue_m, t_s, drop_time_s=drop_time_s
        )

    def control_points(
        self,
        t_s: float,
        origin_m: ArrayLike = (0.0, 0.0),
        *,
        rng: np.random.Generator | None = None,
    ) -> NDArray[np.float64]:
        """(N, K, 2) control points at time ``t_s`` for a person at ``origin_m`` at t = 0, m."""
        return self.build(origin_m, t_s, rng=rng).points_m


def _point(name: str, value: ArrayLike) -> NDArray[np.float64]:
    p = np.asarray(value, dtype=np.float64)
    if p.shape != (2,) or not np.all(np.isfinite(p)):
        raise ValueError(f"{name} must be a finite (x, y) point, got {value!r}")
    return p


def rays_for_error(
    model: IsoprobabilityModel,
    origin_m: ArrayLike,
    t_s: float,
    max_error_m: float,
    *,
    rng: np.random.Generator,
    candidates: Sequence[int] = (3, 5, 8, 10, 12, 15, 20, 25, 30, 40, 60, 90, 120, 180, 360),
    n_offsets: int = 8,
    n_reference: int = 360,
) -> int:
    """Smallest ray count whose worst total curve-fit error stays within ``max_error_m``.

    For each candidate count, curves are built at ``t_s`` with ``n_offsets`` random ray-set
    offsets; the error (summed over contours) is compared with the 360-ray reference (§V-A).

    Returns:
        The first candidate meeting the threshold, else the largest candidate.
    """
    ref_model = replace(model, config=replace(model.config, n_rays=n_reference, ray_offset_rad=0.0))
    ref = ref_model.build(origin_m, t_s)
    for n in candidates:
        m = replace(model, config=replace(model.config, n_rays=int(n), ray_offset_rad=None))
        worst = max(
            float(curve_fit_error(m.build(origin_m, t_s, rng=rng), ref).sum())
            for _ in range(n_offsets)
        )
        if worst <= max_error_m:
            return int(n)
    return int(candidates[-1])
