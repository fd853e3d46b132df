"""The shared look of the model figures: the canvas, the framing, level labels and legend.

Helpers of :mod:`wisar_env.viz.catalog` (no pyplot; matplotlib is imported inside the
functions only). Axes are in metres, x east, y north, equal aspect.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from wisar_env.prediction import Curves, contour_polylines
from wisar_env.viz.draw import plot_curves

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["GREY_LINE", "RAY_LINE", "SAMPLES"]


def _figure(ncols: int = 1, width_in: float = 5.6, height_in: float = 5.2) -> tuple[Figure, Any]:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width_in, height_in), layout="constrained")
    return fig, fig.subplots(1, ncols)


def _frame_curves(ax: Axes, curves: Sequence[Curves], title: str, pad: float = 0.12) -> None:
    """Zoom on the 100 % contours (as the paper's figures do), metres, equal aspect."""
    outer = np.concatenate([contour_polylines(c)[-1] for c in curves])
    lo, hi = outer.min(axis=0), outer.max(axis=0)
    half = 0.5 * float((hi - lo).max()) * (1.0 + 2.0 * pad)
    cx, cy = 0.5 * (lo + hi)
    ax.set_xlim(cx - half, cx + half)
    ax.set_ylim(cy - half, cy + half)
    ax.set_aspect("equal")
    ax.set_xlabel("x, east (m)")
    ax.set_ylabel("y, north (m)")
    ax.set_title(title, fontsize=10)


def _label_levels(ax: Axes, curves: Curves, levels: Sequence[int] = (0, 4, 8, 9)) -> None:
    """Write the cumulative level next to a few contours, on the ray nearest to -45 deg."""
    j = int(np.argmin(np.abs(np.angle(np.exp(1j * (curves.ray_angles_rad + np.pi / 4))))))
    for k in levels:
        x, y = curves.points_m[j, k]
        ax.annotate(
            f"{100 * curves.levels[k]:.0f} %",
            (x, y),
            xytext=(4, -4),
            fontsize=7,
            textcoords="offset points",
            ha="left",
            va="top",
            zorder=12,
            bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.8},
        )


def _line(**kw: Any) -> Any:
    from matplotlib.lines import Line2D

    return Line2D([], [], **kw)


def _legend(ax: Axes, extra: Sequence[tuple[dict[str, Any], str]] = ()) -> None:
    """Legend below the axes: curves, control points, LKP, then ``(Line2D kwargs, label)``."""
    base = [
        ({"color": "black", "lw": 1.0}, "isoprobability curves"),
        ({"color": "black", "marker": "o", "ls": "", "ms": 2.5}, "control points"),
        ({"marker": "*", "ls": "", "ms": 11, "mfc": "white", "mec": "black"}, "LKP"),
    ]
    handles = [_line(label=label, **kw) for kw, label in [*base, *extra]]
    ax.figure.legend(
        handles=handles, loc="outside lower center", ncols=3, fontsize=7.5, frameon=False
    )


RAY_LINE: dict[str, Any] = {"color": "black", "lw": 0.5, "alpha": 0.6}
GREY_LINE: dict[str, Any] = {"color": "0.55", "lw": 0.8}

SAMPLES = 720  # polyline points per contour in the figures (smooth when zoomed)


def _draw(ax: Axes, curves: Curves, **kw: Any) -> None:
    plot_curves(ax, curves, n_samples=SAMPLES, **kw)
