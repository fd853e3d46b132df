"""The check of a scenario's layout (LKP, shelters, obstacles) against its terrain:
:func:`validate_layout` (called by :class:`wisar_env.config.EnvConfig`), with error messages
that name the field, the point and the map's extent."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wisar_env._checks import fmt_point
from wisar_env.obstacles import Obstacles
from wisar_env.terrain import HeightMap

__all__ = ["validate_layout"]


def validate_layout(
    heightmap: HeightMap,
    obstacles: Obstacles,
    shelters_m: ArrayLike,
    lkp_m: ArrayLike,
    *,
    map_fields: str = "the heightmap",
    lkp_default: bool = False,
) -> NDArray[np.float64]:
    """Check a scenario's features against the map and the obstacles.

    Obstacle centres, the last known position (LKP) and the shelters must lie inside the map
    extent; the LKP must not lie inside or on the edge of any obstacle, and shelters must not
    lie strictly inside one. Errors name the fields as a config spells them
    (``obstacle_centers_m[i]``, ``obstacle_radii_m[i]``, ``shelters_m[i]``, ``lkp_m``) and the
    fields that set the map (``map_fields``).

    Args:
        heightmap: The terrain.
        obstacles: All obstacles (known or not).
        shelters_m: (m, 2) shelter positions (x, y), m (m may be 0).
        lkp_m: (2,) last known position of the lost person, m.
        map_fields: What sets the map's extent, as the user gave it (e.g.
            ``"grid_shape=(513, 513) and cell_size_m=5.848"``).
        lkp_default: Whether ``lkp_m`` is the map centre because the config's ``lkp_m`` is
            None (the errors then say so).

    Returns:
        (m, 2) float64 array of the shelters.

    Raises:
        TypeError: If ``heightmap`` or ``obstacles`` has the wrong type.
        ValueError: Naming the offending fields and the allowed range.
    """
    if not isinstance(heightmap, HeightMap):
        raise TypeError(f"heightmap must be a HeightMap, got {type(heightmap).__name__}")
    if not isinstance(obstacles, Obstacles):
        raise TypeError(f"obstacles must be an Obstacles, got {type(obstacles).__name__}")
    shel, lkp = _layout_points(shelters_m, lkp_m)
    lkp_name = f"lkp_m=None (the map centre {fmt_point(lkp)})" if lkp_default else None
    pts = np.vstack([obstacles.centers_m.reshape(-1, 2), shel, lkp[None]])
    out = np.flatnonzero(~heightmap.contains(pts))
    if out.size:
        k, n_obs = int(out[0]), len(obstacles.centers_m)
        name = (
            f"obstacle_centers_m[{k}]" if k < n_obs
            else f"shelters_m[{k - n_obs}]" if k < len(pts) - 1
            else lkp_name or "lkp_m"
        )  # fmt: skip
        raise ValueError(_outside_message(heightmap, name, pts[k], map_fields))
    sd = obstacles.signed_distance(np.vstack([lkp, shel]))  # (1 + m, n)
    hits = np.argwhere(np.vstack([sd[:1] <= 0.0, sd[1:] < 0.0]))
    if hits.size:
        i, j = (int(v) for v in hits[0])
        raise ValueError(_inside_message(obstacles, j, lkp_name, lkp if i == 0 else None,
                                         i - 1, shel))  # fmt: skip
    return shel


def _layout_points(
    shelters_m: ArrayLike, lkp_m: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The shelters as (m, 2) and the LKP as (2,) float64, shapes and finiteness checked."""
    shel = np.array(shelters_m, dtype=np.float64, copy=True)
    if shel.size == 0:
        shel = shel.reshape(0, 2)
    if shel.ndim != 2 or shel.shape[1] != 2:
        raise ValueError(f"shelters_m must have shape (m, 2), got {shel.shape}")
    lkp = np.asarray(lkp_m, dtype=np.float64)
    if lkp.shape != (2,):
        raise ValueError(f"lkp_m must have shape (2,), got {lkp.shape}")
    if not np.isfinite(lkp).all():
        raise ValueError(f"lkp_m={fmt_point(lkp)} must be finite")
    bad = np.flatnonzero(~np.isfinite(shel).all(axis=1))
    if bad.size:
        raise ValueError(f"shelters_m[{bad[0]}]={fmt_point(shel[bad[0]])} must be finite")
    return shel, lkp


def _inside_message(
    obstacles: Obstacles,
    j: int,
    lkp_name: str | None,
    lkp: NDArray[np.float64] | None,
    k: int,
    shel: NDArray[np.float64],
) -> str:
    """The error for the LKP (``lkp`` given) or shelter ``k`` inside obstacle ``j``."""
    c, r = obstacles.centers_m[j], float(obstacles.radii_m[j])
    if lkp is not None:
        what, pt, rule = (
            lkp_name or f"lkp_m={fmt_point(lkp)}",
            lkp,
            "the layout's LKP must lie outside",
        )
    else:
        what, pt = f"shelters_m[{k}]={fmt_point(shel[k])}", shel[k]
        rule = "a shelter of the layout must not lie strictly inside"
    dist = float(np.hypot(*(pt - c)))
    return (
        f"{what} lies inside obstacle {j} (obstacle_centers_m[{j}]={fmt_point(c)}, "
        f"obstacle_radii_m[{j}]={r:.6g}; {dist:.6g} m from the centre): {rule} every obstacle"
    )


def _outside_message(heightmap: HeightMap, name: str, pt: NDArray[np.float64], fields: str) -> str:
    """The error for a layout point outside the map: the point, the extent, what sets it."""
    xmin, xmax, ymin, ymax = heightmap.extent_m
    label = name if "=" in name else f"{name}={fmt_point(pt)}"
    msg = (
        f"{label} lies outside the map extent x in [{xmin:.6g}, {xmax:.6g}], "
        f"y in [{ymin:.6g}, {ymax:.6g}] m, set by {fields}: the layout's obstacle centres, "
        "shelters and LKP must lie inside it"
    )
    if not heightmap.contains(np.zeros(2)):
        msg += (
            " (a georeferenced map keeps its map coordinates: give the LKP and layout in them, "
            "or load it with HeightMap.from_file(..., origin='center'))"
        )
    return msg
