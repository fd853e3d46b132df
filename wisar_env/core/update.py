"""The prediction updates of a step, for the searches that need one (the batched core).

:func:`propagate_batch` (the scheduled propagations) and :func:`relocate_batch` (one found
clue each) gather their searches into one array call (:mod:`wisar_env.core.predict`) and
write the results back; :func:`update_search` does one search's re-wrap, relocations and
propagation with :class:`~wisar_env.prediction.IsoprobabilityModel` (several clues found in one
step, rare), as the scalar reference does. :func:`coverage_density` refills the coverage
term's density of the searches whose curves changed. All write into ``arrays``, the fresh
copies of a state's curve fields (:func:`wisar_env.core.step.step`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from wisar_env.contours import Curves, resample_curves
from wisar_env.core.params import CoreParams
from wisar_env.core.predict import build_many, clue_times, propagate_many, resample_many
from wisar_env.core.state import write_curves

__all__ = [
    "coverage_density", "curves_from", "levels_of", "propagate_batch", "relocate_batch",
    "update_search",
]  # fmt: skip

F64 = NDArray[np.float64]
B8 = NDArray[np.bool_]


def levels_of(params: CoreParams) -> F64:
    """(K,) the cumulative levels of the curves."""
    return np.asarray(params.config.prediction.levels, dtype=np.float64)


def coverage_density(
    params: CoreParams, arrays: dict[str, Any], idx: NDArray[np.intp], density: F64
) -> F64:
    """``density`` with the searches ``idx`` set to the coverage density of their curves
    (returned as is, (B, 0, 0), when the coverage term is off)."""
    grid = params.coverage
    if grid is None:
        return density
    if density.shape[1:] != grid.shape:
        density = np.zeros((arrays["arc_m"].shape[0], *grid.shape))
    levels = levels_of(params)
    for b in idx:  # one density fill per changed search (bounded by B)
        density[b] = grid.density(curves_from(arrays, int(b), levels))
    return density


def _next_propagation(params: CoreParams, t1: F64) -> F64:
    """(G,) the first multiple of the period after ``t1`` (as the reference)."""
    period, t_hs = params.config.episode.propagation_period_s, params.config.target.head_start_s
    k = np.floor((t1 + 1e-9 - t_hs) / period) + 1
    for _ in range(3):  # at most once or twice (rounding)
        k = np.where(t_hs + k * period <= t1 + 1e-9, k + 1, k)
    return np.asarray(t_hs + k * period)


def _store(params: CoreParams, arrays: dict[str, Any], idx: NDArray[np.intp], t1: F64,
           new: tuple[F64, B8, NDArray[np.int64], F64]) -> None:  # fmt: skip
    arc, stopped, iters, points = new
    arrays["arc_m"][idx] = arc
    arrays["stopped"][idx] = stopped
    arrays["iterations"][idx] = iters
    arrays["points_m"][idx] = points
    arrays["curve_time_s"][idx] = t1
    arrays["version"][idx] += 1
    arrays["curve_obs_m"][idx] = resample_many(
        points, arrays["ray_angles_rad"][idx], params.config.observation.n_obs_rays
    )


def propagate_batch(
    params: CoreParams,
    arrays: dict[str, Any],
    idx: NDArray[np.intp],
    t1: F64,
    known: B8,
    terrain: NDArray[np.int64],
) -> None:
    """Propagate the curves of the searches ``idx`` to ``t1`` in one call, in place (each
    search on its ``terrain`` (B,))."""
    t = t1[idx]
    new = propagate_many(
        params, arrays["origin_m"][idx], arrays["ray_angles_rad"][idx], arrays["arc_m"][idx],
        t - arrays["curve_time_s"][idx], known[idx], terrain[idx],
    )  # fmt: skip
    _store(params, arrays, idx, t, new)
    arrays["next_prop_s"][idx] = _next_propagation(params, t)


def relocate_batch(
    params: CoreParams, arrays: dict[str, Any], idx: NDArray[np.intp], t1: F64, known: B8,
    new_clue: B8, clue_m: F64, clue_t: F64, due: B8, terrain: NDArray[np.int64],
) -> None:  # fmt: skip
    """Relocate the curves of the searches ``idx`` (one clue found each) to that clue
    (§III-D, as ``IsoprobabilityModel.relocate``), in one call, in place."""
    t = t1[idx]
    ci = new_clue[idx].argmax(axis=1)
    xy = clue_m[idx, ci]
    if params.config.episode.clue_drop_time_known:
        t_drop = clue_t[idx, ci]
    else:
        t_drop = clue_times(params, arrays["origin_m"][idx], arrays["origin_time_s"][idx],
                            arrays["curve_time_s"][idx], xy, t)  # fmt: skip
    new = build_many(params, xy, arrays["ray_angles_rad"][idx], t - t_drop, known[idx],
                     terrain[idx])  # fmt: skip
    arrays["origin_m"][idx] = xy
    arrays["origin_time_s"][idx] = t_drop
    _store(params, arrays, idx, t, new)
    arrays["last_clue_m"][idx] = xy
    d = due[idx]
    arrays["next_prop_s"][idx[d]] = _next_propagation(params, t[d])


def update_search(
    params: CoreParams, arrays: dict[str, Any], b: int, known: B8, disc: B8,
    clue_m: F64, clue_t: F64, clues: NDArray[np.intp], clue_first: F64, t1: float,
    terrain: int,
) -> None:  # fmt: skip
    """Search ``b``'s re-wrap, relocations and propagation (as the reference's
    ``update_search``) on its terrain, written into ``arrays`` in place."""
    cfg = params.config
    version = arrays["version"]
    curves = curves_from(arrays, b, levels_of(params))
    model = params.model_for(known, terrain)
    before = int(version[b])
    if disc.any():
        curves = model.rewrap(curves)
        version[b] += 1
    if clues.size:
        order = np.argsort(clue_first[clues], kind="stable")
        for i in clues[order]:
            drop = float(clue_t[i]) if cfg.episode.clue_drop_time_known else None
            curves = model.relocate(curves, clue_m[i], t1, drop_time_s=drop, lkp_m=params.lkp_m)
            version[b] += 1
        arrays["last_clue_m"][b] = clue_m[clues[order[-1]]]
    nxt = arrays["next_prop_s"]
    if t1 >= float(nxt[b]) - 1e-9:
        if not clues.size:
            curves = model.propagate(curves, t1)
            version[b] += 1
        period, t_hs = cfg.episode.propagation_period_s, cfg.target.head_start_s
        k = math.floor((t1 + 1e-9 - t_hs) / period) + 1
        while t_hs + k * period <= t1 + 1e-9:
            k += 1
        nxt[b] = t_hs + k * period
    if int(version[b]) != before:
        write_curves(arrays, b, curves)
        arrays["curve_obs_m"][b] = resample_curves(curves, cfg.observation.n_obs_rays)


def curves_from(arrays: dict[str, Any], b: int, levels: F64) -> Curves:
    return Curves(
        origin_m=arrays["origin_m"][b].copy(), origin_time_s=float(arrays["origin_time_s"][b]),
        time_s=float(arrays["curve_time_s"][b]), ray_angles_rad=arrays["ray_angles_rad"][b].copy(),
        levels=levels, arc_m=arrays["arc_m"][b].copy(), stopped=arrays["stopped"][b].copy(),
        iterations=arrays["iterations"][b].copy(), points_m=arrays["points_m"][b].copy(),
    )  # fmt: skip
