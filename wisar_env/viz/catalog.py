"""The figures in the manner of [M11] Figs. 2-6 and 9, and their registry :data:`FIGURES`.

Each ``fig_*`` function takes a :class:`~wisar_env.viz.settings.FigureSettings` and returns a
matplotlib ``Figure`` (no pyplot), drawn from the real prediction code;
:mod:`wisar_env.viz.figures` saves them (and re-exports every name here).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from wisar_env.lost_person import CHILD_1_6, DirectionPrior
from wisar_env.prediction import IsoprobabilityModel, PredictionConfig, curve_fit_error
from wisar_env.terrain import HeightMap, Obstacles
from wisar_env.viz.draw import plot_marker, plot_obstacles, plot_terrain
from wisar_env.viz.settings import LKP, FigureSettings, _flat, _model, _rugged
from wisar_env.viz.style import (
    GREY_LINE,
    RAY_LINE,
    _draw,
    _figure,
    _frame_curves,
    _label_levels,
    _legend,
)

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "FIGURES",
    "curve_fit_errors",
    "fig_clue",
    "fig_direction",
    "fig_fit_error",
    "fig_obstacles",
    "fig_rays_flat",
    "fig_terrain_300",
    "fig_terrain_1800",
]


def fig_rays_flat(s: FigureSettings) -> Figure:
    """Fig. 2(b): 8 rays with equal PDFs on flat terrain give concentric circles."""
    t = 1800.0
    curves = _model(_flat(s), 8).build(LKP, t)
    fig, ax = _figure()
    _draw(ax, curves, rays=True, scale=1.3)
    plot_marker(ax, curves.origin_m, "lkp")
    _label_levels(ax, curves)
    _frame_curves(ax, [curves], f"8 rays, flat terrain, t = {t:.0f} s")
    _legend(ax, [(RAY_LINE, "rays")])
    return fig


def _fig_terrain(s: FigureSettings, t_s: float, n_rays: int, rays: bool) -> Figure:
    hm = _rugged(s)
    curves = _model(hm, n_rays).build(LKP, t_s)
    fig, ax = _figure()
    plot_terrain(ax, hm)
    _draw(ax, curves, rays=rays)
    plot_marker(ax, curves.origin_m, "lkp")
    _label_levels(ax, curves)
    _frame_curves(ax, [curves], f"{n_rays} rays, rugged terrain, t = {t_s:.0f} s")
    _legend(ax, [(RAY_LINE, "rays")] if rays else [])
    return fig


def fig_terrain_300(s: FigureSettings) -> Figure:
    """Fig. 3: complete curves at t = 300 s on rugged terrain, 36 rays."""
    return _fig_terrain(s, 300.0, 36, rays=False)


def fig_terrain_1800(s: FigureSettings) -> Figure:
    """Fig. 3 at the start of the search: t = 1800 s, 16 rays (as in §VI)."""
    return _fig_terrain(s, 1800.0, 16, rays=True)


def fig_obstacles(s: FigureSettings) -> Figure:
    """Fig. 4: rays wrapped around known circular obstacles, arc lengths kept."""
    t = 1800.0
    obstacles = Obstacles.from_lists(
        [(170.0, 60.0), (-110.0, 210.0), (-240.0, -230.0)], [55.0, 70.0, 60.0]
    )
    hm = _flat(s)
    free = _model(hm, 36).build(LKP, t)
    curves = _model(hm, 36, obstacles=obstacles).build(LKP, t)
    fig, ax = _figure()
    _draw(ax, free, points=False, color=GREY_LINE["color"], linewidth=GREY_LINE["lw"])
    _draw(ax, curves, rays=True, obstacles=obstacles)
    plot_obstacles(ax, obstacles, linewidth=1.6)
    plot_marker(ax, curves.origin_m, "lkp")
    _frame_curves(ax, [free, curves], f"36 rays wrapped around known obstacles, t = {t:.0f} s")
    circle = {"color": "#3b3b3b", "marker": "o", "ls": "", "ms": 9, "mfc": "none"}
    _legend(
        ax,
        [(RAY_LINE, "wrapped rays"), (GREY_LINE, "without obstacles"), (circle, "known obstacle")],
    )
    return fig


def fig_direction(s: FigureSettings) -> Figure:
    """Fig. 5: likely direction alpha_hi = 0 deg, alpha_lo = -180 deg, Q_h = 3, flat terrain."""
    t = 1800.0
    prior = DirectionPrior(high_rad=0.0, low_rad=-math.pi, ratio=3.0)
    hm = _flat(s)
    free = _model(hm, 36).build(LKP, t)
    curves = _model(hm, 36, profile=replace(CHILD_1_6, direction=prior)).build(LKP, t)
    fig, ax = _figure()
    _draw(ax, free, points=False, color=GREY_LINE["color"], linewidth=GREY_LINE["lw"])
    _draw(ax, curves, rays=True)
    plot_marker(ax, curves.origin_m, "lkp")
    r = float(np.linalg.norm(free.points_m[0, -1]))
    box = {"boxstyle": "round,pad=0.2", "fc": "white", "ec": "none", "alpha": 0.85}
    for sign, color, text in (
        (1.0, "#c62828", r"$\alpha_{hi} = 0°$"),
        (-1.0, "#1f4e9c", r"$\alpha_{lo} = -180°$"),
    ):
        ax.annotate(
            "",
            (sign * 1.08 * r, 0.0),
            (sign * 0.75 * r, 0.0),
            arrowprops={"arrowstyle": "-|>", "color": color, "lw": 1.6},
        )
        ax.text(
            sign * 0.9 * r,
            0.07 * r,
            text,
            color=color,
            fontsize=9,
            ha="center",
            va="bottom",
            bbox=box,
            zorder=12,
        )
    _frame_curves(
        ax,
        [free, curves],
        r"Likely direction, $Q_h = 3$, flat terrain, "
        f"t = {t:.0f} s",
    )
    _legend(ax, [(RAY_LINE, "rays"), (GREY_LINE, "no direction prior")])
    return fig


def fig_clue(s: FigureSettings) -> Figure:
    """Fig. 6: a clue without drop time relocates the curves (T_rem = T1 - d_est / V_max)."""
    hm = _rugged(s)
    model = _model(hm, 16)
    t_found, t_drop, v = 2400.0, 1500.0, 0.17  # a clue dropped at 1500 s by a 0.17 m/s walker
    heading = math.radians(-150.0)
    clue = v * t_drop * np.array([math.cos(heading), math.sin(heading)])
    old = model.build(LKP, t_found)
    new = model.relocate(old, clue, t_found)
    fig, ax = _figure()
    plot_terrain(ax, hm)
    old_line = {"color": "0.3", "lw": 0.8, "alpha": 0.75}
    _draw(
        ax,
        old,
        points=False,
        color=old_line["color"],
        linewidth=old_line["lw"],
        alpha=old_line["alpha"],
    )
    _draw(ax, new)
    plot_marker(ax, old.origin_m, "lkp")
    plot_marker(ax, clue, "origin")
    ax.annotate("", clue, LKP, arrowprops={"arrowstyle": "-|>", "lw": 1.2, "ls": "--"})
    box = {"boxstyle": "round,pad=0.2", "fc": "white", "ec": "none", "alpha": 0.85}
    ax.annotate(
        f"$d_{{est}}$ = {np.linalg.norm(clue):.0f} m",
        0.5 * clue,
        xytext=(-8, 8),
        textcoords="offset points",
        ha="right",
        va="bottom",
        fontsize=8,
        bbox=box,
        zorder=12,
    )
    ax.text(
        0.02,
        0.02,
        f"clue found at $T_1$ = {t_found:.0f} s;  $T_{{d,est}}$ = "
        f"$d_{{est}}/V_{{max}}$ = {new.origin_time_s:.0f} s;  $T_{{rem}}$ = "
        f"{new.elapsed_s:.0f} s",
        transform=ax.transAxes,
        fontsize=7.5,
        bbox=box,
    )
    _frame_curves(ax, [old, new], f"Relocation by a clue, 16 rays, t = {t_found:.0f} s")
    clue_mark = {"marker": "D", "ls": "", "ms": 6, "mfc": "white", "mec": "black"}
    _legend(ax, [(old_line, "curves before the clue"), (clue_mark, "clue = new LKP")])
    return fig


def curve_fit_errors(s: FigureSettings, hm: HeightMap | None = None) -> dict[int, np.ndarray]:
    """Total curve-fit error (m, summed over contours) per ray count and random offset (§V-A).

    Returns:
        ray count -> (error_offsets,) errors against ``error_reference_rays`` reference rays.
    """
    hm = _rugged(s) if hm is None else hm
    rng = np.random.default_rng(s.seed + 1)
    ref = _model(hm, s.error_reference_rays).build(LKP, s.error_time_s)
    out: dict[int, np.ndarray] = {}
    for n in s.error_rays:
        m = IsoprobabilityModel.from_profile(hm, CHILD_1_6, PredictionConfig(n_rays=int(n)))
        out[int(n)] = np.array(
            [
                curve_fit_error(m.build(LKP, s.error_time_s, rng=rng), ref).sum()
                for _ in range(s.error_offsets)
            ]
        )
    return out


def fig_fit_error(s: FigureSettings) -> Figure:
    """Fig. 9: curve-fit error range (over random ray-set offsets) and mean vs ray count."""
    errors = curve_fit_errors(s)
    n = np.array(sorted(errors))
    e = np.stack([errors[k] for k in n])
    fig, ax = _figure(width_in=5.6, height_in=4.0)
    ax.vlines(
        n,
        e.min(axis=1),
        e.max(axis=1),
        color="0.35",
        lw=5,
        alpha=0.5,
        label=f"range over {s.error_offsets} random offsets",
    )
    ax.plot(n, e.mean(axis=1), "o-", color="black", ms=4, lw=1.2, label="mean")
    ax.set_yscale("log")
    ax.set_xticks(n)
    ax.set_xlabel("number of rays")
    ax.set_ylabel("curve-fit error, sum over 10 contours (m)")
    ax.set_title(
        f"Curve-fit error vs {s.error_reference_rays}-ray reference, rugged terrain, "
        f"t = {s.error_time_s:.0f} s",
        fontsize=9,
    )
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return fig


#: name -> (function, caption). Names are the PNG file stems.
FIGURES: dict[str, tuple[Callable[[FigureSettings], Figure], str]] = {
    "fig2b_rays_flat": (
        fig_rays_flat,
        "Fig. 2(b)-like: 8 rays with equal speed PDFs on flat "
        "terrain give concentric isoprobability curves (10 %-100 %), t = 1800 s.",
    ),
    "fig3_terrain_t300": (
        fig_terrain_300,
        "Fig. 3-like: complete isoprobability curves at "
        "t = 300 s on rugged procedural terrain, 36 rays (slope law, Eq. (6)).",
    ),
    "fig3_terrain_t1800": (
        fig_terrain_1800,
        "Fig. 3 at the start of the search: t = 1800 s, 16 rays, same terrain.",
    ),
    "fig4_obstacles": (
        fig_obstacles,
        "Fig. 4-like: rays wrapped around three known circular "
        "obstacles without stretching (grey: the curves without obstacles).",
    ),
    "fig5_direction": (
        fig_direction,
        "Fig. 5-like: likely travel direction alpha_hi = 0 deg, "
        "alpha_lo = -180 deg, Q_h = 3 (Eq. (8)), flat terrain.",
    ),
    "fig6_clue": (
        fig_clue,
        "Fig. 6-like: a clue found at 2400 s relocates the curves; grey: "
        "the old curves, black: rebuilt from the clue for T_rem = T1 - d_est / V_max.",
    ),
    "fig9_fit_error": (
        fig_fit_error,
        "Fig. 9-like: curve-fit error (range over random ray-set "
        "offsets and mean) vs number of rays, against 360-ray reference curves.",
    ),
}
