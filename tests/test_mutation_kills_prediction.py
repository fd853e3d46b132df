"""wisar_env.prediction: the configuration bounds mutation testing found untested (issue #13).

Every bound in :class:`PredictionConfig`'s docstring holds at its edge and fails just past it,
with an error that names the field.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from wisar_env.prediction import PredictionConfig, wrap_rays
from wisar_env.terrain import Obstacles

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
