"""The deployment's kernels against the numpy code they replaced (kept here as the oracle):
the robots' spacing on the curves (``wisar_env.deployment.deployment_positions``) and the
push out of the obstacles (``wisar_env.geometry.push_out_of_circles`` / ``place_outside``)
give the same floats, bit for bit, on seeded resets and on random layouts."""

from __future__ import annotations

import numpy as np
import pytest

import wisar_env
from wisar_env.contours import contour_polylines
from wisar_env.core.params import make_params
from wisar_env.core.step import reset
from wisar_env.core.update import levels_of
from wisar_env.deployment import INNER, allocate_robots, deployment_positions
from wisar_env.geometry import place_outside, push_out_of_circles


def numpy_positions(origin: np.ndarray, alloc: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """The numpy spacing: arc-length fractions ``(j + c / K) / m`` by ``np.interp``."""
    k = poly.shape[0]
    out = np.empty((alloc.size, 2))
    out[alloc == INNER] = origin
    closed = np.concatenate([poly, poly[:, :1]], axis=1)
    seg = np.linalg.norm(np.diff(closed, axis=1), axis=-1)
    cum = np.concatenate([np.zeros((k, 1)), np.cumsum(seg, axis=1)], axis=1)
    for c in np.unique(alloc[alloc != INNER]):
        idx = np.flatnonzero(alloc == c)
        s = (np.arange(idx.size) + c / k) / idx.size * cum[c, -1]
        out[idx, 0] = np.interp(s, cum[c], closed[c, :, 0])
        out[idx, 1] = np.interp(s, cum[c], closed[c, :, 1])
    return out


def numpy_push(points: np.ndarray, centers: np.ndarray, radii: np.ndarray, margin: float,
               passes: int = 4) -> np.ndarray:  # fmt: skip
    """The numpy push: every point inside a grown circle to the first one's boundary."""
    p = np.array(points, dtype=np.float64, copy=True)
    for _ in range(passes):
        w = p[:, None, :] - centers[None]
        dist = np.linalg.norm(w, axis=-1)
        grown = radii + margin
        inside = dist < grown
        if not inside.any():
            break
        i, j = np.nonzero(inside)
        i, first = np.unique(i, return_index=True)
        j = j[first]
        u = w[i, j] / np.maximum(dist[i, j], 1e-12)[:, None]
        u[dist[i, j] < 1e-12] = (1.0, 0.0)
        p[i] = centers[j] + u * (grown[j] * (1.0 + 1e-9) + 1e-6)[:, None]
    return p


Extent = tuple[float, float, float, float]


def numpy_settle(points: np.ndarray, centers: np.ndarray, radii: np.ndarray, extent: Extent,
                 margin: float) -> np.ndarray:  # fmt: skip
    """The rounds of push and clamp of ``place_outside`` (its common path)."""
    lo, hi = np.array(extent[::2]), np.array(extent[1::2])
    p = np.clip(points, lo, hi)
    for _ in range(3):
        p = np.clip(numpy_push(p, centers, radii, margin), lo, hi)
        w = p[:, None, :] - centers[None]
        if not (np.hypot(w[..., 0], w[..., 1]) < radii).any():
            break
    return p


@pytest.mark.parametrize(("scenario", "kw"), [("paper_example", {}), ("tiny", {}),
                                              ("rugged", {"n_robots": 50}),
                                              ("likely_direction", {"n_robots": 6})])  # fmt: skip
def test_the_spacing_is_the_numpy_spacing_on_seeded_resets(scenario: str, kw: dict) -> None:
    cfg = wisar_env.make_config(scenario, **kw)
    params = make_params(cfg)
    state = reset(params, list(range(40)))
    levels = levels_of(params)
    for b in range(40):
        curves = state.prediction.curves(b, levels)
        alloc = allocate_robots(params.n_robots, curves.arc_m.mean(axis=0))
        poly = contour_polylines(curves, cfg.prediction.contour_samples)
        got = deployment_positions(curves, alloc, poly)
        np.testing.assert_array_equal(got, numpy_positions(curves.origin_m, alloc, poly))


def test_the_push_and_the_settling_are_the_numpy_ones_on_random_layouts() -> None:
    rng = np.random.default_rng(7)
    extent = (-110.0, 110.0, -105.0, 115.0)
    for trial in range(3000):
        m, n = int(rng.integers(1, 8)), int(rng.integers(1, 25))
        centers, radii = rng.uniform(-100, 100, (m, 2)), rng.uniform(1, 60, m)
        if trial % 3 == 0:  # overlapping circles
            centers[1:] = centers[0] + rng.normal(0, 5, (m - 1, 2))
        points = rng.uniform(-120, 120, (n, 2))
        if trial % 5 == 0:  # at a centre, or next to it
            points[: n // 2 + 1] = centers[0] + rng.normal(0, 1e-3, (n // 2 + 1, 2))
            points[0] = centers[0]
        margin = float(rng.choice([0.0, 0.5, 3.0]))
        np.testing.assert_array_equal(push_out_of_circles(points, centers, radii, margin),
                                      numpy_push(points, centers, radii, margin))  # fmt: skip
        want = numpy_settle(points, centers, radii, extent, margin)
        w = want[:, None, :] - centers[None]
        if not (np.hypot(w[..., 0], w[..., 1]) < radii).any():  # the common path
            got = place_outside(points, centers, radii, extent, margin, np.zeros(2))
            np.testing.assert_array_equal(got, want)
