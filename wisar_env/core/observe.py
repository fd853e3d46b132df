"""Observations of ``B`` searches at once (the batched core).

:func:`observe_batch` is :func:`wisar_env.observations.observe` (see its table of slices and
scaling) with a leading batch axis: (B, n, D) float32, search ``b`` equal to ``observe`` on
that search.
(The rewards are :func:`wisar_env.rewards.team_reward`, which takes (B,) events.)
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from wisar_env.core.params import CoreParams
from wisar_env.core.state import SimState
from wisar_env.observations import ObservationLayout, global_state, nearest_teammates

__all__ = ["observe_batch", "team_state_batch"]

F64 = NDArray[np.float64]
F32 = NDArray[np.float32]


def _nearest(
    zp: NDArray[np.complex128], items: NDArray[np.complex128], radii: F64 | None,
    mask: NDArray[np.bool_] | None, count: int, out: F32,
) -> None:  # fmt: skip
    """Fill ``out`` (B, n, count, 3 or 4) with the nearest items (those in ``mask`` (B, m))
    to each point (B, n): rel x, rel y, [radius], present."""
    if items.shape[0] == 0 or count == 0:
        out[...] = 0.0
        return
    rel = items - zp[..., None]  # (B, n, m)
    dist = np.abs(rel) if radii is None else np.abs(rel) - radii
    if mask is not None:
        dist = np.where(mask[:, None, :], dist, np.inf)
    take = min(count, items.shape[0])
    order = dist.argmin(axis=-1)[..., None] if take == 1 else np.argsort(dist, axis=-1)[..., :take]
    sel = np.take_along_axis(rel, order, axis=-1)
    present = np.isfinite(np.take_along_axis(dist, order, axis=-1))
    out[..., :take, 0] = np.where(present, sel.real, 0.0)
    out[..., :take, 1] = np.where(present, sel.imag, 0.0)
    if radii is not None:
        out[..., :take, 2] = np.where(present, radii[order], 0.0)
    out[..., :take, -1] = present
    if take < count:
        out[..., take:, :] = 0.0


def observe_batch(params: CoreParams, layout: ObservationLayout, state: SimState) -> F32:
    """(B, n, D) float32 observations of every robot of every search."""
    sl, inv = layout.slices, 1.0 / layout.scale_m
    robots = state.robots_m
    nb, n = robots.shape[:2]
    rs = np.ascontiguousarray(robots * inv, dtype=np.float64)
    zp = rs.view(np.complex128)[..., 0]  # (B, n)
    out = np.empty((nb, n, layout.size), dtype=np.float32)
    out[..., sl["position"]] = (robots - layout.centre_m) / layout.half_size_m
    out[..., sl["velocity"]] = state.robot_vel_mps * (1.0 / layout.speed_mps)
    block = out[..., sl["curves"].start : sl["origin"].stop]
    pts = np.concatenate([state.curve_obs_m.reshape(nb, -1, 2), state.origin_m[:, None]], axis=1)
    pts = pts * inv
    rs32 = rs.astype(np.float32)
    np.subtract(pts[:, None, :, 0].astype(np.float32), rs32[..., 0:1], out=block[..., 0::2])
    np.subtract(pts[:, None, :, 1].astype(np.float32), rs32[..., 1:2], out=block[..., 1::2])
    if layout.n_obs_teammates is None:
        mates = out[..., sl["teammates"]].reshape(nb, n, n - 1, 2)
        np.subtract(rs32[:, layout._mates], rs32[:, :, None, :], out=mates)
    else:
        near = np.empty((nb, n, layout.n_obs_teammates, 3), dtype=np.float32)
        nearest_teammates(zp, layout.n_obs_teammates, near)
        out[..., sl["teammates"]] = near.reshape(nb, n, -1)
    cen = np.ascontiguousarray(params.centers_m * inv).view(np.complex128).ravel()
    n_o = layout.n_obs_obstacles
    obs_o = out[..., sl["obstacles"]].reshape(nb, n, n_o, 4)
    _nearest(zp, cen, params.radii_m * inv, state.known, n_o, obs_o)
    out[..., sl["obstacles"]] = obs_o.reshape(nb, n, 4 * n_o)
    shel = np.ascontiguousarray(params.shelters_m * inv).view(np.complex128).ravel()
    obs_s = out[..., sl["shelter"]].reshape(nb, n, 1, 3)
    _nearest(zp, shel, None, None, 1, obs_s)
    out[..., sl["shelter"]] = obs_s.reshape(nb, n, 3)
    t = state.t_s
    time = np.stack([
        (t - layout.head_start_s) / layout.time_limit_s,
        (state.next_prop_s - t) / layout.period_s,
        (t - state.origin_time_s) / layout.time_limit_s,
    ], axis=-1)  # fmt: skip
    out[..., sl["time"]] = time[:, None, :]
    c = sl["clues"]
    found = state.clue_found.sum(axis=1)
    out[..., c.start] = (found / 10.0)[:, None]
    any_found = found > 0
    rel = (np.nan_to_num(state.last_clue_m) * inv)[:, None, :] - rs
    out[..., c.start + 1 : c.start + 3] = np.where(any_found[:, None, None], rel, 0.0)
    out[..., c.stop - 1] = any_found[:, None]
    np.clip(out, -layout.clip, layout.clip, out=out)
    return out


def team_state_batch(params: CoreParams, layout: ObservationLayout, state: SimState) -> F32:
    """(B, S) float32 team states, search ``b`` equal to ``WisarEnv.state()`` on that search
    (:func:`wisar_env.observations.global_state` per search)."""
    nb = state.batch_size
    out = np.empty((nb, layout.state_size), dtype=np.float32)
    obst = np.zeros((params.radii_m.shape[0], 4))
    obst[:, :2], obst[:, 2] = params.centers_m, params.radii_m
    clues = np.zeros((params.max_clues, 3))
    for b in range(nb):  # one vector per search (B <= MAX_ENVS)
        obst[:, 3] = state.known[b]
        clues[:] = 0.0
        found = state.clue_found[b]
        clues[found, :2] = state.clue_m[b, found]
        clues[found, 2] = 1.0
        time = layout.time_features(float(state.t_s[b]), float(state.next_prop_s[b]),
                                    float(state.origin_time_s[b]))  # fmt: skip
        out[b] = global_state(layout, state.robots_m[b], state.robot_vel_mps[b],
                              state.curve_obs_m[b], state.origin_m[b], obst, params.shelters_m,
                              clues, time)  # fmt: skip
    return out
