"""The lost person's kernels (wisar_env.core.person) against the package's array helpers
they restate as scalar code: the terrain's bilinear sample, the segment-circle entry and the
Eq. (6) factor of the slope ahead."""

from __future__ import annotations

import numpy as np

import wisar_env
from wisar_env.core import make_params
from wisar_env.core.params import CoreParams
from wisar_env.core.person import slope_speed
from wisar_env.geometry import circle_entry, segment_circle_entry
from wisar_env.lost_person import slope_speed_factor
from wisar_env.rays import height_at


def _params() -> CoreParams:
    return make_params(wisar_env.SCENARIOS["rugged"])


def test_height_at_is_the_heightmaps_sample_bit_for_bit() -> None:
    """Inside the map and beyond its edges (clamped), on cell edges too."""
    hm = _params().heightmap
    xmin, xmax, ymin, ymax = hm.extent_m
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(xmin - 50, xmax + 50, 2000),
                           rng.uniform(ymin - 50, ymax + 50, 2000)])  # fmt: skip
    pts[:50] = hm.origin_m + hm.cell_size_m * rng.integers(0, 400, (50, 2))  # grid nodes
    pts[50:60, 0] = xmax
    ref = hm.sample(pts)
    got = [height_at(hm.heights_m, hm.origin_m[0], hm.origin_m[1], 1.0 / hm.cell_size_m, x, y)
           for x, y in pts]  # fmt: skip
    np.testing.assert_array_equal(got, ref)


def test_segment_circle_entry_is_geometrys_circle_entry() -> None:
    """Same entry fraction and circle for random segments, some grazing or starting on a
    boundary, over the scenario's obstacles: without a broad phase (reach = inf) and with the
    segment's own bounding circle as one (its midpoint, half its length)."""
    p = _params()
    c, r = p.centers_m, p.radii_m
    rng = np.random.default_rng(1)
    k = rng.integers(0, r.size, 3000)
    ang = rng.uniform(-np.pi, np.pi, 3000)
    dist = r[k] * rng.choice([0.5, 1.0, 1.0000001, 1.5, 3.0], 3000)
    p0 = c[k] + dist[:, None] * np.column_stack([np.cos(ang), np.sin(ang)])
    p0 = p0[dist >= r[k]]  # starts outside (or on) every circle it is tested against
    d = rng.normal(0.0, 1.0, p0.shape) * rng.choice([1.0, 30.0, 300.0], (p0.shape[0], 1))
    tau, idx = circle_entry(p0, d, c, r)
    for i in range(p0.shape[0]):
        x, y, dx, dy = p0[i, 0], p0[i, 1], d[i, 0], d[i, 1]
        want = (tau[i], idx[i] if np.isfinite(tau[i]) else -1)
        assert segment_circle_entry(x, y, dx, dy, c, r, x, y, np.inf) == want
        half = 0.5 * np.hypot(dx, dy) * (1.0 + 1e-12)
        assert segment_circle_entry(x, y, dx, dy, c, r, x + dx / 2, y + dy / 2, half) == want
    # a mask (the policy's known obstacles): only the marked circles, indices kept
    odd = np.arange(r.size) % 2 == 1
    tau_odd, idx_odd = circle_entry(p0, d, c[odd], r[odd])
    for i in range(p0.shape[0]):
        got = segment_circle_entry(p0[i, 0], p0[i, 1], d[i, 0], d[i, 1], c, r, 0.0, 0.0,
                                   np.inf, odd)  # fmt: skip
        hit = np.isfinite(tau_odd[i])
        assert got == (tau_odd[i], int(np.flatnonzero(odd)[idx_odd[i]]) if hit else -1)


def test_slope_speed_is_eq6_of_the_least_squares_slope_ahead() -> None:
    """Eq. (6) of the Eq. (5) slope of the heights ahead (to rounding: a loop sum)."""
    p = _params()
    hm, law = p.heightmap, p.slope_law
    arr = np.array([law.max_incline_rad, law.max_decline_rad, law.q_max_incline,
                    law.q_max_decline])  # fmt: skip
    rng = np.random.default_rng(2)
    xmin, xmax, ymin, ymax = hm.extent_m
    for _ in range(500):
        x, y = rng.uniform(xmin, xmax), rng.uniform(ymin, ymax)
        h = rng.uniform(-np.pi, np.pi)
        pts = np.array([x, y]) + p.ahead_r[:, None] * np.array([np.cos(h), np.sin(h)])
        ref = float(slope_speed_factor(np.arctan(hm.sample(pts) @ p.ahead_w), law))
        got = slope_speed(hm.heights_m, hm.origin_m[0], hm.origin_m[1], hm.cell_size_m,
                          p.ahead_r, p.ahead_w, arr, x, y, h)  # fmt: skip
        assert abs(got - ref) <= 1e-12
