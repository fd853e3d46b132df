"""Curve propagation of many searches in one call (the batched core).

:func:`propagate_many` is :meth:`wisar_env.prediction.IsoprobabilityModel.propagate` for ``G``
searches at once: every control point of every search goes through one call of the Steps 1-6
kernel (:func:`wisar_env.rays.advance_points`, where each point's result is independent of
the others), then :func:`wrap_rays_many` bends the rays around each search's known obstacles
(the kernel :func:`wisar_env.rays.wrap_points`) and :func:`resample_many` gives the
observation samples. The kernels are the ones the one-search model runs; search ``g``'s
result equals the one-search call (tested).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from wisar_env._jit import arg
from wisar_env.contours import _second_derivative_operator, spline_samples
from wisar_env.core.params import CoreParams
from wisar_env.lost_person import direction_speed_factor
from wisar_env.rays import _advance, wrap_points

__all__ = ["build_many", "clue_times", "propagate_many", "resample_many", "wrap_rays_many"]

F64 = NDArray[np.float64]


def wrap_rays_many(origin: F64, angles: F64, arc: F64, centers: F64, radii: F64,
                   known: NDArray[np.bool_]) -> F64:  # fmt: skip
    """:func:`wisar_env.prediction.wrap_rays` with a leading axis: (G, N, K, 2) positions
    for origins (G, 2), angles (G, N), arcs (G, N, K), around the obstacles ``known`` (G, m)
    (the kernel :func:`wisar_env.rays.wrap_points`)."""
    arc = arg(arc)
    out = np.empty((*arc.shape, 2))
    wrap_points(arg(origin), arg(angles), arc, arg(centers).reshape(-1, 2), arg(radii),
                arg(known, np.bool_), out)  # fmt: skip
    return out


def _advance_rays(
    params: CoreParams, origin: F64, angles: F64, arc0: F64 | float, starts: F64, dirs: F64,
    profile_of: NDArray[np.int64], dt: F64, profile_terrain: NDArray[np.int64],
    known: NDArray[np.bool_], factor: F64 | None,
) -> tuple[F64, NDArray[np.bool_], NDArray[np.int64], F64]:  # fmt: skip
    """Steps 1-6 for every control point of ``G`` searches (its profile's start, direction,
    time and terrain given; each ray's speeds times ``factor`` (G, N) unless None: ones, the
    state's factors without jitter, change nothing), the arcs kept non-decreasing outwards,
    then the wrapping."""
    model = params.model
    g, n = angles.shape
    k = model.contour_speeds_mps.shape[0]
    speeds = direction_speed_factor(angles, model.direction)[..., None] * model.contour_speeds_mps
    if factor is not None:
        speeds = speeds * factor[..., None]
    dist, stop, iters = _advance(
        model.heightmap, starts, dirs, profile_of, speeds.reshape(-1), dt, model.slope_law,
        model.config, (params.heights, profile_terrain),
    )  # fmt: skip
    arc = np.maximum.accumulate(arc0 + dist.reshape(g, n, k), axis=2)
    points = wrap_rays_many(origin, angles, arc, params.centers_m, params.radii_m, known)
    return arc, stop.reshape(g, n, k), iters.reshape(g, n, k), points


def propagate_many(
    params: CoreParams, origin: F64, angles: F64, arc0: F64, dt_s: F64, known: NDArray[np.bool_],
    terrain: NDArray[np.int64], factor: F64 | None = None,
) -> tuple[F64, NDArray[np.bool_], NDArray[np.int64], F64]:  # fmt: skip
    """Advance the curves of ``G`` searches by ``dt_s`` (G,) (§III-B of [M11]).

    Args:
        params: The scenario (its model's speeds, slope law and settings).
        origin, angles, arc0: (G, 2), (G, N), (G, N, K) the curves now (every search with
            some non-zero arc: a search still at its origin takes the one-search path).
        dt_s: (G,) time to add, s.
        known: (G, m) obstacles each search's team knows.
        terrain: (G,) each search's terrain in ``params.heights``.
        factor: (G, N) per-ray speed factors, or None (all 1).

    Returns:
        ``(arc, stopped, iterations, points)``: (G, N, K) and (G, N, K, 2).
    """
    g, n, k = arc0.shape
    u = np.stack([np.cos(angles), np.sin(angles)], axis=-1)  # (G, N, 2)
    starts = (origin[:, None, None, :] + arc0[..., None] * u[:, :, None, :]).reshape(-1, 2)
    dirs = np.repeat(u.reshape(-1, 2), k, axis=0)  # every control point its own profile
    return _advance_rays(params, origin, angles, arc0, starts, dirs, np.arange(g * n * k),
                         np.repeat(dt_s, n * k), np.repeat(terrain, n * k), known,
                         factor)  # fmt: skip


def build_many(
    params: CoreParams, origin: F64, angles: F64, elapsed_s: F64, known: NDArray[np.bool_],
    terrain: NDArray[np.int64], factor: F64 | None = None,
) -> tuple[F64, NDArray[np.bool_], NDArray[np.int64], F64]:  # fmt: skip
    """:meth:`~wisar_env.prediction.IsoprobabilityModel.build` for ``G`` searches: curves
    from origins (G, 2) along rays (G, N) after ``elapsed_s`` (G,) (Steps 1-6 from the
    origin, one height profile per ray), each on its terrain ``terrain`` (G,), each ray's
    speeds times ``factor`` (G, N) unless None.

    Returns:
        ``(arc, stopped, iterations, points)``: (G, N, K) and (G, N, K, 2).
    """
    g, n = angles.shape
    k = params.model.contour_speeds_mps.shape[0]
    u = np.stack([np.cos(angles), np.sin(angles)], axis=-1)  # (G, N, 2)
    return _advance_rays(params, origin, angles, 0.0, np.repeat(origin, n, axis=0),
                         u.reshape(-1, 2), np.repeat(np.arange(g * n), k),
                         np.repeat(elapsed_s, n * k), np.repeat(terrain, n), known,
                         factor)  # fmt: skip


def clue_times(params: CoreParams, origin: F64, origin_time_s: F64, curve_time_s: F64,
               clue_m: F64, t_s: F64) -> F64:  # fmt: skip
    """(G,) ``T_d,est`` of §III-D for clues (G, 2) found at ``t_s`` (G,), as
    :meth:`~wisar_env.prediction.IsoprobabilityModel.clue_time` on the curves advanced to
    ``t_s`` (with the original LKP)."""
    vmax = params.model.max_speed_mps
    d_o = np.hypot(clue_m[:, 0] - origin[:, 0], clue_m[:, 1] - origin[:, 1])
    d_l = np.hypot(clue_m[:, 0] - params.lkp_m[0], clue_m[:, 1] - params.lkp_m[1])
    t = np.minimum(origin_time_s + d_o / vmax, d_l / vmax)
    return np.asarray(np.minimum(t, np.maximum(curve_time_s, t_s)))


def resample_many(points: F64, angles: F64, n_obs: int) -> F64:
    """:func:`wisar_env.contours.resample_curves` for ``G`` searches: (G, R, K, 2) contour
    points at the absolute angles ``2 pi i / R`` (the kernel
    :func:`wisar_env.contours.spline_samples`)."""
    g, n, k, _ = points.shape
    out = np.empty((g, n_obs, k, 2))
    spline_samples(arg(points), arg(angles[:, 0]), _second_derivative_operator(n), n_obs, out)
    return out
