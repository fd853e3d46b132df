"""wisar_env.core.sensing: closed-form cases mutation testing found untested (issue #13).

``first_contact`` is the one-pair twin of ``geometry.first_contact_times``: it must give the
same hand-worked contact times (``CONTACT_CASES``); ``move_robots`` must stop a robot on an
obstacle and slide it along the tangent; ``sense`` takes the first contact over the robots of
the live items only.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_mutation_kills_geometry import CONTACT_CASES

from wisar_env.core.sensing import first_contact, move_robots, sense
from wisar_env.geometry import NEVER


def pair_contact_times(a_t0, a_t1, a_p0, a_p1, b_t0, b_t1, b_p0, b_p1, radius_m) -> np.ndarray:
    """first_contact of robot pieces (E, P) against one item piece (E,) each, row by row."""
    return np.array([
        first_contact(a_t0[e], a_t1[e], a_p0[e], a_p1[e], b_t0[e], b_t1[e], *b_p0[e], *b_p1[e],
                      radius_m[e])
        for e in range(len(b_t0))
    ])  # fmt: skip


@pytest.mark.parametrize(("a_t", "a_p0", "a_p1", "b_t", "b_p", "radius", "expected"), CONTACT_CASES)
def test_pair_contact_closed_forms(a_t, a_p0, a_p1, b_t, b_p, radius, expected) -> None:
    """E = 2 pairs (the case and an absent B piece), P = 2 A pieces (the case and an empty
    window after it)."""
    f = float
    a_t0 = np.array([[a_t[0], NEVER]] * 2, dtype=f)
    a_t1 = np.array([[a_t[1], -NEVER]] * 2, dtype=f)
    a_p0 = np.array([[a_p0, a_p1]] * 2, dtype=f)
    a_p1 = np.array([[a_p1, a_p1]] * 2, dtype=f)
    b_t0 = np.array([b_t[0], NEVER], dtype=f)
    b_t1 = np.array([b_t[1], -NEVER], dtype=f)
    b_p = np.array([b_p, b_p], dtype=f)
    t = pair_contact_times(a_t0, a_t1, a_p0, a_p1, b_t0, b_t1, b_p, b_p, np.full(2, radius))
    assert t.shape == (2,)
    assert t[0] == pytest.approx(expected, abs=1e-9)
    assert t[1] == math.inf


@pytest.mark.parametrize(("a_start", "expected"), [(0.0, 0.4), (0.2, 0.4), (0.5, 0.5)])
def test_pair_contact_with_a_moving_b_on_a_short_piece(a_start: float, expected: float) -> None:
    """B moves at 10 m/s for 1 s from (0, 0) towards a static A at (5, 0), R = 1: contact at
    t = 0.4 (x = 4), whether A's window opens at 0 or at 0.2 (B is then already at x = 2);
    a window opening at 0.5 finds B already within R (x = 5)."""
    t = pair_contact_times(
        np.full((1, 1), a_start),
        np.ones((1, 1)),
        np.array([[[5.0, 0.0]]]),
        np.array([[[5.0, 0.0]]]),
        np.array([0.0]),
        np.array([1.0]),
        np.array([[0.0, 0.0]]),
        np.array([[10.0, 0.0]]),
        np.array([1.0]),
    )
    assert t[0] == pytest.approx(expected)


EXT = (0.0, 100.0, 0.0, 100.0)


def test_a_robot_stops_on_an_obstacle_and_slides_along_its_tangent() -> None:
    """From (10, 13) at 1 m/s along +x for 10 s towards a circle at (20, 10), r = 5: contact
    where (x - 20)^2 + 9 = 25, x = 16, at t = 6; the remaining 4 m lose their inward part."""
    p0 = np.array([[10.0, 13.0]])
    vel = np.array([[1.0, 0.0]])
    (tt0, tt1, pp0, pp1), centre, radius = move_robots(
        p0, vel, np.zeros(1), np.full(1, 10.0), np.array([[20.0, 10.0]]), np.array([5.0]), EXT
    )
    q = pp0[0, 1]  # start of the slide: the contact point (backed off by 1e-6 m)
    np.testing.assert_allclose(q, [16.0, 13.0], atol=1e-5)
    assert tt0[0, 1] == pytest.approx(6.0, abs=1e-5)
    assert tt1[0, 1] == pytest.approx(10.0)
    # the normal at (16, 13) is (-4, 3) / 5; the 4 m left along +x lose their normal part
    n = np.array([-4.0, 3.0]) / 5.0
    rem = np.array([4.0, 0.0])
    slide = rem - (rem @ n) * n
    np.testing.assert_allclose(pp1[0, 1], q + slide, atol=1e-5)
    # the broad phase: every point of the path lies within radius of centre
    for p in (p0[0], q, pp1[0, 1]):
        assert np.hypot(*(p - centre[0])) <= radius[0] + 1e-9


def test_a_robot_is_clamped_to_the_map_and_misses_far_obstacles() -> None:
    p0 = np.array([[95.0, 50.0], [50.0, 50.0]])
    vel = np.array([[2.0, 0.0], [0.0, -1.0]])
    (_, tt1, _, pp1), centre, radius = move_robots(
        p0, vel, np.zeros(2), np.full(2, 5.0), np.array([[10.0, 90.0]]), np.array([1.0]), EXT
    )
    np.testing.assert_array_equal(pp1[:, 0], [[100.0, 50.0], [50.0, 45.0]])
    np.testing.assert_array_equal(tt1[:, 0], [5.0, 5.0])
    np.testing.assert_allclose(centre, [[97.5, 50.0], [50.0, 47.5]])
    np.testing.assert_allclose(radius, [2.5, 2.5])


def test_sense_takes_the_earliest_robot_per_live_item() -> None:
    """Two robots, one static item at (50, 50), R = 1: robot 0 reaches it at t = 4 (from
    (45, 50) at 1 m/s), robot 1 at t = 2 (from (50, 47) at 1 m/s up); a second item is not
    live (a clue slot not dropped yet)."""
    t0 = np.zeros((1, 2, 1))
    t1 = np.full((1, 2, 1), 10.0)
    p0 = np.array([[[[45.0, 50.0]], [[50.0, 47.0]]]])
    p1 = np.array([[[[55.0, 50.0]], [[50.0, 57.0]]]])
    centre = 0.5 * (p0[:, :, 0] + p1[:, :, 0])
    radius = np.full((1, 2), 5.0)
    far = np.array([[[0.0, 0.0], [0.0, 0.0]]])  # the person, standing far away
    t_target, got, obstacles = sense(
        (t0, t1, p0, p1), centre, radius, np.array([[0.0, 10.0]]), far,
        np.full((1, 2, 2), 50.0), np.zeros((1, 2)), np.array([1]), np.zeros((1, 2), bool),
        np.zeros((0, 2)), np.zeros(0), np.zeros((1, 0), bool), 1.0, 1.0,
    )  # fmt: skip
    assert t_target[0] == math.inf and obstacles.shape == (1, 0)
    assert got.shape == (1, 2)
    assert got[0, 0] == pytest.approx(2.0)
    assert got[0, 1] == math.inf
