"""Summaries of evaluation records: success rates with Wilson intervals, median times,
markdown tables, and the files of an evaluation (JSON, markdown, PNG plots)."""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from baselines.episodes import EpisodeResult
from wisar_env.io import atomic_write_text

__all__ = ["markdown_table", "summarise", "wilson_interval", "write_outputs"]


def wilson_interval(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion (95 % by default)."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (max(0.0, centre - half), min(1.0, centre + half))


def summarise(results: Iterable[EpisodeResult]) -> list[dict[str, Any]]:
    """One row per (policy, ray count): success rate with Wilson 95 % CI, median time etc."""
    groups: dict[tuple[str, int], list[EpisodeResult]] = {}
    for r in results:
        groups.setdefault((r.policy, r.n_rays), []).append(r)
    rows = []
    for (policy, n_rays), rs in groups.items():
        k = sum(r.found for r in rs)
        lo, hi = wilson_interval(k, len(rs))
        times = [r.time_to_find_s for r in rs if r.time_to_find_s is not None]
        rows.append(
            {
                "policy": policy,
                "n_rays": n_rays,
                "episodes": len(rs),
                "found": k,
                "success_rate": k / len(rs),
                "ci95": [lo, hi],
                "median_time_to_find_s": float(np.median(times)) if times else None,
                "mean_clues_found": float(np.mean([r.clues_found for r in rs])),
                "mean_mass_swept": float(np.mean([r.mass_swept for r in rs])),
            }
        )
    return rows


def markdown_table(rows: Sequence[dict[str, Any]]) -> str:
    """The summary as a markdown table."""
    head = (
        "| policy | rays | episodes | success | 95 % CI (Wilson) | median time to find (s) "
        "| clues found | mass swept |\n|---|---|---|---|---|---|---|---|\n"
    )
    lines = []
    for r in rows:
        med = "—" if r["median_time_to_find_s"] is None else f"{r['median_time_to_find_s']:.0f}"
        lines.append(
            f"| {r['policy']} | {r['n_rays']} | {r['episodes']} | {100 * r['success_rate']:.1f} % "
            f"| {100 * r['ci95'][0]:.1f}–{100 * r['ci95'][1]:.1f} % | {med} "
            f"| {r['mean_clues_found']:.2f} | {r['mean_mass_swept']:.3f} |"
        )
    return head + "\n".join(lines) + "\n"


def write_outputs(
    results: Sequence[EpisodeResult], out: Path, *, meta: dict[str, Any], paths_state: Any = None
) -> dict[str, Path]:
    """Write ``episodes.json``, ``summary.json``, ``summary.md`` and the PNG plots."""
    out.mkdir(parents=True, exist_ok=True)
    rows = summarise(results)
    files = {
        "episodes": out / "episodes.json",
        "summary_json": out / "summary.json",
        "summary_md": out / "summary.md",
    }
    atomic_write_text(files["episodes"], json.dumps([asdict(r) for r in results], indent=1))
    atomic_write_text(files["summary_json"], json.dumps({"meta": meta, "rows": rows}, indent=1))
    atomic_write_text(
        files["summary_md"],
        f"# Evaluation: {meta['scenario']}\n\n{markdown_table(rows)}\n"
        f"Command: `{meta['command']}`  \nWall time: {meta['wall_s']:.1f} s\n",
    )
    from baselines.plots import plot_paths, plot_success_vs_rays, plot_time_cdf

    files["time_cdf"] = plot_time_cdf(
        results, out / "time_to_find_cdf.png", time_limit_s=meta["time_limit_s"]
    )
    if len({r.n_rays for r in results}) > 1:
        files["success_vs_rays"] = plot_success_vs_rays(rows, out / "success_vs_rays.png")
    if paths_state is not None:
        files["paths"] = plot_paths(paths_state, out / "episode_paths.png")
    return files
