"""PNG plots of evaluation results (matplotlib, Agg; imported lazily by the evaluator)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "found_by_curves",
    "new_figure",
    "plot_paths",
    "plot_success_vs_rays",
    "plot_time_cdf",
    "save_png",
]


def save_png(path: Path, draw: Any) -> None:
    """Write a PNG atomically (a kill or a full disk leaves the previous file); a failure is an
    :class:`OSError` naming ``path`` (:func:`baselines.evaluation.outputs.write_file`)."""
    from baselines.evaluation.outputs import write_file

    write_file(path, draw)


def new_figure(size: tuple[float, float] = (6.4, 4.2)) -> Any:
    """A matplotlib Figure on the Agg canvas (no display, no global pyplot state)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _figure(size: tuple[float, float] = (6.4, 4.2)) -> tuple[Any, Any]:
    fig = new_figure(size)
    return fig, fig.add_subplot()


def found_by_curves(
    results: Sequence[Any], time_limit_s: float
) -> dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """Per ``"policy (n rays)"``: the step curve ``(t_s, fraction)`` of ALL its episodes found
    by each search time, from 0 through every find to the time limit (post steps)."""
    from baselines.evaluation.stats import found_by

    groups: dict[str, list[Any]] = {}
    for r in results:
        groups.setdefault(f"{r.policy} ({r.n_rays} rays)", []).append(r)
    curves = {}
    for label, rs in groups.items():
        t = np.sort([r.time_to_find_s for r in rs if r.found and r.time_to_find_s is not None])
        x = np.concatenate([[0.0], t, [float(time_limit_s)]])
        curves[label] = (x, np.asarray(found_by(rs, x), dtype=np.float64))
    return curves


def plot_time_cdf(results: Sequence[Any], path: Path, *, time_limit_s: float) -> Path:
    """The fraction of ALL episodes found by each search time (the planner's probability of
    success over time, :func:`found_by_curves`), one step curve per policy and ray count; it
    ends at the success rate, at the time limit (marked)."""
    fig, ax = _figure()
    for label, (x, y) in found_by_curves(results, time_limit_s).items():
        ax.step(x / 60.0, 100.0 * y, where="post", label=label)
    ax.axvline(time_limit_s / 60.0, color="k", ls=":", lw=1, label="time limit")
    ax.set(
        xlabel="time since the search started (min)",
        ylabel="episodes found by then (% of all)",
        xlim=(0, 1.02 * time_limit_s / 60.0),
        ylim=(0, 100),
        title="Probability of success over search time",
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    save_png(path, lambda f: fig.savefig(f, format="png"))
    return path


def plot_success_vs_rays(rows: Sequence[dict[str, Any]], path: Path) -> Path:
    """Success rate with Wilson 95 % intervals against the number of rays (Table II)."""
    fig, ax = _figure()
    for policy in sorted({r["policy"] for r in rows}):
        rs = sorted((r for r in rows if r["policy"] == policy), key=lambda r: r["n_rays"])
        n = np.array([r["n_rays"] for r in rs])
        p = np.array([100 * r["success_rate"] for r in rs])
        lo = p - np.array([100 * r["ci95"][0] for r in rs])
        hi = np.array([100 * r["ci95"][1] for r in rs]) - p
        ax.errorbar(n, p, yerr=[lo, hi], marker="o", capsize=3, label=policy)
    paper = {3: 45, 5: 59, 10: 65, 15: 90, 25: 97, 40: 100}
    ax.plot(list(paper), list(paper.values()), "k--", marker="s", label="[M11] Table II")
    ax.set(
        xlabel="number of rays",
        ylabel="search success (%)",
        ylim=(0, 105),
        title="Success rate vs ray count",
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    save_png(path, lambda f: fig.savefig(f, format="png"))
    return path


def plot_paths(state: Any, path: Path) -> Path:
    """The final frame of one episode with robot and target paths (cf. [M11] Fig. 13)."""
    from PIL import Image

    from wisar_env.viz.frames import render_frame

    frame = render_frame(state, size_px=(800, 800), view="auto", trails=True)
    save_png(path, lambda f: Image.fromarray(frame).save(f, format="PNG"))
    return path
