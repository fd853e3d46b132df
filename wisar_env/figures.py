"""Figures in the manner of [M11] Figs. 2-6 and 9, drawn from the real prediction code.

Each ``fig_*`` function takes a :class:`FigureSettings` and returns a matplotlib ``Figure``
(no pyplot); :func:`make_figures` saves them as PNGs and returns a caption per file.
``python -m wisar_env.figures`` and ``docs/make_figures.py`` are thin command lines over
:func:`main`. Matplotlib is imported inside the functions only.
"""

from __future__ import annotations

import argparse
import io
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from wisar_env.draw import (
    plot_curves,
    plot_marker,
    plot_obstacles,
    plot_terrain,
)
from wisar_env.lost_person import CHILD_1_6, DirectionPrior, LostPersonProfile
from wisar_env.prediction import (
    Curves,
    IsoprobabilityModel,
    PredictionConfig,
    contour_polylines,
    curve_fit_error,
)
from wisar_env.terrain import DEFAULT_CELL_SIZE_M, DEFAULT_SHAPE, HeightMap, Obstacles

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["FIGURES", "FigureSettings", "build_parser", "main", "make_figures"]

LKP = (0.0, 0.0)
DEFAULT_SEED = 2011
MAX_PNG_BYTES = 300_000


@dataclass(frozen=True, slots=True, kw_only=True)
class FigureSettings:
    """What the figures are computed on.

    Attributes:
        seed: seed of the procedural terrain (``HeightMap.generate``).
        terrain_shape: (rows, cols) of the height map.
        cell_size_m: cell size, m (the default grid is [M11]'s 513 x 513 over 3 km).
        relief_m: max - min height of the rugged terrain, m.
        error_rays: ray-set sizes of the curve-fit-error study (Fig. 9).
        error_offsets: random ray-set offsets per size.
        error_reference_rays: rays of the "true" curves (360 in [M11] §V-A).
        error_time_s: time of the curves in the error study, s.
        dpi: resolution of the saved PNGs.
    """

    seed: int = DEFAULT_SEED
    terrain_shape: tuple[int, int] = DEFAULT_SHAPE
    cell_size_m: float = DEFAULT_CELL_SIZE_M
    relief_m: float = 250.0
    error_rays: tuple[int, ...] = (3, 5, 8, 10, 15, 20, 25, 30, 40, 60)
    error_offsets: int = 20
    error_reference_rays: int = 360
    error_time_s: float = 1800.0
    dpi: int = 110

    def __post_init__(self) -> None:
        if self.error_offsets < 1 or self.error_reference_rays < 3 or self.dpi < 20:
            raise ValueError(
                "error_offsets must be >= 1, error_reference_rays >= 3 and dpi >= 20, got "
                f"{self.error_offsets}, {self.error_reference_rays}, {self.dpi}"
            )
        if not self.error_rays or min(self.error_rays) < 3:
            raise ValueError(f"error_rays must be non-empty counts >= 3, got {self.error_rays}")

    @classmethod
    def quick(cls) -> FigureSettings:
        """Coarse settings for tests and smoke runs (seconds, not tens of seconds)."""
        return cls(
            terrain_shape=(65, 65),
            cell_size_m=3000.0 / 64,
            error_rays=(3, 8),
            error_offsets=2,
            error_reference_rays=36,
            dpi=40,
        )


# --------------------------------------------------------------------------- helpers
def _rugged(s: FigureSettings) -> HeightMap:
    rng = np.random.default_rng(s.seed)
    return HeightMap.generate(
        rng, shape=s.terrain_shape, cell_size_m=s.cell_size_m, relief_m=s.relief_m
    )


def _flat(s: FigureSettings) -> HeightMap:
    return HeightMap.flat(s.terrain_shape, s.cell_size_m)


def _model(
    hm: HeightMap,
    n_rays: int,
    *,
    profile: LostPersonProfile = CHILD_1_6,
    obstacles: Obstacles | None = None,
) -> IsoprobabilityModel:
    cfg = PredictionConfig(n_rays=n_rays, ray_offset_rad=0.0)
    return IsoprobabilityModel.from_profile(hm, profile, cfg, obstacles=obstacles)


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


# --------------------------------------------------------------------------- figures
SAMPLES = 720  # polyline points per contour in the figures (smooth when zoomed)


def _draw(ax: Axes, curves: Curves, **kw: Any) -> None:
    plot_curves(ax, curves, n_samples=SAMPLES, **kw)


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


def save_png(fig: Figure, path: str | Path, dpi: int, max_bytes: int = MAX_PNG_BYTES) -> Path:
    """Save ``fig`` as a PNG; one over ``max_bytes`` (hill-shaded terrain compresses badly) is
    re-encoded with an adaptive 256-colour palette, which keeps docs and the repo small."""
    from PIL import Image

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    out = Path(path)
    if buf.tell() <= max_bytes:
        out.write_bytes(buf.getvalue())
        return out
    rgb = Image.open(io.BytesIO(buf.getvalue())).convert("RGB")
    rgb.quantize(256, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE).save(
        out, format="png", optimize=True
    )
    return out


def make_figures(
    out_dir: str | Path, settings: FigureSettings | None = None, names: Sequence[str] | None = None
) -> list[tuple[Path, str]]:
    """Draw and save figures as ``<out_dir>/<name>.png``.

    Args:
        out_dir: output folder (created).
        settings: what to compute on; the paper's grid by default.
        names: subset of :data:`FIGURES` (all by default).

    Returns:
        (path, caption) per figure written, in order.

    Raises:
        ValueError: on an unknown figure name.
    """
    s = settings or FigureSettings()
    chosen = list(FIGURES) if names is None else list(names)
    unknown = [n for n in chosen if n not in FIGURES]
    if unknown:
        raise ValueError(f"unknown figure name(s) {unknown}; allowed {list(FIGURES)}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name in chosen:
        func, caption = FIGURES[name]
        path = out / f"{name}.png"
        save_png(func(s), path, s.dpi)
        written.append((path, caption))
    return written


def build_parser(prog: str, description: str, default_out: str) -> argparse.ArgumentParser:
    """Command line shared by ``python -m wisar_env.figures`` and ``docs/make_figures.py``."""
    p = argparse.ArgumentParser(prog=prog, description=description)
    p.add_argument("--out", default=default_out, help=f"output folder (default: {default_out})")
    p.add_argument(
        "--only",
        nargs="+",
        metavar="NAME",
        choices=list(FIGURES),
        help=f"draw only these figures: {', '.join(FIGURES)}",
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="coarse terrain and a small error study (a smoke run, seconds)",
    )
    p.add_argument("--seed", type=int, default=DEFAULT_SEED, help="terrain seed")
    return p


def main(
    argv: Sequence[str] | None = None,
    *,
    prog: str = "make_figures",
    default_out: str = "docs/figures",
) -> int:
    """Parse ``argv``, draw the figures and print one line (path: caption) per PNG."""
    args = build_parser(
        prog, "Draw [M11]-style figures of the isoprobability-curve model.", default_out
    ).parse_args(argv)
    s = FigureSettings.quick() if args.quick else FigureSettings()
    s = replace(s, seed=args.seed)
    t0 = time.perf_counter()
    for path, caption in make_figures(args.out, s, args.only):
        print(f"{path}: {caption}")
    print(
        f"wrote {len(args.only or FIGURES)} figure(s) to {args.out} in "
        f"{time.perf_counter() - t0:.1f} s"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main(prog="python -m wisar_env.figures"))
