"""Matplotlib artists for the search scene: terrain, curves, markers, obstacles, view bounds.

The pieces that :mod:`wisar_env.viz.frames` composes into frames and
:mod:`wisar_env.viz.figures` into the model figures. Axes are in metres, x east, y north;
height maps (``[row, col] = [y, x]``, row 0 south) are drawn with ``origin="lower"``.
Matplotlib is imported inside functions only. The hill-shaded terrain is static per
:class:`~wisar_env.terrain.HeightMap` and cached.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wisar_env.contours import Curves, contour_polylines, density_grid
from wisar_env.prediction import wrap_rays
from wisar_env.terrain import HeightMap, Obstacles

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = [
    "MARKERS", "as_xy", "auto_bounds", "closed_polylines", "density_image", "fit_aspect",
    "marker_style", "pixel_extent", "plot_curves", "plot_density", "plot_marker",
    "plot_obstacles", "plot_terrain", "shaded_terrain", "state_title", "terrain_raster",
]  # fmt: skip

Bounds = tuple[float, float, float, float]  # (xmin, xmax, ymin, ymax), m

#: Muted greens-to-earth colours of the terrain, low to high.
TERRAIN_COLORS = ("#6f8f5f", "#93a972", "#b7b98a", "#c9b592", "#e4dccb")
FLAT_COLOR = "#c4cba6"
OFF_MAP_COLOR = (217, 217, 217)
ROBOT_COLOR, TARGET_COLOR, OBSTACLE_COLOR = "#1f2a44", "#c62828", "#3b3b3b"

#: name: (marker, area pt^2, face, edge, edge width pt, zorder, legend label), for 640 px frames.
MARKERS: dict[str, tuple[str, float, str, str | None, float, float, str]] = {
    "points": ("o", 6.0, "black", "none", 0.0, 4.5, "control points"),
    "shelters": ("s", 70.0, "none", "#7a4a1e", 1.6, 3.0, "shelter"),
    "clues": ("o", 55.0, "#f0f0f0", "#7a7a7a", 0.7, 6.0, "clue (not found)"),
    "found": ("*", 120.0, "#f5b700", "black", 0.6, 6.0, "clue (found)"),
    "robots": ("o", 70.0, ROBOT_COLOR, "white", 0.6, 7.0, "robot"),
    "target": ("x", 110.0, TARGET_COLOR, None, 2.6, 8.0, "target"),  # unfilled: no edge
    "lkp": ("*", 170.0, "white", "black", 0.8, 9.0, "LKP"),
    "origin": ("D", 60.0, "white", "black", 0.8, 9.0, "curve origin"),
}
_CACHE_SIZE = 4
_caches: dict[str, OrderedDict[int, tuple[HeightMap, Any]]] = {}


# --------------------------------------------------------------------------- terrain
def _cached(name: str, heightmap: HeightMap, make: Callable[[HeightMap], Any]) -> Any:
    """``make(heightmap)``, memoised per HeightMap object (small LRU)."""
    cache = _caches.setdefault(name, OrderedDict())
    hit = cache.get(id(heightmap))
    if hit is not None and hit[0] is heightmap:
        cache.move_to_end(id(heightmap))
        return hit[1]
    value = make(heightmap)
    cache[id(heightmap)] = (heightmap, value)  # holds the map, so its id cannot be reused
    while len(cache) > _CACHE_SIZE:
        cache.popitem(last=False)
    return value


def _shade(heightmap: HeightMap) -> NDArray[np.uint8]:
    from matplotlib.colors import LightSource, LinearSegmentedColormap, to_rgb

    h = heightmap.heights_m
    lo, hi = float(h.min()), float(h.max())
    if hi - lo <= 1e-9:
        rgb = np.broadcast_to(np.array(to_rgb(FLAT_COLOR)), (*h.shape, 3))
    else:
        cmap = LinearSegmentedColormap.from_list("wisar_terrain", TERRAIN_COLORS)
        cs = heightmap.cell_size_m
        # LightSource takes row 0 as the top (north) of the image: shade the north-up flip.
        rgb = LightSource(azdeg=315, altdeg=45).shade(
            h[::-1], cmap=cmap, blend_mode="soft", vert_exag=2.0, dx=cs, dy=cs, vmin=lo, vmax=hi
        )[::-1, :, :3]
    img = np.ascontiguousarray(np.clip(rgb * 255.0 + 0.5, 0, 255).astype(np.uint8))
    img.flags.writeable = False
    return img


def shaded_terrain(heightmap: HeightMap) -> NDArray[np.uint8]:
    """Hill-shaded colour image of a height map, cached per HeightMap object.

    Light from the north-west (azimuth 315 deg, altitude 45 deg); :data:`TERRAIN_COLORS` over
    the height range, one flat colour for flat terrain.

    Returns:
        (rows, cols, 3) read-only RGB, row 0 south (draw with ``origin="lower"``); the same
        array object for the same HeightMap while it stays in the cache.
    """
    return _cached("shade", heightmap, _shade)


def pixel_extent(heightmap: HeightMap) -> Bounds:
    """Outer edges of the cells, m."""
    xmin, xmax, ymin, ymax = heightmap.extent_m
    half = 0.5 * heightmap.cell_size_m
    return (xmin - half, xmax + half, ymin - half, ymax + half)


def terrain_raster(hm: HeightMap, rect_m: Bounds, width: int, height: int) -> NDArray[np.uint8]:
    """(height, width, 3) terrain resampled by Pillow (bilinear) onto pixels covering ``rect_m``.

    Row 0 is the north edge; off-map pixels are :data:`OFF_MAP_COLOR`. Several times cheaper
    than matplotlib's image resampling, which dominates a frame otherwise.
    """
    from PIL import Image

    north_up = _cached("pil", hm, lambda m: Image.fromarray(shaded_terrain(m)[::-1]))
    out = np.empty((height, width, 3), dtype=np.uint8)
    out[...] = OFF_MAP_COLOR
    x0, x1, y0, y1 = rect_m
    left, right, bottom, top = pixel_extent(hm)
    ix0, ix1, iy0, iy1 = max(x0, left), min(x1, right), max(y0, bottom), min(y1, top)
    sx, sy = width / (x1 - x0), height / (y1 - y0)
    c0, c1 = round((ix0 - x0) * sx), round((ix1 - x0) * sx)
    r0, r1 = round((y1 - iy1) * sy), round((y1 - iy0) * sy)
    if c1 > c0 and r1 > r0:
        cs = hm.cell_size_m
        box = ((ix0 - left) / cs, (top - iy1) / cs, (ix1 - left) / cs, (top - iy0) / cs)
        patch = north_up.resize((c1 - c0, r1 - r0), Image.Resampling.BILINEAR, box=box)
        out[r0:r1, c0:c1] = np.asarray(patch)
    return out


def plot_terrain(ax: Axes, heightmap: HeightMap, *, zorder: float = 0.0) -> Any:
    """Draw the hill-shaded terrain in metres (x east, y north), equal aspect; the AxesImage."""
    extent = pixel_extent(heightmap)
    kw: dict[str, Any] = {"origin": "lower", "extent": extent, "interpolation": "bilinear"}
    im = ax.imshow(shaded_terrain(heightmap), zorder=zorder, **kw)
    ax.set_aspect("equal")
    return im


# --------------------------------------------------------------------------- artists
def marker_style(name: str, scale: float = 1.0, **overrides: Any) -> dict[str, Any]:
    """``Axes.scatter`` keywords of a :data:`MARKERS` entry, sizes scaled by ``scale``."""
    marker, area, face, edge, width, zorder, label = MARKERS[name]
    style = {"marker": marker, "s": area * scale * scale, "facecolors": face, "zorder": zorder}
    style |= {"linewidths": width * scale, "label": label}
    return style | ({} if edge is None else {"edgecolors": edge}) | overrides


def plot_marker(ax: Axes, points_m: ArrayLike, name: str, scale: float = 1.0, **kw: Any) -> Any:
    """Scatter (..., 2) points (possibly none) in the :data:`MARKERS` style ``name``."""
    p = np.asarray(points_m, dtype=np.float64).reshape(-1, 2)
    return ax.scatter(p[:, 0], p[:, 1], **marker_style(name, scale, **kw))


def closed_polylines(polylines: NDArray[np.float64]) -> list[NDArray[np.float64]]:
    """Each (M, 2) contour with its first point repeated at the end."""
    return list(np.concatenate([polylines, polylines[:, :1]], axis=1))


def plot_curves(
    ax: Axes,
    curves: Curves,
    *,
    polylines: NDArray[np.float64] | None = None,
    n_samples: int = 64,
    color: str = "black",
    linewidth: float = 1.0,
    alpha: float = 1.0,
    points: bool = True,
    rays: bool = False,
    obstacles: Obstacles | None = None,
    scale: float = 1.0,
) -> list[Any]:
    """Draw the isoprobability curves as closed lines and their control points as dots.

    Args:
        ax: target axes.
        curves: the snapshot.
        polylines: (K, M, 2) ``contour_polylines(curves)`` if already computed.
        n_samples: points per contour when ``polylines`` is None.
        color, linewidth, alpha: style of the contours (and of the dots and rays).
        points: draw the control points ``curves.points_m``.
        rays: draw each ray from the origin to its 100 % control point, bent around
            ``obstacles`` exactly as the model wraps it (straight when None).
        obstacles: the known obstacles the curves were wrapped around (for ``rays``).
        scale: marker scale (1 for a 640 px frame).

    Returns:
        The artists added.
    """
    from matplotlib.collections import LineCollection

    poly = contour_polylines(curves, n_samples) if polylines is None else np.asarray(polylines)
    out: list[Any] = []
    if rays:
        s = curves.arc_m[:, -1:] * np.linspace(0.0, 1.0, 128)[None, :]
        paths = wrap_rays(curves.origin_m, curves.ray_angles_rad, s, obstacles)
        style = {"colors": color, "linewidths": 0.5 * linewidth, "alpha": 0.55 * alpha}
        rays_lc = LineCollection(list(paths), zorder=3.5, **style)
        out.append(ax.add_collection(rays_lc, autolim=False))
    style = {"colors": color, "linewidths": linewidth, "alpha": alpha}
    lines = LineCollection(closed_polylines(poly), zorder=4, **style)
    out.append(ax.add_collection(lines, autolim=False))
    if points:
        kw = {"facecolors": color, "alpha": alpha}
        out.append(plot_marker(ax, curves.points_m, "points", scale, **kw))
    return out


def density_image(
    curves: Curves, bounds: Bounds, resolution: int
) -> tuple[NDArray[np.float64], Bounds] | None:
    """Density over ``bounds`` relative to its densest cell (masked where 0), and its extent."""
    x0, x1, y0, y1 = bounds
    cell = max(x1 - x0, y1 - y0) / resolution
    shape = (max(2, int(np.ceil((y1 - y0) / cell))), max(2, int(np.ceil((x1 - x0) / cell))))
    grid = density_grid(curves, shape, cell, (x0 + 0.5 * cell, y0 + 0.5 * cell))
    top = float(grid.max())
    if top <= 0.0:
        return None
    extent = (x0, x0 + shape[1] * cell, y0, y0 + shape[0] * cell)
    return np.ma.masked_less_equal(grid / top, 0.0), extent


def plot_density(ax: Axes, curves: Curves, bounds: Bounds, *, resolution: int = 160) -> Any:
    """Overlay the density derived from the curves (``prediction.density_grid``).

    The grid covers ``bounds`` with ``resolution`` cells on its longer side; colours are
    relative to the densest cell, empty cells transparent.

    Returns:
        The AxesImage, or None when no cell holds mass.
    """
    img = density_image(curves, bounds, resolution)
    if img is None:
        return None
    kw: dict[str, Any] = {"cmap": "inferno_r", "alpha": 0.5, "vmin": 0.0, "vmax": 1.0}
    return ax.imshow(img[0], origin="lower", extent=img[1], interpolation="nearest", zorder=1, **kw)


def plot_obstacles(ax: Axes, obstacles: Obstacles, *, linewidth: float = 1.4) -> list[Any]:
    """Hollow circles: solid for known obstacles, dashed for those not (yet) known."""
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Circle

    out: list[Any] = []
    for known, dash in ((True, "solid"), (False, (0, (3, 2)))):
        sel = np.flatnonzero(obstacles.known == known)
        if sel.size:
            circles = [Circle(tuple(obstacles.centers_m[i]), obstacles.radii_m[i]) for i in sel]
            style: dict[str, Any] = {"edgecolors": OBSTACLE_COLOR, "linestyles": dash}
            pc = PatchCollection(
                circles, facecolors="none", linewidths=linewidth, zorder=3, **style
            )
            out.append(ax.add_collection(pc, autolim=False))
    return out


# --------------------------------------------------------------------------- state
def auto_bounds(state: Any, polylines: NDArray[np.float64], margin: float = 0.08) -> Bounds:
    """View framing the 100 % contour, the robots and the target, clipped to the map.

    Args:
        state: world state.
        polylines: (K, M, 2) contours of ``state.curves``.
        margin: fraction of the span added on each side (plus 10 m).
    """
    robots = np.asarray(state.robots_m, dtype=np.float64).reshape(-1, 2)
    target = np.asarray(state.target_m, dtype=np.float64).reshape(-1, 2)
    pts = np.concatenate([polylines[-1], robots, target])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = margin * float((hi - lo).max()) + 10.0
    left, right, bottom, top = pixel_extent(state.heightmap)
    x0, x1 = max(lo[0] - pad, left), min(hi[0] + pad, right)
    y0, y1 = max(lo[1] - pad, bottom), min(hi[1] + pad, top)
    return (x0, x1, y0, y1) if x1 > x0 and y1 > y0 else (left, right, bottom, top)


def fit_aspect(bounds: Bounds, ratio: float) -> Bounds:
    """Grow ``bounds`` about its centre so that height / width == ``ratio`` (equal aspect)."""
    x0, x1, y0, y1 = bounds
    w, h = x1 - x0, y1 - y0
    w, h = (w, w * ratio) if h < w * ratio else (h / ratio, h)
    cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    return (cx - 0.5 * w, cx + 0.5 * w, cy - 0.5 * h, cy + 0.5 * h)


def state_title(state: Any) -> str:
    """The frame title of a world state: the time, and whether the target is found or
    sheltered."""
    text = f"t = {float(state.t_s):.0f} s"
    if bool(state.target_found):
        return text + "  (target found)"
    if bool(getattr(state, "target_sheltered", False)):
        return text + "  (target sheltered)"
    return text


def as_xy(value: Any) -> NDArray[np.float64]:
    """``value`` as a (P, 2) float64 array of points (one point gives (1, 2))."""
    return np.asarray(value, dtype=np.float64).reshape(-1, 2)
