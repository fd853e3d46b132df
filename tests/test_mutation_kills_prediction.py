"""wisar_env.prediction: the configuration bounds mutation testing found untested (issue #13).

Every bound in :class:`PredictionConfig`'s docstring holds at its edge and fails just past it,
with an error that names the field.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from wisar_env.lost_person import CHILD_1_6
from wisar_env.prediction import IsoprobabilityModel, PredictionConfig, wrap_rays
from wisar_env.terrain import HeightMap, Obstacles

#: field, values on the bounds (accepted), values just past them (rejected)
BOUNDS = [
    ("n_rays", [3, 1024], [2, 1025]),
    ("ray_offset_rad", [-1e6, 1e6, None], [-1.0000001e6, 1.0000001e6]),
    ("max_change_pct", [1e-9, 100.0], [0.0, 100.0000001]),
    ("max_iterations", [1, 1000], [0, 1001]),
    ("relax_after", [1, 1000], [0, 1001]),
    ("slope_sample_spacing_m", [0.01, 1e4, None], [0.0099999, 10000.001]),
    ("contour_samples", [8, 4096], [7, 4097]),
]


@pytest.mark.parametrize(("field", "good", "bad"), BOUNDS)
def test_config_bounds_are_inclusive_and_named(field: str, good: list, bad: list) -> None:
    for v in good:
        assert getattr(PredictionConfig(**{field: v}), field) == v
    for v in bad:
        with pytest.raises(ValueError, match=rf"^{field}={v!r} is invalid"):
            PredictionConfig(**{field: v})


def test_levels_bounds() -> None:
    assert PredictionConfig(levels=(1.0,)).levels == (1.0,)
    assert len(PredictionConfig(levels=tuple((i + 1) / 64 for i in range(64))).levels) == 64
    with pytest.raises(ValueError, match=r"^levels is invalid: must hold 1 to 64 numbers, got 0"):
        PredictionConfig(levels=())
    with pytest.raises(ValueError, match=r"^levels is invalid: must hold 1 to 64 numbers, got 65"):
        PredictionConfig(levels=tuple((i + 1) / 65 for i in range(65)))
    for bad in ((0.0, 1.0), (0.5, 1.0000001)):
        with pytest.raises(ValueError, match=r"^levels\[[01]\]="):
            PredictionConfig(levels=bad)


@pytest.mark.parametrize("theta", [0.0, 0.3, -2.0])
def test_wrap_around_one_circle_closed_form(theta: float) -> None:
    """In the ray's frame: ray along +x from (0, 0), circle at (10, 1), r = 2 (centre left of
    the ray). The ray meets it at x = 10 -+ sqrt(3); the minor arc (central angle 2 pi / 3,
    length 4 pi / 3) runs below the centre through (10, -1) at its middle, then the ray goes on
    from the exit point (10 + sqrt(3), 0). The frame is rotated by theta and moved to
    (300, -200): wrapping must follow."""
    s_in, arc = 10.0 - math.sqrt(3.0), 4.0 * math.pi / 3.0
    local = {
        5.0: (5.0, 0.0),
        s_in + arc / 2.0: (10.0, -1.0),
        s_in + arc + 1.0: (10.0 + math.sqrt(3.0) + 1.0, 0.0),
    }
    c, sn = math.cos(theta), math.sin(theta)
    rot = np.array([[c, -sn], [sn, c]])
    t = np.array([300.0, -200.0])
    obs = Obstacles(
        centers_m=(t + rot @ np.array([10.0, 1.0]))[None],
        radii_m=np.array([2.0]),
        known=np.array([True]),
    )
    arcs = np.array([list(local)])
    got = wrap_rays(t, [theta], arcs, obs)[0]
    want = t + np.array(list(local.values())) @ rot.T
    np.testing.assert_allclose(got, want, atol=1e-9)


def _model(**kw: object) -> IsoprobabilityModel:
    return IsoprobabilityModel.from_profile(HeightMap.flat((9, 11), 10.0), CHILD_1_6, **kw)


def test_model_speeds_may_start_at_zero_and_repeat_and_are_frozen() -> None:
    """Docstring: contour speeds finite, >= 0, non-decreasing (0 and ties allowed)."""
    speeds = [0.0, 0.0, 0.05, 0.05, 0.1, 0.1, 0.15, 0.2, 0.25, 0.28]
    m = _model(contour_speeds_mps=speeds)
    np.testing.assert_array_equal(m.contour_speeds_mps, speeds)
    assert not m.contour_speeds_mps.flags.writeable
    assert not _model().contour_speeds_mps.flags.writeable


def test_model_keeps_the_profile_and_the_obstacles() -> None:
    obs = Obstacles(
        centers_m=np.array([[30.0, 30.0]]), radii_m=np.array([5.0]), known=np.ones(1, bool)
    )
    m = _model(obstacles=obs)
    assert m.obstacles is obs
    assert m.slope_law == CHILD_1_6.slope_law
    assert m.max_speed_mps == CHILD_1_6.speed_pdf.max_speed_mps


def test_random_ray_offset_needs_an_rng_by_name() -> None:
    m = _model(config=PredictionConfig(ray_offset_rad=None))
    with pytest.raises(
        ValueError, match=r"^ray_offset_rad is None \(random\), so an rng is required$"
    ):
        m.ray_angles()


# Flat terrain, no direction prior: a contour k lies at arc V_k * elapsed on every ray.
V = CHILD_1_6.speed_pdf.contour_speeds(PredictionConfig().levels)
VMAX = CHILD_1_6.speed_pdf.max_speed_mps


def _flat() -> IsoprobabilityModel:
    return IsoprobabilityModel.from_profile(
        HeightMap.flat((41, 61), 50.0), CHILD_1_6, PredictionConfig(ray_offset_rad=0.3)
    )


def test_relocate_keeps_the_ray_directions_and_a_known_drop_time() -> None:
    m = _flat()
    angles = 0.123 + 2.0 * np.pi * np.arange(16) / 16
    c0 = m.build((100.0, 50.0), 600.0, ray_angles_rad=angles)
    np.testing.assert_allclose(c0.ray_angles_rad, angles)
    c1 = m.relocate(c0, (200.0, 80.0), 900.0, drop_time_s=500.0)
    np.testing.assert_allclose(c1.ray_angles_rad, angles)
    assert c1.origin_time_s == 500.0
    np.testing.assert_allclose(c1.arc_m, np.broadcast_to(V * 400.0, c1.arc_m.shape), rtol=1e-9)
    old, new = m.relocate_uncertain(c0, (200.0, 80.0), 900.0, drop_time_s=500.0)
    assert new.origin_time_s == 500.0
    np.testing.assert_allclose(old.arc_m, np.broadcast_to(V * 900.0, old.arc_m.shape), rtol=1e-9)


def test_clue_time_is_the_earlier_straight_line_at_vmax() -> None:
    """Clue 300 m from the current origin (at t = 1000 s) and 500 m from the LKP:
    min(1000 + 300 / Vmax, 500 / Vmax, snapshot time); the LKP's bound is the smaller."""
    m = _flat()
    c = m.build((100.0, 0.0), 5000.0, origin_time_s=1000.0)
    clue = (100.0, 300.0)
    lkp = (-300.0, 0.0)  # |clue - lkp| = 500
    assert m.clue_time(c, clue) == pytest.approx(1000.0 + 300.0 / VMAX)
    assert 500.0 / VMAX < 1000.0 + 300.0 / VMAX
    assert m.clue_time(c, clue, lkp_m=lkp) == pytest.approx(500.0 / VMAX)
    for name, kw in (("clue_m", {"clue_m": (np.nan, 0.0)}), ("lkp_m", {"lkp_m": (np.nan, 0.0)})):
        args = {"clue_m": clue, **kw}
        with pytest.raises(ValueError, match=rf"^{name}"):
            m.clue_time(c, **args)


def test_build_checks_times_and_origin_by_name() -> None:
    m = _flat()
    with pytest.raises(ValueError, match=r"^t_s=nan must be finite"):
        m.build((0.0, 0.0), math.nan)
    with pytest.raises(ValueError, match=r"^origin_m"):
        m.build((0.0, math.inf), 10.0)


def test_propagate_reports_int_iterations_per_point() -> None:
    m = _flat()
    c = m.propagate(m.build((0.0, 0.0), 300.0), 600.0)
    assert c.iterations.dtype == np.int64 and c.iterations.shape == (16, 10)
    assert c.stopped.dtype == np.bool_ and c.stopped.shape == (16, 10)
    np.testing.assert_allclose(c.arc_m, np.broadcast_to(V * 600.0, c.arc_m.shape), rtol=1e-9)
