"""wisar_env.geometry: closed-form cases mutation testing found untested (issue #13).

Each expected time or point is worked by hand: a mover at constant velocity meets a static
circle of radius R where ``|p0 + v t - c| = R``; a point pushed out of a circle lands on the
ray from its centre, a hair (< 1e-5 m) outside the circle grown by the margin.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from wisar_env.geometry import NEVER, circle_entry, first_contact_times, place_outside
from wisar_env.geometry import push_out_of_circles as push

INF = math.inf


def _contact(a_t: tuple[float, float], a_p0, a_p1, b_t: tuple[float, float], b_p, radius):
    """One A piece against one static B piece (P = 1, S = 1)."""
    t = first_contact_times(
        np.array([[a_t[0]]], dtype=float),
        np.array([[a_t[1]]], dtype=float),
        np.array([[a_p0]], dtype=float),
        np.array([[a_p1]], dtype=float),
        np.array([b_t[0]], dtype=float),
        np.array([b_t[1]], dtype=float),
        np.array([b_p], dtype=float),
        np.array([b_p], dtype=float),
        radius,
    )
    assert t.shape == (1, 1)
    return float(t[0, 0])


#: (A window, A start, A end, B window, B position, R, first contact): one moving A piece
#: against one static B piece (also used for core.sensing.first_contact).
CONTACT_CASES = [
    # along x at 1 m/s past (5, 3), R = 5: (t - 5)^2 + 9 = 25 -> t = 1
    ((0, 10), (0, 0), (10, 0), (0, 10), (5, 3), 5.0, 1.0),
    # along y from t = 2, B only from t = 4: y = t - 2, (y - 9)^2 + 9 = 25 -> y = 5, t = 7
    ((2, 12), (0, 0), (0, 10), (4, 20), (3, 9), 5.0, 7.0),
    # a 1-s piece at 10 m/s towards (5, 0), R = 1: x = 4 at t = 0.4
    ((0, 1), (0, 0), (10, 0), (0, 1), (5, 0), 1.0, 0.4),
    # slow: 0.5 m/s towards (5, 0), R = 1: x = 4 at t = 8
    ((0, 10), (0, 0), (5, 0), (0, 10), (5, 0), 1.0, 8.0),
    # tangent: y = 1 past (5, 0), R = 1: touches at t = 5
    ((0, 10), (0, 1), (10, 1), (0, 10), (5, 0), 1.0, 5.0),
    # starts exactly at R and moves away: contact at the start
    ((0, 9), (1, 0), (10, 0), (0, 9), (0, 0), 1.0, 0.0),
    # starts at 1.2 m and approaches at 1 m/s: R = 1 reached at t = 0.2
    ((0, 11.2), (-1.2, 0), (10, 0), (0, 11.2), (0, 0), 1.0, 0.2),
    # near miss at 1.2 m, R = 1
    ((0, 10), (0, 1.2), (10, 1.2), (0, 10), (5, 0), 1.0, INF),
    # disjoint windows at the same place
    ((0, 1), (0, 0), (0, 0), (5, 6), (0, 0), 1.0, INF),
    # the piece ends before reaching the circle (would touch at t = 19)
    ((0, 10), (0, 0), (10, 0), (0, 10), (20, 0), 1.0, INF),
    # a 0.5-s piece at 10 m/s ends at x = 5, the circle starts at x = 6
    ((0, 0.5), (0, 0), (5, 0), (0, 0.5), (7, 0), 1.0, INF),
    # moving away from outside
    ((0, 8), (2, 0), (10, 0), (0, 8), (0, 0), 1.0, INF),
]


@pytest.mark.parametrize(("a_t", "a_p0", "a_p1", "b_t", "b_p", "radius", "expected"), CONTACT_CASES)
def test_first_contact_closed_forms(a_t, a_p0, a_p1, b_t, b_p, radius, expected) -> None:
    assert _contact(a_t, a_p0, a_p1, b_t, b_p, radius) == pytest.approx(expected, abs=1e-9)


def test_first_contact_moving_b_on_a_short_piece() -> None:
    """B moves at 10 m/s for 1 s towards a static A at (5, 0), R = 1: contact at t = 0.4."""
    t = first_contact_times(
        np.zeros((1, 1)),
        np.ones((1, 1)),
        np.array([[[5.0, 0.0]]]),
        np.array([[[5.0, 0.0]]]),
        np.array([0.0]),
        np.array([1.0]),
        np.array([[0.0, 0.0]]),
        np.array([[10.0, 0.0]]),
        1.0,
    )
    assert t[0, 0] == pytest.approx(0.4)


def test_first_contact_without_any_hit_has_shape_n_by_s() -> None:
    n, p, s = 3, 1, 2
    t = first_contact_times(
        np.zeros((n, p)),
        np.ones((n, p)),
        np.zeros((n, p, 2)),
        np.zeros((n, p, 2)),
        np.array([NEVER, 0.0]),
        np.array([-NEVER, 1.0]),
        np.full((s, 2), 100.0),
        np.full((s, 2), 100.0),
        1.0,
    )
    assert t.shape == (n, s)
    assert np.isinf(t).all()


def _entry(p0, d, centers=((0.0, 0.0),), radii=(1.0,)):
    tau, idx = circle_entry(
        np.array([p0], dtype=float),
        np.array([d], dtype=float),
        np.array(centers, dtype=float).reshape(-1, 2),
        np.array(radii, dtype=float),
    )
    return float(tau[0]), int(idx[0])


@pytest.mark.parametrize(
    ("p0", "d", "tau"),
    [
        ((-3.0, 0.0), (6.0, 0.0), 1.0 / 3.0),  # enters at x = -1
        ((-1.3, 0.0), (0.6, 0.0), 0.5),  # a short segment: x = -1 halfway
        ((-3.0, 0.0), (1.0, 0.0), INF),  # stops at x = -2
        ((-3.0, 0.0), (1.5, 0.0), INF),  # stops at x = -1.5 (past the end it would enter)
        ((-3.0, 1.0), (6.0, 0.0), INF),  # tangent: touching is not entering
        ((-(1.0 - 1e-6), 0.0), (-0.5, 0.0), INF),  # 1e-6 m inside (numerically), leaving
        ((0.0, -(1.0 - 1e-6)), (1.0, 0.0), INF),  # 1e-6 m inside, moving along the boundary
    ],
)
def test_circle_entry_closed_forms(p0, d, tau) -> None:
    got, idx = _entry(p0, d)
    assert got == pytest.approx(tau, abs=1e-12)
    assert idx == 0


@pytest.mark.parametrize("m", [0, 1])
def test_circle_entry_none_entered(m: int) -> None:
    """Three segments, no circle (m = 0) or one far away: inf and index 0 each, int indices."""
    tau, idx = circle_entry(np.zeros((3, 2)), np.ones((3, 2)), np.full((m, 2), 50.0), np.ones(m))
    assert tau.shape == (3,) and np.isinf(tau).all()
    assert idx.shape == (3,) and idx.dtype == np.intp and (idx == 0).all()


_HAIR = 1e-5


def _pushed_to(p: np.ndarray, c, grown: float, direction) -> None:
    u = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    r = p - np.asarray(c, dtype=float)
    assert grown <= np.linalg.norm(r) <= grown + _HAIR
    np.testing.assert_allclose(r / np.linalg.norm(r), u, atol=1e-12)


def test_push_out_radially_with_the_default_zero_margin() -> None:
    c = np.array([[2.0, 3.0]])
    pts = np.array([[2.0, 3.5], [2.4, 3.0], [2.0, 3.0], [9.0, 9.0]])
    before = pts.copy()
    out = push(pts, c, np.array([1.0]))
    np.testing.assert_array_equal(pts, before)  # the input is not modified
    _pushed_to(out[0], c[0], 1.0, (0, 1))
    _pushed_to(out[1], c[0], 1.0, (1, 0))
    _pushed_to(out[2], c[0], 1.0, (1, 0))  # the centre itself goes along +x
    np.testing.assert_array_equal(out[3], [9.0, 9.0])


def test_push_out_with_a_margin_and_integer_points() -> None:
    out = push(np.array([[0, 0], [1, 0]]), np.array([[0.0, 0.0]]), np.array([1.0]), 0.5)
    assert out.dtype == np.float64
    _pushed_to(out[0], (0, 0), 1.5, (1, 0))
    _pushed_to(out[1], (0, 0), 1.5, (1, 0))


EXT = (0.0, 10.0, 0.0, 10.0)


def test_place_outside_uses_the_margin_and_returns_float64() -> None:
    p = place_outside(
        np.array([[4, 5]]), np.array([[5.0, 5.0]]), np.array([2.0]), EXT, 0.5, np.zeros(2)
    )
    assert p.dtype == np.float64
    _pushed_to(p[0], (5, 5), 2.5, (-1, 0))


@pytest.mark.parametrize(
    ("extent", "margin", "angle_deg"),
    [
        ((0.0, 7.0, 0.0, 10.0), 0.25, 157.5),
        ((3.0, 10.0, 0.0, 10.0), 0.25, 22.5),
        ((0.0, 7.0, 0.0, 10.0), 0.0, 151.875),
        ((3.0, 10.0, 0.0, 10.0), 0.0, 28.125),
    ],
)
def test_place_outside_falls_back_to_the_nearest_free_ring_point(
    extent: tuple[float, float, float, float], margin: float, angle_deg: float
) -> None:
    """A circle at (5, 8.5), r = 3, crossing the top edge y = 10: the point (5, 9.5) is pushed
    straight up off the map and clamped back to (5, 10), three times, so it takes the nearest
    of the 64 points (every 5.625 deg) of the circle grown to g = 3 + margin that lie on the
    map. Above y = 10 are the angles with g sin > 1.5 ((27.5, 152.5) deg for g = 3.25,
    (30, 150) for g = 3); of the two nearest twins (22.5 / 157.5 deg, or 28.125 / 151.875)
    the map's side edge (x <= 7 or x >= 3) removes one."""
    p = place_outside(
        np.array([[5.0, 9.5]]), np.array([[5.0, 8.5]]), np.array([3.0]), extent, margin, np.zeros(2)
    )
    a, g = math.radians(angle_deg), 3.0 + margin
    np.testing.assert_allclose(p[0], [5.0 + g * math.cos(a), 8.5 + g * math.sin(a)], atol=_HAIR)


def test_place_outside_takes_the_fallback_when_no_ring_point_is_free() -> None:
    """A circle covering the whole map leaves no free ring point: every point stuck inside
    takes the fallback."""
    fb = np.array([0.5, 0.25])
    p = place_outside(
        np.array([[4.0, 5.0], [6.0, 5.0]]),
        np.array([[5.0, 5.0]]),
        np.array([100.0]),
        EXT,
        0.0,
        fb,
    )
    np.testing.assert_array_equal(p, [fb, fb])
