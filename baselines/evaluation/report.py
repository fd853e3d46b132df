"""Summaries of evaluation records: success rates with Wilson intervals, median times, the
paired comparison of each policy with a reference on the same episodes, the times by which a
share of all episodes is found, markdown tables, and the files of an evaluation (JSON,
markdown, PNG plots)."""

from __future__ import annotations

import json
from collections.abc import Iterable, Sequence
from dataclasses import asdict, fields
from pathlib import Path
from typing import Any

import numpy as np

from baselines.evaluation.episodes import EpisodeResult
from baselines.evaluation.outputs import write_text
from baselines.evaluation.stats import compare_paired, ttf_quantiles, wilson_interval

__all__ = [
    "BOOTSTRAP",
    "FOUND_BY_PERCENTS",
    "add_paired",
    "groups_markdown",
    "markdown_table",
    "paired_note",
    "quantile_table",
    "reference_policy",
    "summarise",
    "summarise_groups",
    "summarise_paired",
    "summarise_teams",
    "summary_body",
    "summary_markdown",
    "teams_markdown",
    "write_outputs",
]

#: The shares of all episodes whose search time is tabulated (:func:`quantile_table`).
FOUND_BY_PERCENTS = (25, 50, 75, 90)
#: The paired bootstrap of :func:`add_paired` (recorded in ``summary.json``).
BOOTSTRAP: dict[str, Any] = {"n_boot": 2000, "seed": 0, "level": 0.95, "interval": "percentile"}


def summarise(results: Iterable[EpisodeResult]) -> list[dict[str, Any]]:
    """One row per (policy, ray count): success rate with Wilson 95 % CI, median time to find
    (of the finds), the time by which 25/50/75/90 % of all episodes are found, etc."""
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
                "found_by_s": {str(p): t for p, t in ttf_quantiles(rs, FOUND_BY_PERCENTS).items()},
            }
        )
    return rows


def reference_policy(results: Iterable[EpisodeResult]) -> str | None:
    """The policy the others are compared with: ``basic_motion`` if it ran, else the first
    (None when only one policy ran)."""
    order = list(dict.fromkeys(r.policy for r in results))
    if len(order) < 2:
        return None
    return "basic_motion" if "basic_motion" in order else order[0]


def add_paired(
    rows: Sequence[dict[str, Any]],
    results: Sequence[EpisodeResult],
    *,
    limit_s: float,
    reference: str | None = None,
) -> list[dict[str, Any]]:
    """``rows`` with ``paired``: each policy against ``reference`` (default
    :func:`reference_policy`) at its ray count (:func:`baselines.evaluation.stats.compare_paired`
    with :data:`BOOTSTRAP`, times since the search started with misses at ``limit_s``) and the
    reference's name; None for the reference's own rows, for a single policy, or without
    common episodes."""
    ref = reference if reference is not None else reference_policy(results)
    out = []
    for row in rows:
        paired = None
        if ref is not None and row["policy"] != ref:
            mine = [r for r in results if (r.policy, r.n_rays) == (row["policy"], row["n_rays"])]
            base = [r for r in results if (r.policy, r.n_rays) == (ref, row["n_rays"])]
            n_boot, seed = int(BOOTSTRAP["n_boot"]), int(BOOTSTRAP["seed"])
            cmp = compare_paired(base, mine, limit_s, n_boot=n_boot, seed=seed)
            paired = None if cmp is None else {"reference": ref, **cmp}
        out.append({**row, "paired": paired})
    return out


def markdown_table(rows: Sequence[dict[str, Any]]) -> str:
    """The summary as a markdown table; with the paired comparisons of :func:`add_paired`
    (columns beside the rate) when a row has one."""
    refs = sorted({r["paired"]["reference"] for r in rows if r.get("paired")})
    head = (
        "| policy | rays | episodes | success | 95 % CI (Wilson) | median time to find (s) "
        "| clues found | mass swept |"
    )
    rule = "|---|---|---|---|---|---|---|---|"
    if refs:
        head += (
            f" vs {refs[0]}: found by {refs[0]} only / by this only | McNemar p "
            "| Δ median time (s), 95 % CI | Δ mean time (s), 95 % CI |"
        )
        rule += "---|---|---|---|"
    lines = []
    for r in rows:
        med = "—" if r["median_time_to_find_s"] is None else f"{r['median_time_to_find_s']:.0f}"
        line = (
            f"| {r['policy']} | {r['n_rays']} | {r['episodes']} | {100 * r['success_rate']:.1f} % "
            f"| {100 * r['ci95'][0]:.1f}–{100 * r['ci95'][1]:.1f} % | {med} "
            f"| {r['mean_clues_found']:.2f} | {r['mean_mass_swept']:.3f} |"
        )
        lines.append(line + (_paired_cells(r.get("paired")) if refs else ""))
    return head + "\n" + rule + "\n" + "\n".join(lines) + "\n"


def _paired_cells(paired: dict[str, Any] | None) -> str:
    """The four paired columns of a row (dashes for the reference)."""
    if paired is None:
        return " — | — | — | — |"

    def diff(v: Sequence[float]) -> str:
        return f"{v[0]:+.0f} ({v[1]:+.0f} to {v[2]:+.0f})"

    return (
        f" {paired['only_reference']} / {paired['only_this']} | {paired['mcnemar_p']:.2g} "
        f"| {diff(paired['median_ttf_diff_s'])} | {diff(paired['mean_ttf_diff_s'])} |"
    )


def paired_note(rows: Sequence[dict[str, Any]], limit_s: float) -> str:
    """What the paired columns mean (empty without them)."""
    refs = sorted({r["paired"]["reference"] for r in rows if r.get("paired")})
    if not refs:
        return ""
    return (
        f"Paired on the same episodes (the same rays, grid index and seed) with {refs[0]}: "
        "the episodes found by one of the two only, McNemar's exact two-sided test on them, and "
        "this policy's median and mean time to find minus the reference's, in s since the "
        f"search started, a miss counted at the time limit ({limit_s:.0f} s), with a "
        f"{100 * float(BOOTSTRAP['level']):.0f} % {BOOTSTRAP['interval']} paired bootstrap "
        f"interval ({BOOTSTRAP['n_boot']} resamples, seed {BOOTSTRAP['seed']}).\n"
    )


def quantile_table(rows: Sequence[dict[str, Any]], limit_s: float) -> str:
    """Markdown: the search time by which 25/50/75/90 % of ALL episodes are found."""
    cols = " | ".join(f"{p} %" for p in FOUND_BY_PERCENTS)
    lines = [
        f"Time by which a share of all episodes is found (s since the search started; time "
        f"limit {limit_s:.0f} s; not reached: fewer found within the limit):",
        "",
        f"| policy | rays | {cols} |",
        "|---|---|" + "---|" * len(FOUND_BY_PERCENTS),
    ]
    for r in rows:
        cells = [r["found_by_s"][str(p)] for p in FOUND_BY_PERCENTS]
        text = " | ".join("not reached" if t is None else f"{t:.0f}" for t in cells)
        lines.append(f"| {r['policy']} | {r['n_rays']} | {text} |")
    return "\n".join(lines) + "\n"


def summarise_paired(
    results: Sequence[EpisodeResult], limit_s: float, reference: str | None = None
) -> list[dict[str, Any]]:
    """:func:`summarise` with :func:`add_paired` (the rows of ``summary.json``)."""
    return add_paired(summarise(results), results, limit_s=limit_s, reference=reference)


def summary_body(rows: Sequence[dict[str, Any]], limit_s: float) -> str:
    """The table, what its paired columns mean (if any) and the table of quantiles."""
    note = paired_note(rows, limit_s)
    table = f"{markdown_table(rows)}\n" + (f"{note}\n" if note else "")
    return table + quantile_table(rows, limit_s)


def summary_markdown(rows: Sequence[dict[str, Any]], meta: dict[str, Any]) -> str:
    """``summary.md``: the table, what its paired columns mean, the quantiles, the command."""
    return (
        f"# Evaluation: {meta['scenario']}\n\n{summary_body(rows, float(meta['time_limit_s']))}\n"
        f"Command: `{meta['command']}`  \nWall time: {meta['wall_s']:.1f} s\n"
    )


def summarise_groups(
    records: Sequence[dict[str, Any]], key: str, limit_s: float | None = None,
    reference: str | None = None, order: Sequence[Any] | None = None,
) -> list[dict[str, Any]]:  # fmt: skip
    """:func:`summarise` per value of the records' field ``key`` (``robots``: a protocol test,
    ``training.protocol``; ``world``: the robustness study), each row with its ``key``; with
    the time limit ``limit_s``, also each policy's paired comparison with ``reference``
    (default: basic motion, else the first policy) on the same episodes (:func:`add_paired`).
    Groups come in ``order`` (the values present), else in sorted order of ``key``."""
    names = [f.name for f in fields(EpisodeResult)]
    rows = []
    for value in _ordered({r[key] for r in records}, order):
        group = [EpisodeResult(**{k: r[k] for k in names}) for r in records if r[key] == value]
        group_rows = summarise(group)
        if limit_s is not None:
            group_rows = add_paired(group_rows, group, limit_s=limit_s, reference=reference)
        rows += [{key: value, **row} for row in group_rows]
    return rows


def summarise_teams(
    records: Sequence[dict[str, Any]], limit_s: float | None = None, reference: str | None = None
) -> list[dict[str, Any]]:
    """:func:`summarise_groups` by team size (``robots``)."""
    return summarise_groups(records, "robots", limit_s, reference)


def _ordered(values: set[Any], order: Sequence[Any] | None) -> list[Any]:
    """``values`` in ``order`` (those it lists), else sorted."""
    return sorted(values) if order is None else [v for v in order if v in values]


def groups_markdown(
    rows: Sequence[dict[str, Any]], key: str, title: Any, limit_s: float | None = None,
    order: Sequence[Any] | None = None,
) -> str:  # fmt: skip
    """Rows of :func:`summarise_groups` as markdown: one :func:`markdown_table` per group
    under the bold heading ``title(value)``, in ``order`` (else sorted; with the time limit
    ``limit_s``, s, its
    :func:`quantile_table` too), and what the paired columns mean when there are any."""
    parts = []
    for value in _ordered({r[key] for r in rows}, order):
        group = [r for r in rows if r[key] == value]
        quantiles = "" if limit_s is None else "\n" + quantile_table(group, limit_s)
        parts.append(f"**{title(value)}**\n\n" + markdown_table(group) + quantiles)
    note = paired_note(rows, limit_s) if limit_s is not None else ""
    return "\n".join(parts) + (f"\n{note}" if note else "")


def teams_markdown(rows: Sequence[dict[str, Any]], limit_s: float | None = None) -> str:
    """Rows of :func:`summarise_teams` as markdown (:func:`groups_markdown`, one table per
    team size)."""
    return groups_markdown(rows, "robots", lambda n: f"{n} robots", limit_s)


def write_outputs(
    results: Sequence[EpisodeResult],
    out: Path,
    *,
    meta: dict[str, Any],
    paths_state: Any = None,
    rows: Sequence[dict[str, Any]] | None = None,
    plots: bool = True,
) -> dict[str, Path]:
    """Write ``episodes.json``, ``summary.json``, ``summary.md`` and the PNG plots (unless
    ``plots`` is False: then matplotlib is not imported), in that order, each atomically
    (:mod:`baselines.evaluation.outputs`: a failure names its file and leaves the files before
    it whole).

    Args:
        results: The episodes.
        out: The folder.
        meta: The run's record (``scenario``, ``command``, ``wall_s``, ``time_limit_s``, ...);
            the bootstrap's settings are added to it in ``summary.json``.
        paths_state: The episode whose paths are drawn (None: no ``episode_paths.png``).
        rows: :func:`summarise_paired` of ``results`` if already computed.
    """
    out.mkdir(parents=True, exist_ok=True)
    limit = float(meta["time_limit_s"])
    rows = list(rows) if rows is not None else summarise_paired(results, limit)
    files = {
        "episodes": out / "episodes.json",
        "summary_json": out / "summary.json",
        "summary_md": out / "summary.md",
    }
    summary = {"meta": {**meta, "paired_bootstrap": dict(BOOTSTRAP)}, "rows": rows}
    write_text(files["episodes"], json.dumps([asdict(r) for r in results], indent=1))
    write_text(files["summary_json"], json.dumps(summary, indent=1))
    write_text(files["summary_md"], summary_markdown(rows, meta))
    if not plots:
        return files
    from baselines.evaluation.plots import plot_paths, plot_success_vs_rays, plot_time_cdf

    files["time_cdf"] = plot_time_cdf(results, out / "time_to_find_cdf.png", time_limit_s=limit)
    if len({r.n_rays for r in results}) > 1:
        files["success_vs_rays"] = plot_success_vs_rays(rows, out / "success_vs_rays.png")
    if paths_state is not None:
        files["paths"] = plot_paths(paths_state, out / "episode_paths.png")
    return files
