"""Drawing of the search, read-only over a world snapshot ([M11] Figs. 10-13).

The state drawn is duck-typed on the :class:`~wisar_env.world.WorldSnapshot` attributes listed
in :data:`STATE_FIELDS` (``env.unwrapped.world.snapshot()``).
Axes are in metres, x east, y north; height maps (``[row, col] = [y, x]``, row 0 south) are
drawn with ``origin="lower"``. Matplotlib is imported inside functions only, so the package
imports without it or a display; off-screen frames use the Agg canvas, never pyplot. The
artists themselves (terrain, curves, markers) live in :mod:`wisar_env.viz.draw`.

Legend, as in [M11] §VI-B: black closed lines are the isoprobability curves, small black dots
their control points; large dark dots are robots, the red "×" the target; light dots are clues
not found yet, gold stars found ones; hollow circles are obstacles (dashed: not yet known);
squares are shelters; the white star is the LKP, the white diamond the curve origin when a clue
has moved it.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import NDArray

from wisar_env.contours import Curves, contour_polylines
from wisar_env.terrain import HeightMap, Obstacles
from wisar_env.viz.draw import (
    MARKERS,
    OBSTACLE_COLOR,
    OFF_MAP_COLOR,
    ROBOT_COLOR,
    TARGET_COLOR,
    Bounds,
    as_xy,
    auto_bounds,
    closed_polylines,
    density_image,
    fit_aspect,
    marker_style,
    pixel_extent,
    plot_curves,
    plot_density,
    plot_marker,
    plot_obstacles,
    plot_terrain,
    shaded_terrain,
    state_title,
    terrain_raster,
)

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "STATE_FIELDS", "Renderer", "auto_bounds", "draw_state", "marker_style", "plot_curves",
    "plot_density", "plot_marker", "plot_obstacles", "plot_terrain", "render_frame",
    "shaded_terrain", "write_episode",
]  # fmt: skip

View = Literal["map", "auto"]

#: WorldSnapshot attributes the renderer reads.
STATE_FIELDS: tuple[str, ...] = (
    "t_s", "heightmap", "lkp_m", "robots_m", "target_m", "target_found", "clues_m",
    "clue_found", "obstacles", "shelters_m", "curves", "robot_trail_m", "target_trail_m",
)  # fmt: skip
FRAME_KWARGS = frozenset({"size_px", "view", "trails", "density"})
_CACHE_SIZE = 4  # frames kept per size


class _Scene:
    """The artists of one axes, created once and updated in place per frame (cheap redraws)."""

    def __init__(self, ax: Axes, scale: float = 1.0, *, terrain_image: bool = True) -> None:
        from matplotlib.collections import LineCollection, PathCollection
        from matplotlib.transforms import Affine2D

        self.ax, self.scale, self.terrain_image = ax, scale, terrain_image
        self.heightmap: HeightMap | None = None
        self.terrain: Any = None
        self.density: Any = None
        self.obstacles: Obstacles | None = None
        self.obstacle_artists: list[Any] = []
        self.label_paths: list[Any] = []
        ax.set_facecolor(tuple(c / 255.0 for c in OFF_MAP_COLOR))  # type: ignore[arg-type]
        ax.set_aspect("equal")

        def lines(zorder: float, **kw: Any) -> Any:
            return ax.add_collection(LineCollection([], zorder=zorder, **kw), autolim=False)

        self.trails = lines(2.0, colors=ROBOT_COLOR, linewidths=0.7 * scale, alpha=0.8)
        self.target_trail = lines(2.5, colors=TARGET_COLOR, linewidths=2.4 * scale, alpha=0.85)
        self.contours = lines(4.0, colors="black", linewidths=0.9 * scale)
        # Robot indices: glyph outlines (points) in one collection, far cheaper than Text.
        to_px = Affine2D().scale(1.0 / 72.0) + ax.figure.dpi_scale_trans
        labels = PathCollection([], facecolors=ROBOT_COLOR, linewidths=0, zorder=10)
        labels.set_offset_transform(ax.transData)
        labels.set_transform(to_px)
        self.labels = ax.add_collection(labels, autolim=False)
        self.marks = {name: plot_marker(ax, np.zeros((0, 2)), name, scale) for name in MARKERS}

    def _set_terrain(self, hm: HeightMap) -> None:
        if self.terrain_image and self.terrain is None:
            self.terrain = plot_terrain(self.ax, hm)
        elif self.terrain_image:
            self.terrain.set_data(shaded_terrain(hm))
            self.terrain.set_extent(pixel_extent(hm))
        self.heightmap = hm

    def _set_density(self, curves: Curves, bounds: Bounds, on: bool) -> None:
        img = density_image(curves, bounds, 160) if on else None
        if img is not None and self.density is None:
            self.density = plot_density(self.ax, curves, bounds)
        elif img is not None:
            self.density.set_data(img[0])
            self.density.set_extent(img[1])
        if self.density is not None:
            self.density.set_visible(img is not None)

    def _set_obstacles(self, obstacles: Obstacles) -> None:
        for artist in self.obstacle_artists:
            artist.remove()
        self.obstacle_artists = plot_obstacles(self.ax, obstacles, linewidth=1.4 * self.scale)
        self.obstacles = obstacles

    def _set_labels(self, robots: NDArray[np.float64], on: bool) -> None:
        from matplotlib.textpath import TextPath

        n = robots.shape[0] if on else 0
        size, off = 6.5 * self.scale, 4.0 * self.scale
        while len(self.label_paths) < n:
            self.label_paths.append(TextPath((off, off), str(len(self.label_paths)), size=size))
        self.labels.set_paths(self.label_paths[:n])
        self.labels.set_offsets(robots[:n])

    def update(self, state: Any, view: View, trails: bool, density: bool, labels: bool) -> Bounds:
        """Show ``state``; returns the limits set."""
        missing = [f for f in STATE_FIELDS if not hasattr(state, f)]
        if missing:
            raise TypeError(f"state lacks WorldSnapshot attribute(s) {missing}")
        if view not in ("map", "auto"):
            raise ValueError(f"view must be 'map' or 'auto', got {view!r}")
        ax, m, curves = self.ax, self.marks, state.curves
        if state.heightmap is not self.heightmap:
            self._set_terrain(state.heightmap)
        if state.obstacles is not self.obstacles:
            self._set_obstacles(state.obstacles)
        poly = contour_polylines(curves)
        bounds = auto_bounds(state, poly) if view == "auto" else pixel_extent(state.heightmap)
        box = ax.get_window_extent()
        bounds = fit_aspect(bounds, box.height / max(box.width, 1.0))
        self._set_density(curves, bounds, density)
        self.contours.set_segments(closed_polylines(poly))
        m["points"].set_offsets(curves.points_m.reshape(-1, 2))
        m["shelters"].set_offsets(as_xy(state.shelters_m))
        paths = [as_xy(p) for p in state.robot_trail_m] if trails else []
        self.trails.set_segments(list(np.stack(paths, axis=1)) if len(paths) > 1 else [])
        self.target_trail.set_segments([as_xy(state.target_trail_m)] if trails else [])
        found = np.asarray(state.clue_found, dtype=bool).reshape(-1)
        clues = as_xy(state.clues_m)
        m["clues"].set_offsets(clues[~found])
        m["found"].set_offsets(clues[found])
        robots = as_xy(state.robots_m)
        m["robots"].set_offsets(robots)
        self._set_labels(robots, labels)
        m["target"].set_offsets(as_xy(state.target_m))
        lkp = as_xy(state.lkp_m)
        m["lkp"].set_offsets(lkp)
        moved = float(np.abs(curves.origin_m - lkp[0]).max()) > 1e-6
        m["origin"].set_offsets(as_xy(curves.origin_m) if moved else np.zeros((0, 2)))
        ax.set_xlim(bounds[0], bounds[1])
        ax.set_ylim(bounds[2], bounds[3])
        ax.set_title(state_title(state), fontsize=10 * self.scale, pad=4 * self.scale)
        return bounds


def draw_state(
    ax: Axes,
    state: Any,
    *,
    view: View = "auto",
    trails: bool = False,
    density: bool = False,
    robot_labels: bool = True,
    scale: float = 1.0,
) -> Bounds:
    """Draw one world state into an empty ``ax`` as in Figs. 10-13 of [M11] (read only).

    Args:
        ax: axes to draw into.
        state: a WorldSnapshot (see :data:`STATE_FIELDS`).
        view: ``"map"`` shows the whole map, ``"auto"`` frames the 100 % contour, the robots
            and the target with a margin.
        trails: draw the robot paths (thin lines) and the target path (thick line), Fig. 13.
        density: overlay the density derived from the curves.
        robot_labels: write each robot's index beside it.
        scale: marker and font scale (1 for a 640 px frame).

    Returns:
        The (xmin, xmax, ymin, ymax) limits set, m (equal aspect).

    Raises:
        TypeError: if ``state`` lacks a WorldSnapshot attribute.
        ValueError: on an unknown ``view``.
    """
    return _Scene(ax, scale).update(state, view, trails, density, robot_labels)


# --------------------------------------------------------------------------- frames
def _check_frame_kwargs(size_px: Any, view: Any) -> tuple[int, int]:
    ok = isinstance(size_px, tuple | list) and len(size_px) == 2
    if not ok or any(isinstance(v, bool) or not isinstance(v, int | np.integer) for v in size_px):
        raise TypeError(f"size_px must be a (width, height) pair of ints, got {size_px!r}")
    w, h = int(size_px[0]), int(size_px[1])
    if not (64 <= w <= 4096 and 64 <= h <= 4096):
        raise ValueError(f"size_px must lie in [64, 4096] x [64, 4096], got ({w}, {h})")
    if view not in ("map", "auto"):
        raise ValueError(f"view must be 'map' or 'auto', got {view!r}")
    return w, h


class _Frame:
    """A figure of a fixed pixel size holding one :class:`_Scene` (fixed layout, no engine).

    Off-screen (``composite``), matplotlib draws everything but the terrain on a transparent
    page, which is then laid over a Pillow-resampled terrain raster (:func:`terrain_raster`).
    """

    def __init__(self, fig: Figure, width: int, height: int, *, composite: bool = False) -> None:
        self.fig, self.size, self.composite = fig, (width, height), composite
        scale = self.scale = max(0.75, min(width, height) / 640.0)  # readable small frames
        left, bottom = 54.0 * scale / width, 34.0 * scale / height
        top, right = 26.0 * scale / height, 10.0 * scale / width
        ax = self.ax = fig.add_axes((left, bottom, 1.0 - left - right, 1.0 - bottom - top))
        ax.tick_params(labelsize=7 * scale, length=3 * scale, pad=2)
        ax.set_xlabel("x (m)", fontsize=7.5 * scale, labelpad=1)
        ax.set_ylabel("y (m)", fontsize=7.5 * scale, labelpad=1)
        self.scene = _Scene(ax, scale, terrain_image=not composite)
        if composite:
            fig.patch.set_alpha(0.0)
            ax.patch.set_alpha(0.0)

    @classmethod
    def offscreen(cls, width: int, height: int) -> _Frame:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        fig = Figure(figsize=(width / 100.0, height / 100.0), dpi=100)
        FigureCanvasAgg(fig)
        return cls(fig, width, height, composite=True)

    def update(self, state: Any, kw: dict[str, Any]) -> None:
        trails, density = bool(kw.get("trails", False)), bool(kw.get("density", False))
        self.scene.update(state, kw.get("view", "auto"), trails, density, True)

    def _background(self, heightmap: HeightMap, shape: tuple[int, int]) -> NDArray[np.uint8]:
        """White page with the terrain under the axes' pixel rectangle."""
        h = shape[0]
        bbox = self.ax.get_window_extent()
        c0, c1 = round(bbox.x0), round(bbox.x1)
        r0, r1 = round(h - bbox.y1), round(h - bbox.y0)
        (xa, ya), (xb, yb) = self.ax.transData.inverted().transform([(c0, h - r1), (c1, h - r0)])
        out = np.full((*shape, 3), 255, dtype=np.uint8)
        out[r0:r1, c0:c1] = terrain_raster(heightmap, (xa, xb, ya, yb), c1 - c0, r1 - r0)
        return out

    def draw(self, state: Any, kw: dict[str, Any]) -> NDArray[np.uint8]:
        """Update the scene and rasterise it to a new (H, W, 3) uint8 array."""
        self.update(state, kw)
        self.fig.canvas.draw()
        buf = np.asarray(self.fig.canvas.buffer_rgba())  # type: ignore[attr-defined]
        if self.composite:  # Agg's buffer holds straight (not premultiplied) alpha
            bg = self._background(state.heightmap, buf.shape[:2])
            alpha = buf[..., 3:].astype(np.float32) * np.float32(1.0 / 255.0)
            img = (bg + (buf[..., :3] - bg.astype(np.float32)) * alpha + 0.5).astype(np.uint8)
        else:
            img = np.array(buf[..., :3])
        w, h = self.size
        if img.shape[:2] != (h, w):  # float rounding of the figure size: pad / crop the edge
            pad = ((0, max(0, h - img.shape[0])), (0, max(0, w - img.shape[1])), (0, 0))
            img = np.pad(img, pad, mode="edge")[:h, :w]
        return np.ascontiguousarray(img)


_frames: dict[tuple[int, int], _Frame] = {}


def render_frame(
    state: Any,
    *,
    size_px: tuple[int, int] = (640, 640),
    view: View = "auto",
    trails: bool = False,
    density: bool = False,
) -> NDArray[np.uint8]:
    """Render a world state off-screen (Agg) as an RGB image; the state is not modified.

    One figure per size is kept and its artists updated, so repeated calls are cheap.

    Args:
        state: a WorldSnapshot (see :data:`STATE_FIELDS`).
        size_px: (width, height) of the image, pixels, each in [64, 4096].
        view: ``"map"`` (whole map) or ``"auto"`` (zoom on the 100 % contour, robots, target).
        trails: draw robot and target paths.
        density: overlay the density derived from the curves.

    Returns:
        (height, width, 3) uint8 image, a new array.

    Raises:
        TypeError, ValueError: on a bad ``size_px``, ``view`` or state.
    """
    w, h = _check_frame_kwargs(size_px, view)
    frame = _frames.get((w, h))
    if frame is None:
        if len(_frames) >= _CACHE_SIZE:
            _frames.pop(next(iter(_frames)))
        frame = _frames[(w, h)] = _Frame.offscreen(w, h)
    return frame.draw(state, {"view": view, "trails": trails, "density": density})


class Renderer:
    """Gymnasium-style rendering of a world state.

    Args:
        render_mode: ``"rgb_array"`` returns frames, ``"human"`` draws into an interactive
            pyplot window, None renders nothing.
        **frame_kwargs: ``size_px``, ``view``, ``trails``, ``density`` of :func:`render_frame`.

    Raises:
        ValueError: on an unknown mode or keyword (TypeError on a bad ``size_px``).
    """

    MODES: tuple[str | None, ...] = (None, "human", "rgb_array")

    def __init__(
        self, render_mode: Literal["human", "rgb_array"] | None, **frame_kwargs: Any
    ) -> None:
        if render_mode not in self.MODES:
            raise ValueError(f"render_mode must be one of {self.MODES}, got {render_mode!r}")
        unknown = sorted(set(frame_kwargs) - FRAME_KWARGS)
        if unknown:
            raise ValueError(f"unknown frame keyword(s) {unknown}; allowed {sorted(FRAME_KWARGS)}")
        self.render_mode = render_mode
        self.frame_kwargs: dict[str, Any] = {"size_px": (640, 640), "view": "auto"} | frame_kwargs
        self._size = _check_frame_kwargs(self.frame_kwargs["size_px"], self.frame_kwargs["view"])
        self._frame: _Frame | None = None

    def render(self, state: Any) -> NDArray[np.uint8] | None:
        """Draw ``state``: the (H, W, 3) frame for ``"rgb_array"``, else None."""
        if self.render_mode is None:
            return None
        if self.render_mode == "rgb_array":
            if self._frame is None:
                self._frame = _Frame.offscreen(*self._size)
            return self._frame.draw(state, self.frame_kwargs)
        import matplotlib.pyplot as plt

        if self._frame is None or not plt.fignum_exists(self._frame.fig.number):
            plt.ion()
            w, h = self._size
            fig = plt.figure("wisar_env", figsize=(w / 100.0, h / 100.0), dpi=100)
            self._frame = _Frame(fig, w, h)
        self._frame.update(state, self.frame_kwargs)
        self._frame.fig.canvas.draw_idle()
        plt.pause(0.001)
        return None

    def close(self) -> None:
        """Close the window (if any) and free the figure."""
        if self._frame is not None and self.render_mode == "human":
            import matplotlib.pyplot as plt

            plt.close(self._frame.fig)
        self._frame = None


# --------------------------------------------------------------------------- video
def _gif_palette(frames: Sequence[NDArray[np.uint8]]) -> Any:
    """One 256-colour palette for a whole GIF: the marker colours exactly, plus a median cut of
    a few frames spread over the episode. ~10x faster than Pillow's per-frame quantisation,
    keeps small markers (the red target) true and lets a static background cost nothing."""
    from matplotlib.colors import to_rgb
    from PIL import Image

    names = {c for m in MARKERS.values() for c in m[2:4] if c not in (None, "none")}
    names |= {ROBOT_COLOR, TARGET_COLOR, OBSTACLE_COLOR, "white", "black"}
    fixed = [round(255 * v) for c in sorted(names) for v in to_rgb(c)]
    picks = np.linspace(0, len(frames) - 1, min(4, len(frames))).astype(int)
    sample = Image.fromarray(np.concatenate([frames[i][::2, ::2] for i in picks]))
    n_free = 256 - len(fixed) // 3
    cut = sample.quantize(n_free, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    pal = Image.new("P", (1, 1))
    pal.putpalette((cut.getpalette() or [])[: 3 * n_free] + fixed)
    return pal


def write_episode(frames: Sequence[NDArray[np.uint8]], path: str | Path, fps: int = 10) -> Path:
    """Write frames as an animated GIF (Pillow) or an MP4 (imageio + imageio-ffmpeg).

    Pillow merges consecutive identical GIF frames into one longer frame.

    Args:
        frames: (H, W, 3) uint8 images, all the same shape.
        path: ``.gif`` or ``.mp4`` file; parent folders are created.
        fps: frames per second (> 0).

    Returns:
        The path written.

    Raises:
        ValueError: on no frames, mismatched or non-uint8 frames, a bad fps or suffix.
        ImportError: for ``.mp4`` without imageio and imageio-ffmpeg.
    """
    out = Path(path)
    suffix = out.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"path must end in .gif or .mp4, got {out.name!r}")
    if isinstance(fps, bool) or not isinstance(fps, int | np.integer) or fps <= 0:
        raise ValueError(f"fps must be a positive int, got {fps!r}")
    arrs = [np.asarray(f) for f in frames]
    if not arrs:
        raise ValueError("frames is empty")
    for i, a in enumerate(arrs):
        if a.dtype != np.uint8 or a.ndim != 3 or a.shape[2] != 3 or a.shape != arrs[0].shape:
            raise ValueError(
                f"frames[{i}] must be uint8 (H, W, 3) like frames[0] {arrs[0].shape}, "
                f"got {a.dtype} {a.shape}"
            )
    if suffix == ".mp4":
        from wisar_env._optional import require_extra

        require_extra("video", "MP4 videos (a .gif needs only Pillow)")
        import imageio.v2 as imageio
    out.parent.mkdir(parents=True, exist_ok=True)
    if suffix == ".gif":
        from PIL import Image

        pal = _gif_palette(arrs)
        images = [Image.fromarray(a).quantize(palette=pal, dither=Image.Dither.NONE) for a in arrs]
        ms = max(1, round(1000 / int(fps)))
        images[0].save(out, save_all=True, append_images=images[1:], duration=ms, loop=0)
        return out
    with imageio.get_writer(out, fps=int(fps), macro_block_size=1) as writer:
        for a in arrs:
            writer.append_data(a)  # type: ignore[attr-defined]
    return out
