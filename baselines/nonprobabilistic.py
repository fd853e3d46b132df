"""§V-B of [M11]: the same basic motion, on random circles instead of isoprobability curves.

Without target-motion prediction the team still sweeps ten circles about the LKP, but the speed
each circle stands for is drawn uniformly from ``[0, V_max]`` (the upper bound of the nominal
mean-speed PDF), once per episode. A circle's radius is that speed times the time elapsed since
the person was at the circles' centre, so the circles grow like the curves would. The centre
follows the prediction's origin, so clues are used exactly as by the probabilistic strategy:
only the probabilistic speed information is withheld.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from baselines.basic_motion import BasicMotionPolicy
from baselines.common import TeamView
from wisar_env.prediction import Curves

__all__ = ["NonProbabilisticPolicy", "random_circle_curves"]


def random_circle_curves(curves: Curves, circle_speeds_mps: NDArray[np.float64]) -> Curves:
    """Curves with the prediction's rays and origin whose level k is a circle (speed ``v_k``).

    Args:
        curves: the prediction snapshot (for origin, times and ray directions).
        circle_speeds_mps: (K,) non-decreasing speeds, m/s.
    """
    radii = np.asarray(circle_speeds_mps, dtype=np.float64) * max(curves.elapsed_s, 0.0)
    arc = np.broadcast_to(radii, curves.arc_m.shape).copy()
    u = np.stack([np.cos(curves.ray_angles_rad), np.sin(curves.ray_angles_rad)], axis=-1)
    points = curves.origin_m + arc[..., None] * u[:, None, :]
    return dataclasses.replace(
        curves, arc_m=arc, points_m=points, stopped=np.zeros_like(curves.stopped)
    )


@dataclass
class NonProbabilisticPolicy(BasicMotionPolicy):
    """Basic motion on ``K`` circles with speeds ~ U(0, V_max), sorted (§V-B of [M11])."""

    name: str = "nonprobabilistic"
    _speeds: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0), repr=False)

    def _prepare(self, view: TeamView, seed: int) -> None:
        v_max = float(view.max_speed_mps)
        rng = np.random.default_rng([seed, 0x5EB])
        self._speeds = np.sort(rng.uniform(0.0, v_max, size=view.curves.n_contours))

    def curves_for(self, view: TeamView) -> Curves:
        return random_circle_curves(view.curves, self._speeds)
