"""``SimState``: the whole simulation of ``B`` searches as one struct of arrays
(the batched core).

Every field has the leading batch axis ``B``. Shapes: ``n`` robots, ``C`` clue slots
(``max_clues``), ``m`` obstacles, ``N`` rays, ``K`` contours, ``R`` observation rays.
Units m, s, m/s. The curves are stored as arrays (the fields of
:class:`~wisar_env.prediction.Curves` with a batch axis); :meth:`SimState.curves` and
:meth:`SimState.with_curves` convert one search.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from wisar_env.contours import Curves
from wisar_env.core.person import Person

__all__ = ["SimState"]

F64 = NDArray[np.float64]
B8 = NDArray[np.bool_]
I64 = NDArray[np.int64]


@dataclass(frozen=True, slots=True, eq=False)
class SimState:
    """The state of ``B`` searches.

    Attributes:
        terrain: (B,) each search's terrain, an index into the parameters' stack
            (:attr:`~wisar_env.core.params.CoreParams.heights`; 0 with one terrain).
        step: (B,) decision steps taken (row of the timeline).
        t_s: (B,) time, s (t = 0 at the LKP).
        robots_m, robot_vel_mps: (B, n, 2) positions and mean velocities over the last step.
        person: The lost person of each search.
        found, found_s: (B,) target detected, and when (NaN before).
        clue_m, clue_drop_s: (B, C, 2), (B, C) clues dropped so far (the first ``n_clues``).
        n_clues: (B,) clues dropped.
        clue_found, clue_found_s: (B, C) found flags and find times (NaN before).
        last_clue_m: (B, 2) the clue found last (NaN before any).
        known: (B, m) obstacles known to the team.
        origin_m, origin_time_s, curve_time_s: (B, 2), (B,), (B,) the curves' origin, its
            time and the snapshot time.
        ray_angles_rad: (B, N); arc_m, stopped, iterations: (B, N, K); points_m: (B, N, K, 2)
            the curves (see :class:`~wisar_env.prediction.Curves`).
        version: (B,) prediction changes so far.
        next_prop_s: (B,) time of the next scheduled propagation, s.
        curve_obs_m: (B, R, K, 2) the curves resampled at the observation angles (derived
            from the curves whenever they change; kept so a step need not redo it).
        cov_density, cov_swept: (B, rows, cols) the coverage term's density of the current
            curves and swept fractions (:mod:`wisar_env.rewards`; (B, 0, 0) when
            ``w_coverage`` is 0).
    """

    terrain: I64
    step: I64
    t_s: F64
    robots_m: F64
    robot_vel_mps: F64
    person: Person
    found: B8
    found_s: F64
    clue_m: F64
    clue_drop_s: F64
    n_clues: I64
    clue_found: B8
    clue_found_s: F64
    last_clue_m: F64
    known: B8
    origin_m: F64
    origin_time_s: F64
    curve_time_s: F64
    ray_angles_rad: F64
    arc_m: F64
    stopped: B8
    iterations: I64
    points_m: F64
    version: I64
    next_prop_s: F64
    curve_obs_m: F64
    cov_density: F64
    cov_swept: F64

    @property
    def batch_size(self) -> int:
        """``B``."""
        return int(self.t_s.shape[0])

    @property
    def nbytes(self) -> int:
        """Bytes held by every field's array (the person's included)."""
        total = 0
        for f in fields(self):
            v = getattr(self, f.name)
            total += (
                sum(getattr(v, g.name).nbytes for g in fields(v))
                if f.name == "person"
                else v.nbytes
            )
        return total

    def curves(self, b: int, levels: F64) -> Curves:
        """Search ``b``'s curves as a :class:`~wisar_env.prediction.Curves` snapshot."""
        return Curves(
            origin_m=self.origin_m[b].copy(), origin_time_s=float(self.origin_time_s[b]),
            time_s=float(self.curve_time_s[b]), ray_angles_rad=self.ray_angles_rad[b].copy(),
            levels=levels, arc_m=self.arc_m[b].copy(), stopped=self.stopped[b].copy(),
            iterations=self.iterations[b].copy(), points_m=self.points_m[b].copy(),
        )  # fmt: skip

    def take(self, idx: NDArray[np.intp]) -> SimState:
        """The searches ``idx`` only (a copy)."""
        kw = {f.name: getattr(self, f.name) for f in fields(self)}
        out = {k: (v.take(idx) if k == "person" else v[idx]) for k, v in kw.items()}
        return SimState(**out)

    def put(self, idx: NDArray[np.intp], other: SimState) -> SimState:
        """A copy with the searches ``idx`` replaced by ``other``'s."""
        out = {}
        for f in fields(self):
            mine, theirs = getattr(self, f.name), getattr(other, f.name)
            if f.name == "person":
                out[f.name] = mine.put(idx, theirs)
            else:
                arr = mine.copy()
                arr[idx] = theirs
                out[f.name] = arr
        return SimState(**out)

    def replace(self, **changes: object) -> SimState:
        """A copy with some fields replaced."""
        return replace(self, **changes)  # type: ignore[arg-type]


def write_curves(arrays: dict[str, Any], b: int, curves: Curves) -> None:
    """Store ``curves`` as search ``b`` into the (mutable, fresh) curve arrays of a state."""
    arrays["origin_m"][b] = curves.origin_m
    arrays["origin_time_s"][b] = curves.origin_time_s
    arrays["curve_time_s"][b] = curves.time_s
    arrays["ray_angles_rad"][b] = curves.ray_angles_rad
    arrays["arc_m"][b] = curves.arc_m
    arrays["stopped"][b] = curves.stopped
    arrays["iterations"][b] = curves.iterations
    arrays["points_m"][b] = curves.points_m
