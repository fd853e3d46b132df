"""Figures in the manner of [M11] Figs. 2-6 and 9: saving them, and their command line.

:data:`FIGURES` (:mod:`wisar_env.viz.catalog`) names each ``fig_*`` function, which takes a
:class:`FigureSettings` (:mod:`wisar_env.viz.settings`) and returns a matplotlib ``Figure``
drawn from the real prediction code (no pyplot); both are re-exported here.
:func:`make_figures` saves them as PNGs and returns a caption per file.
``python -m wisar_env.viz.figures`` and ``docs/make_figures.py`` are thin command lines over
:func:`main`. Matplotlib is imported inside the functions only.
"""

from __future__ import annotations

import argparse
import io
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

from wisar_env.viz.catalog import FIGURES
from wisar_env.viz.catalog import curve_fit_errors as curve_fit_errors
from wisar_env.viz.catalog import fig_clue as fig_clue
from wisar_env.viz.catalog import fig_direction as fig_direction
from wisar_env.viz.catalog import fig_fit_error as fig_fit_error
from wisar_env.viz.catalog import fig_obstacles as fig_obstacles
from wisar_env.viz.catalog import fig_rays_flat as fig_rays_flat
from wisar_env.viz.catalog import fig_terrain_300 as fig_terrain_300
from wisar_env.viz.catalog import fig_terrain_1800 as fig_terrain_1800
from wisar_env.viz.settings import DEFAULT_SEED, FigureSettings
from wisar_env.viz.settings import LKP as LKP
from wisar_env.viz.style import GREY_LINE as GREY_LINE
from wisar_env.viz.style import RAY_LINE as RAY_LINE
from wisar_env.viz.style import SAMPLES as SAMPLES

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["FIGURES", "FigureSettings", "build_parser", "main", "make_figures"]

MAX_PNG_BYTES = 300_000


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
    """Command line shared by ``python -m wisar_env.viz.figures`` and ``docs/make_figures.py``."""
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
    raise SystemExit(main(prog="python -m wisar_env.viz.figures"))
