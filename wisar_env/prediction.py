"""Isoprobability curves: where the lost person may be at time t ([M11] §III, §V-A).

The model casts ``N`` rays from the origin (the LKP, or the latest clue). On every ray it places
one *control point* per cumulative level ``p_k``: the distance a walker at the contour speed
``V_k`` covers in the elapsed time (Eqs. (1)-(4)), scaled by the average terrain slope met on
the way (Steps 1-6 with Eqs. (5)-(7)), by the likely travel direction (Eq. (8)), and wrapped
around known obstacles without stretching. Connecting equal levels with a periodic cubic spline
gives the closed isoprobability curves.

State is an immutable :class:`~wisar_env.contours.Curves` snapshot;
:class:`IsoprobabilityModel` builds, propagates and relocates snapshots.
Everything is vectorised over rays x contours, float64.

Shapes: ``N`` rays, ``K`` contours, ``M`` polyline samples per contour, ``P`` query points.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wisar_env import _checks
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
    DEFAULT_LEVELS,
    BoundedNormalSpeedPDF,
    DirectionPrior,
    LostPersonProfile,
    SlopeSpeedLaw,
    check_levels,
    direction_speed_factor,
    slope_speed_factor,
)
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
    "rays_for_error",
    "resample_curves",
    "wrap_rays",
]

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True, slots=True, kw_only=True)
class PredictionConfig:
    """Settings of the curve construction.

    Attributes:
        n_rays: number of uniformly spaced rays ``N``, in [3, 1024] (the cost grows as N^2).
        levels: cumulative levels ``p_k`` of the contours, increasing in (0, 1] (1 to 64).
        ray_offset_rad: angle of ray 0, in [-1e6, 1e6]; ``None`` draws it uniformly from the
            build's ``rng`` (§V-A: a random angular position of the whole set).
        max_change_pct: ``Delta d_k,max`` of Eq. (7), percent, in (0, 100].
        max_iterations: cap on Steps 2-6 per control point, in [1, 1000]; the last estimate
            is kept.
        relax_after: plain fixed-point updates for this many iterations, in [1, 1000], then
            under-relaxed ones (the mean of the old and new estimate), which settle points
            whose estimate would otherwise oscillate on rugged terrain (a fixed point is
            unchanged).
        slope_sample_spacing_m: spacing of the height samples of Step 2, m, in [0.01, 1e4];
            ``None`` = the height map's cell size (as in Table I).
        contour_samples: points per closed polyline of each contour, in [8, 4096].
    """

    n_rays: int = 16
    levels: tuple[float, ...] = DEFAULT_LEVELS
    ray_offset_rad: float | None = None
    max_change_pct: float = 1.0
    max_iterations: int = 10
    relax_after: int = 3
    slope_sample_spacing_m: float | None = None
    contour_samples: int = 64

    def __post_init__(self) -> None:
        put = _checks.set_field
        put(self, "n_rays", _checks.check_int("n_rays", self.n_rays, lo=3, hi=1024))
        levels = _checks.check_reals(
            "levels", self.levels, min_len=1, max_len=64, lo=0.0, hi=1.0, lo_open=True
        )
        check_levels(levels)
        put(self, "levels", levels)
        put(
            self,
            "ray_offset_rad",
            _checks.check_optional("ray_offset_rad", self.ray_offset_rad, lo=-1e6, hi=1e6),
        )
        put(
            self,
            "max_change_pct",
            _checks.check_real(
                "max_change_pct", self.max_change_pct, lo=0.0, lo_open=True, hi=100.0
            ),
        )
        put(
            self,
            "max_iterations",
            _checks.check_int("max_iterations", self.max_iterations, lo=1, hi=1000),
        )
        put(self, "relax_after", _checks.check_int("relax_after", self.relax_after, lo=1, hi=1000))
        put(
            self,
            "slope_sample_spacing_m",
            _checks.check_optional(
                "slope_sample_spacing_m", self.slope_sample_spacing_m, lo=0.01, hi=1e4
            ),
        )
        put(self, "contour_samples",
            _checks.check_int("contour_samples", self.contour_samples, lo=8, hi=4096))  # fmt: skip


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
    """

    heightmap: HeightMap
    contour_speeds_mps: NDArray[np.float64]
    max_speed_mps: float
    slope_law: SlopeSpeedLaw = field(default_factory=SlopeSpeedLaw)
    direction: DirectionPrior | None = None
    obstacles: Obstacles | None = None
    config: PredictionConfig = field(default_factory=PredictionConfig)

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
        pdf: BoundedNormalSpeedPDF = profile.speed_pdf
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
        """(N, K) per-ray contour speeds, scaled by Eq. (8)."""
        return (
            direction_speed_factor(angles, self.direction)[:, None]
            * self.contour_speeds_mps[None, :]
        )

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
