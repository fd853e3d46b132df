"""A lost person that does not obey the predictor: reorientation strategies, Tobler's hiking
speed and the terrain's linear features (``TargetConfig(person_model="behavioural")``).

After the agent-based model of Hashimoto, Heintzman, Koester & Abaid [H22]: at each of its
decision points the person draws one of six reorientation strategies of Koester's *Lost
Person Behavior* [K08] from its profile's :class:`StrategyMix`:

* **RW** random walking: a new heading, uniform on the circle;
* **RT** route travelling: to the nearest linear feature (stream, ridge, trail), then along it;
* **DT** direction travelling: keep the current heading, in a straight line;
* **SP** staying put: no motion until the next decision;
* **VE** view enhancing: to the highest point within :data:`VIEW_RADIUS_M`, then stay;
* **BT** backtracking: back toward the last known position, then stay.

The fitted hiker distribution of [H22] was not at hand when this was written: the mixes in
:data:`STRATEGY_MIXES` are our own plausible choices after the qualitative descriptions of
[K08] and [H22] (hikers keep to trails, young children wander and stay put, people with
dementia walk in one direction), not fitted numbers.

The walking speed is the nominal speed times Tobler's hiking function normalised to flat
ground, :func:`tobler_factor` [T93]; the linear features are segments derived from the
terrain, :func:`linear_features`. The kernels that move the person are in
:mod:`wisar_env.core.behavioural_person`. Units m, s, rad.
"""

from __future__ import annotations

import itertools
import math
import zlib
from dataclasses import dataclass, fields
from types import MappingProxyType

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wisar_env._checks import check_real, set_field
from wisar_env._jit import kernel
from wisar_env.terrain import HeightMap

__all__ = [
    "DEFAULT_MIX",
    "FEATURES_PER_TYPE",
    "STRATEGIES",
    "STRATEGY_MIXES",
    "VIEW_RADIUS_M",
    "StrategyMix",
    "choose_strategies",
    "linear_features",
    "mix_for",
    "tobler_factor",
]

#: The strategies' short names, in the order of a mix's probabilities (and their codes 0-5).
STRATEGIES: tuple[str, ...] = ("RW", "RT", "DT", "SP", "VE", "BT")
#: How far a view-enhancing person looks for a higher point, m.
VIEW_RADIUS_M = 200.0
#: Segments of each kind of linear feature (streams, ridges, trails) at most, per terrain.
FEATURES_PER_TYPE = 64
_PATHS = 4  # polylines of each kind; FEATURES_PER_TYPE // _PATHS segments each
_DIRECTIONS = 16  # directions a flow path tries at each step


@dataclass(frozen=True, slots=True, kw_only=True)
class StrategyMix:
    """The probabilities of the six reorientation strategies at a decision point.

    The six fields (``random_walking``, ``route_travelling``, ``direction_travelling``,
    ``staying_put``, ``view_enhancing``, ``backtracking``) are probabilities, each in [0, 1],
    summing to 1 (within 1e-9).
    """

    random_walking: float
    route_travelling: float
    direction_travelling: float
    staying_put: float
    view_enhancing: float
    backtracking: float

    def __post_init__(self) -> None:
        for f in fields(self):
            set_field(self, f.name, check_real(f.name, getattr(self, f.name), lo=0.0, hi=1.0))
        total = float(self.probabilities.sum())
        if abs(total - 1.0) > 1e-9:
            raise ValueError(
                f"StrategyMix is invalid: the probabilities sum to {total:.12g}, not 1"
            )

    @property
    def probabilities(self) -> NDArray[np.float64]:
        """(6,) the probabilities in the order of :data:`STRATEGIES`."""
        return np.array([getattr(self, f.name) for f in fields(self)], dtype=np.float64)

    @property
    def cdf(self) -> NDArray[np.float64]:
        """(6,) cumulative probabilities, the last exactly 1: strategy ``i`` is drawn for a
        uniform ``u`` with ``cdf[i - 1] <= u < cdf[i]``."""
        c = np.cumsum(self.probabilities)
        c[-1] = 1.0
        return c


def _mix(rw: float, rt: float, dt: float, sp: float, ve: float, bt: float) -> StrategyMix:
    return StrategyMix(random_walking=rw, route_travelling=rt, direction_travelling=dt,
                       staying_put=sp, view_enhancing=ve, backtracking=bt)  # fmt: skip


#: The mix of a profile name not in :data:`STRATEGY_MIXES`: every strategy alike.
DEFAULT_MIX = _mix(1 / 6, 1 / 6, 1 / 6, 1 / 6, 1 / 6, 1 - 5 / 6)

#: Strategy mixes by profile name (our own choices, not fitted: see the module docstring).
STRATEGY_MIXES: MappingProxyType[str, StrategyMix] = MappingProxyType(
    {
        "child_1_6": _mix(0.45, 0.10, 0.05, 0.25, 0.05, 0.10),
        "child_7_12": _mix(0.25, 0.30, 0.10, 0.10, 0.15, 0.10),
        "hiker": _mix(0.10, 0.40, 0.20, 0.10, 0.10, 0.10),
        "dementia": _mix(0.20, 0.15, 0.45, 0.10, 0.00, 0.10),
    }
)
# a dry-domain refit (wisar_env.lost_person.HIKER_DRY, ...) moves as its peer group does
STRATEGY_MIXES = MappingProxyType(
    {**STRATEGY_MIXES, **{f"{k}_dry": STRATEGY_MIXES[k] for k in ("child_7_12", "hiker",
                                                                  "dementia")}}
)  # fmt: skip


def mix_for(name: str) -> StrategyMix:
    """The strategy mix of the profile called ``name`` (:data:`DEFAULT_MIX` if not listed)."""
    return STRATEGY_MIXES.get(name, DEFAULT_MIX)


def choose_strategies(mix: StrategyMix, u: ArrayLike) -> NDArray[np.int64]:
    """The strategy codes (indices into :data:`STRATEGIES`) that uniforms ``u`` in [0, 1)
    draw from ``mix``, the rule the kernel applies at each decision point."""
    idx = np.searchsorted(mix.cdf, np.asarray(u, dtype=np.float64), side="right")
    return np.minimum(idx, len(STRATEGIES) - 1).astype(np.int64)


@kernel
def tobler_factor(slope: float) -> float:
    """Tobler's hiking function normalised to flat ground [T93]:
    ``exp(-3.5 |s + 0.05|) / exp(-3.5 * 0.05)`` for the slope ``s = dh/dx`` along the heading
    (1 on the flat, its top ``e^0.175 = 1.19`` on a 5 % descent)."""
    return math.exp(-3.5 * abs(slope + 0.05)) / math.exp(-3.5 * 0.05)


def _flow_paths(
    hm: HeightMap, sign: float, n_seg: int, step_m: float
) -> list[tuple[float, float, float, float]]:
    """Segments of ``_PATHS`` steepest-descent (``sign = -1``: streams) or ascent (``+1``:
    ridges) paths of ``n_seg`` steps of ``step_m`` each, from the highest (lowest) points of an
    8 x 8 lattice over the map; a path stops where no step goes strictly down (up)."""
    xmin, xmax, ymin, ymax = hm.extent_m
    gx = np.linspace(xmin, xmax, 10)[1:-1]
    gy = np.linspace(ymin, ymax, 10)[1:-1]
    lattice = np.stack(np.meshgrid(gx, gy), axis=-1).reshape(-1, 2)
    h = hm.sample(lattice)
    starts = lattice[np.argsort(sign * h, kind="stable")[:_PATHS]]
    ang = 2.0 * math.pi * np.arange(_DIRECTIONS) / _DIRECTIONS
    ring = step_m * np.column_stack([np.cos(ang), np.sin(ang)])
    segs = []
    for p in starts:
        here = float(hm.sample(p))
        for _ in range(n_seg):
            cand = p + ring
            cand[:, 0] = np.clip(cand[:, 0], xmin, xmax)
            cand[:, 1] = np.clip(cand[:, 1], ymin, ymax)
            hc = hm.sample(cand)
            k = int(np.argmin(-sign * hc))
            if sign * (float(hc[k]) - here) <= 1e-9:
                break
            segs.append((float(p[0]), float(p[1]), float(cand[k, 0]), float(cand[k, 1])))
            p, here = cand[k], float(hc[k])
    return segs


def _trails(hm: HeightMap, n_seg: int) -> list[tuple[float, float, float, float]]:
    """Segments of ``_PATHS`` trails: straight-ish polylines of ``n_seg`` pieces between random
    points of the inner 80 % of the map, the interior vertices shifted sideways by N(0, (3 %
    of the trail's length)^2); the generator is seeded from the heights, so the same map
    always has the same trails."""
    seed = zlib.crc32(np.ascontiguousarray(hm.heights_m).tobytes())
    rng = np.random.default_rng([seed, *hm.shape])
    xmin, xmax, ymin, ymax = hm.extent_m
    lo = np.array([xmin + 0.1 * (xmax - xmin), ymin + 0.1 * (ymax - ymin)])
    hi = np.array([xmax - 0.1 * (xmax - xmin), ymax - 0.1 * (ymax - ymin)])
    segs: list[tuple[float, float, float, float]] = []
    for _ in range(_PATHS):
        a, b = rng.uniform(lo, hi), rng.uniform(lo, hi)
        d = b - a
        normal = np.array([-d[1], d[0]]) / max(float(np.hypot(*d)), 1e-12)
        frac = np.arange(n_seg + 1) / n_seg
        pts = a + frac[:, None] * d
        shift = rng.normal(0.0, 0.03 * float(np.hypot(*d)), n_seg + 1)
        shift[[0, -1]] = 0.0
        pts = np.clip(pts + shift[:, None] * normal, [xmin, ymin], [xmax, ymax])
        segs.extend((float(p[0]), float(p[1]), float(q[0]), float(q[1]))
                    for p, q in itertools.pairwise(pts))  # fmt: skip
    return segs


def linear_features(hm: HeightMap) -> tuple[NDArray[np.float64], int]:
    """The linear features of a terrain, deterministic from its heights: streams
    (steepest-descent paths from high points), ridges (steepest-ascent paths from low
    points) and trails (:func:`_trails`), at most :data:`FEATURES_PER_TYPE` segments each.

    A polyline's segments are consecutive rows, each starting where the one before ends, in
    the order streams, ridges, trails. Flat ground has no streams or ridges, only trails.

    Args:
        hm: The terrain.

    Returns:
        ``(segments, n)``: (3 :data:`FEATURES_PER_TYPE`, 4) rows ``(x0, y0, x1, y1)``, m, the
        first ``n`` used and the rest NaN.
    """
    n_seg = FEATURES_PER_TYPE // _PATHS
    step = max(hm.cell_size_m, min(hm.size_m) / 24.0)
    segs = [*_flow_paths(hm, -1.0, n_seg, step), *_flow_paths(hm, 1.0, n_seg, step),
            *_trails(hm, n_seg)]  # fmt: skip
    out = np.full((3 * FEATURES_PER_TYPE, 4), np.nan)
    out[: len(segs)] = np.asarray(segs)  # the trails are never empty
    return out, len(segs)
