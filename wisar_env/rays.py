"""Control points on their rays ([M11] §III-B): how far each one gets, and where it lies.

:func:`_advance` is Steps 1-6: the distance a point covers along its ray at its nominal speed,
scaled by the average terrain slope ahead (Eqs. (5)-(7)). :func:`wrap_rays` places points at
their arc lengths on rays bent around known circular obstacles (§III-B.2). Both are used by
:class:`~wisar_env.prediction.IsoprobabilityModel` (and re-exported by
:mod:`wisar_env.prediction`); everything is vectorised, float64.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wisar_env.lost_person import SlopeSpeedLaw, slope_speed_factor
from wisar_env.prediction_config import PredictionConfig
from wisar_env.terrain import HeightMap, Obstacles

__all__ = ["wrap_rays"]


def _advance(
    heightmap: HeightMap,
    starts_m: NDArray[np.float64],
    dirs: NDArray[np.float64],
    profile_of: NDArray[np.int64],
    speeds_mps: NDArray[np.float64],
    dt_s: float | NDArray[np.float64],
    law: SlopeSpeedLaw,
    cfg: PredictionConfig,
) -> tuple[NDArray[np.float64], NDArray[np.bool_], NDArray[np.int64]]:
    """Steps 1-6 of [M11] §III-B for many control points at once.

    Each point travels from its profile's start along its unit direction for ``dt_s`` at its
    nominal speed; the average slope (least squares, Eq. (5)) of the heights sampled every
    ``spacing`` metres along the segment scales the speed by Eq. (6); iterate until Eq. (7)
    holds. A point whose slope is impassable stays at its current estimate and is flagged
    stopped for this update only.

    Points that share a start and direction (all contours of a ray when building from the
    origin) share one height profile. The profile is sampled once, as far as any point could
    reach, and prefix sums make each iteration's regression O(1) per point.

    Args:
        starts_m: (P, 2) profile starts.
        dirs: (P, 2) unit directions of the profiles.
        profile_of: (A,) profile index of each control point: sorted, every profile used.
        speeds_mps: (A,) nominal speeds (direction factor already applied).
        dt_s: Time to advance, s: one for all points or (A,) per point.

    Returns:
        ``(distance_m, stopped, iterations)``, each (A,).
    """
    spacing = cfg.slope_sample_spacing_m or heightmap.cell_size_m
    dt = np.broadcast_to(np.asarray(dt_s, dtype=np.float64), speeds_mps.shape)
    est = speeds_mps * dt
    dist = est.copy()
    stopped = np.zeros(est.shape, dtype=bool)
    iters = np.zeros(est.shape, dtype=np.int64)
    active = np.flatnonzero(est > 0.0)
    if active.size == 0:
        return dist, stopped, iters
    # Ragged height profiles: profile p holds samples j = 0..c_p - 1 at r_j = j * spacing,
    # as far as its fastest point could reach; stored flat from offset off[p].
    q_top = max(1.0, law.q_max_incline, law.q_max_decline)
    first = np.flatnonzero(np.concatenate(([True], profile_of[1:] != profile_of[:-1])))
    reach = np.maximum.reduceat(q_top * est, first)
    count = np.floor(reach / spacing).astype(np.int64) + 2
    off = np.concatenate([[0], np.cumsum(count)[:-1]])
    owner = np.repeat(np.arange(count.shape[0]), count)
    j = (np.arange(owner.shape[0]) - off[owner]).astype(np.float64)
    pts = starts_m[owner] + (j * spacing)[:, None] * dirs[owner]
    h = heightmap.sample(pts)
    # prefix sums per profile (rows of a padded array), so a profile's regression does not
    # depend on the profiles stored before it (the batched core concatenates searches)
    width = int(count.max()) + 1
    h2 = np.zeros((count.shape[0], width))
    hj2 = np.zeros((count.shape[0], width))
    col = j.astype(np.int64) + 1
    h2[owner, col] = h
    hj2[owner, col] = h * j
    cs0 = np.cumsum(h2, axis=1).ravel()
    cs1 = np.cumsum(hj2, axis=1).ravel()
    off = np.arange(count.shape[0]) * width  # start of each profile's row in the flat sums
    tol = cfg.max_change_pct / 100.0
    # Work on the still-active points only (compressed arrays).
    idx = active
    d = est[idx]
    v = speeds_mps[idx] * dt[idx]
    lo = off[profile_of[idx]]
    cap = (count[profile_of[idx]] - 1).astype(np.float64)
    prev_n = np.full(idx.shape, -1.0)  # sample counts of d and f on the previous pass
    prev_fn = np.full(idx.shape, -1.0)
    for it in range(cfg.max_iterations):
        if idx.size == 0:
            break
        nf = np.minimum(np.floor(d / spacing), cap)
        short = nf < 1.0
        nf = np.maximum(nf, 1.0)
        hi = lo + nf.astype(np.int64) + 1
        # Least squares over samples j = 0..n at r_j = j * spacing (Eq. (5)):
        # b = sum (j - n/2) h_j / (spacing * n (n + 1) (n + 2) / 12)
        b = ((cs1[hi] - cs1[lo]) - 0.5 * nf * (cs0[hi] - cs0[lo])) * (
            12.0 / (nf * (nf + 1.0) * (nf + 2.0) * spacing)
        )
        if short.any():  # shorter than one spacing: the two end points
            i_s = np.flatnonzero(short)
            ps = starts_m[profile_of[idx[i_s]]] + d[i_s, None] * dirs[profile_of[idx[i_s]]]
            b[i_s] = (heightmap.sample(ps) - h2.ravel()[lo[i_s] + 1]) / d[i_s]
        q = slope_speed_factor(np.arctan(b), law)  # Eq. (6); 0 where impassable
        blocked = q == 0.0
        f = v * q
        new = 0.5 * (f + d) if it >= cfg.relax_after else f
        conv = np.abs(new - d) <= tol * d
        # f depends on d only through the sample count n = floor(d / spacing); if f has the
        # same count it is an exact fixed point: the next pass of Steps 2-6 would return f
        # unchanged, so accept it now and count that confirming pass.
        fn = np.minimum(np.floor(f / spacing), cap)
        exact = ~short & ~conv & (fn == nf)
        # Two adjacent sample counts that send the estimate to each other hold no fixed
        # point: settle where the count switches (the limit of ever smaller relaxed steps).
        cycle = ~short & ~conv & ~exact & (fn == prev_n) & (prev_fn == nf) & (np.abs(fn - nf) == 1)
        done = blocked | conv | exact | cycle
        switch = np.maximum(nf, fn) * spacing
        out = np.where(blocked, d, np.where(exact, f, np.where(cycle, switch, new)))
        dist[idx[done]] = out[done]
        iters[idx[done]] = np.minimum(it + 1 + (exact & ~blocked)[done], cfg.max_iterations)
        stopped[idx[blocked]] = True
        keep = ~done
        idx, d, v, lo, cap = idx[keep], new[keep], v[keep], lo[keep], cap[keep]
        prev_n, prev_fn = nf[keep], fn[keep]
    dist[idx] = d
    iters[idx] = cfg.max_iterations
    return dist, stopped, iters


def wrap_rays(
    origin_m: ArrayLike,
    ray_angles_rad: ArrayLike,
    arc_m: ArrayLike,
    obstacles: Obstacles | None,
) -> NDArray[np.float64]:
    """Place control points on rays wrapped around circular obstacles (§III-B.2 of [M11]).

    A ray that meets a circle follows its boundary along the shorter (minor) arc from the entry
    to the exit point, then carries on in its direction. Arc lengths are preserved: the ray is
    bent, not stretched, so a control point at arc length ``s`` stays at ``s``. Obstacles are
    met in order along each ray; the origin must lie outside all of them.

    Args:
        origin_m: (2,) ray origin.
        ray_angles_rad: (N,) directions.
        arc_m: (N, K) arc lengths, m (>= 0).
        obstacles: circles to wrap around (all of them are used), or None.

    Returns:
        (N, K, 2) positions, m.
    """
    o = np.asarray(origin_m, dtype=np.float64)
    ang = np.asarray(ray_angles_rad, dtype=np.float64)
    s = np.asarray(arc_m, dtype=np.float64)
    u = np.stack([np.cos(ang), np.sin(ang)], axis=-1)  # (N, 2)
    if obstacles is None or len(obstacles) == 0:
        return o + s[..., None] * u[:, None, :]
    w = obstacles.centers_m[None, :, :] - o  # (1, m, 2)
    proj = (w * u[:, None, :]).sum(-1)  # (N, m)
    perp = u[:, None, 0] * w[..., 1] - u[:, None, 1] * w[..., 0]  # >0: centre left of ray
    r = obstacles.radii_m[None, :]
    half = np.sqrt(np.maximum(r * r - perp * perp, 0.0))
    hit = (np.abs(perp) < r) & (proj + half > 0.0)
    n_loop = int(hit.sum(axis=1).max())
    if n_loop == 0:
        return o + s[..., None] * u[:, None, :]
    s_in = np.where(hit, proj - half, np.inf)
    order = np.argsort(s_in, axis=1)
    s_in = np.where(hit, s_in, 0.0)
    rows = np.arange(ang.shape[0])[:, None]
    s_in, half, perp, hit = (a[rows, order] for a in (s_in, half, perp, hit))
    radius = np.broadcast_to(r, order.shape)[rows, order]
    centers = obstacles.centers_m[order]  # (N, m, 2)
    central = 2.0 * np.arcsin(np.clip(half / radius, 0.0, 1.0))  # minor-arc angle
    arc_len = radius * central
    # The minor arc lies on the side of the chord away from the centre: for a centre on the
    # ray's left it runs counter-clockwise about the centre from the entry point (passing on
    # the ray's right), and clockwise for a centre on the right.
    sense = np.where(perp >= 0.0, 1.0, -1.0)

    line = s.copy()  # straight-line coordinate of each point after the lag so far
    out = o + line[..., None] * u[:, None, :]
    placed = np.zeros(s.shape, dtype=bool)
    for i in range(n_loop):
        si = s_in[:, i : i + 1]
        on_arc = ~placed & hit[:, i : i + 1] & (line > si) & (line - si < arc_len[:, i : i + 1])
        entry = o + si[..., None] * u[:, None, :]  # (N, 1, 2)
        c = centers[:, i : i + 1, :]
        psi0 = np.arctan2(entry[..., 1] - c[..., 1], entry[..., 0] - c[..., 0])
        psi = psi0 + sense[:, i : i + 1] * (line - si) / radius[:, i : i + 1]
        ri = radius[:, i : i + 1, None]
        arc_pts = c + ri * np.stack([np.cos(psi), np.sin(psi)], axis=-1)
        out = np.where(on_arc[..., None], arc_pts, out)
        placed |= on_arc
        passed = ~placed & hit[:, i : i + 1] & (line >= si + arc_len[:, i : i + 1])
        lag = arc_len[:, i : i + 1] - 2.0 * half[:, i : i + 1]
        line = np.where(passed, line - lag, line)
        straight = o + line[..., None] * u[:, None, :]
        out = np.where((~placed)[..., None], straight, out)
    return out
