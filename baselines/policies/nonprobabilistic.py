"""§V-B of [M11]: the same basic motion, on random circles instead of isoprobability curves.

Without target-motion prediction the team still sweeps ten circles, centred on the LKP, but the
speed each circle stands for is drawn uniformly from ``[0, V_max]`` (the upper bound of the
nominal mean-speed PDF), once per episode. A circle's radius is that speed times the time since
the person was at the LKP, so the circles grow as the curves would. Clues do not move the
circles: relocating the prediction on a clue (§III-D) is part of the isoprobability-curve
method that this baseline withholds. Shelter and obstacle detours are the same as for the basic
motion strategy.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baselines.policies.basic_motion import BasicMotionPolicy
from baselines.policies.team import TeamView
from wisar_env.contours import Curves
from wisar_env.deployment import allocate_robots

__all__ = ["NonProbabilisticPolicy", "random_circle_curves"]


def random_circle_curves(
    curves: Curves, circle_speeds_mps: ArrayLike, center_m: ArrayLike, t0_s: float = 0.0
) -> Curves:
    """Circles about ``center_m`` on the prediction's rays, level k of radius ``v_k (t - t0)``.

    Args:
        curves: the prediction snapshot (for its time and ray directions).
        circle_speeds_mps: (K,) non-decreasing speeds, m/s.
        center_m: (2,) centre (the LKP).
        t0_s: time the person was at the centre, s.
    """
    center = np.asarray(center_m, dtype=np.float64)
    radii = np.asarray(circle_speeds_mps, dtype=np.float64) * max(curves.time_s - t0_s, 0.0)
    arc = np.broadcast_to(radii, curves.arc_m.shape).copy()
    u = np.stack([np.cos(curves.ray_angles_rad), np.sin(curves.ray_angles_rad)], axis=-1)
    return dataclasses.replace(
        curves,
        origin_m=center,
        origin_time_s=float(t0_s),
        arc_m=arc,
        points_m=center + arc[..., None] * u[:, None, :],
        stopped=np.zeros_like(curves.stopped),
    )


@dataclass
class NonProbabilisticPolicy(BasicMotionPolicy):
    """Basic motion on ``K`` LKP-centred circles, speeds ~ U(0, V_max) sorted (§V-B)."""

    name: str = "nonprobabilistic"
    _speeds: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0), repr=False)

    @staticmethod
    def circle_speeds(v_max_mps: float, n_circles: int, seed: int) -> NDArray[np.float64]:
        """The episode's (K,) sorted circle speeds ~ U(0, V_max)."""
        rng = np.random.default_rng([seed, 0x5EB])
        return np.sort(rng.uniform(0.0, v_max_mps, size=n_circles))

    def deployment(self, config: Any, seed: int) -> NDArray[np.float64]:
        """Robots start on their random circles at the head start (allocated in proportion to
        the radii, spread evenly round each circle, one robot at the LKP), mirroring the
        curve deployment of the probabilistic strategy."""
        speeds = self.circle_speeds(
            config.target.profile.speed_pdf.max_speed_mps, len(config.prediction.levels), seed
        )
        radii = speeds * config.target.head_start_s
        alloc = allocate_robots(config.robots.n_robots, radii)
        lkp = np.asarray(config.lkp, dtype=np.float64)
        out = np.repeat(lkp[None], alloc.size, axis=0)
        k = radii.size
        for c in np.unique(alloc[alloc >= 0]):
            idx = np.flatnonzero(alloc == c)
            ang = 2.0 * np.pi * (np.arange(idx.size) + c / k) / idx.size
            out[idx] = lkp + radii[c] * np.stack([np.cos(ang), np.sin(ang)], axis=-1)
        return out

    def _prepare(self, view: TeamView, seed: int) -> None:
        self._speeds = self.circle_speeds(view.max_speed_mps, view.curves.n_contours, seed)

    def curves_for(self, view: TeamView) -> Curves:
        return random_circle_curves(view.curves, self._speeds, view.lkp_m)
