"""Every published table recomputed from the shipped episodes (docs/data/*.jsonl.gz).

The pages are docs/results.md, docs/real_terrain.md, docs/training.md and README.md's results
table. Each check reads a page's markdown table (found by the text before it) or sentence,
recomputes it from the episodes with the evaluator's own code
(``baselines.evaluation.report.summarise``
and ``markdown_table``, ``baselines.studies.paper.vb_table`` / ``rays_table``) and reports every
cell
that differs, naming the page, the row and both values. The controls alter one number of a
page and expect the check to catch it.

A table in the evaluator's format is recomputed with the paired comparisons its summary
prints (``baselines.evaluation.report.summarise_paired``: the episodes found by one side only,
McNemar's exact p, the paired bootstrap intervals of the differences in time to find), so a page's
paired columns and the sentences quoting them are checked like its rates.
"""

from __future__ import annotations

import csv
import gzip
import hashlib
import importlib.util
import json
import math
import re
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, fields
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from baselines.evaluation.benchmark import TASKS
from baselines.evaluation.episodes import EpisodeResult
from baselines.evaluation.report import (
    markdown_table,
    quantile_table,
    summarise,
    summarise_paired,
    wilson_interval,
)
from baselines.evaluation.stats import compare_paired, mcnemar_exact, pair_episodes
from baselines.studies.paper import hypotheses_table, rays_table, vb_table

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "docs" / "data"
RESULT_FIELDS = [f.name for f in fields(EpisodeResult)]


def _ship_data_module():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location("ship_data", ROOT / "docs/ship_data.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules["ship_data"] = mod
    spec.loader.exec_module(mod)
    return mod


ship_data = _ship_data_module()


# ----------------------------------------------------------------------------- reading
@cache
def episodes(name: str) -> tuple[dict[str, Any], ...]:
    """The records of ``docs/data/<name>.jsonl.gz``."""
    return tuple(ship_data.read_episodes(name, DATA))


def results(records: Sequence[dict[str, Any]]) -> list[EpisodeResult]:
    """The records as the evaluator's :class:`EpisodeResult` (extra keys dropped)."""
    return [EpisodeResult(**{k: r[k] for k in RESULT_FIELDS}) for r in records]


def of_policy(name: str, policy: str) -> list[dict[str, Any]]:
    return [r for r in episodes(name) if r["policy"] == policy]


def page_text(page: str) -> str:
    return (ROOT / page).read_text(encoding="utf-8")


@dataclass(frozen=True)
class Table:
    """A markdown table: its header cells and its rows (the separator line dropped)."""

    header: list[str]
    rows: list[list[str]]

    def row(self, label: str) -> list[str] | None:
        """The row whose first cell is ``label``, else the one that starts with it (markup
        ignored)."""
        for hits in ([r for r in self.rows if plain(r[0]) == label],
                     [r for r in self.rows if plain(r[0]).startswith(label)]):  # fmt: skip
            if hits:
                return hits[0] if len(hits) == 1 else None
        return None


def plain(cell: str) -> str:
    """A cell without emphasis or code markup."""
    return cell.replace("**", "").replace("`", "").strip()


def split_row(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def table_after(text: str, *anchors: str) -> Table:
    """The first table after ``anchors`` (each found after the previous one)."""
    pos = 0
    for anchor in anchors:
        found = text.find(anchor, pos)
        if found < 0:
            raise AssertionError(f"no {anchor!r} on the page")
        pos = found + len(anchor)
    lines = text[pos:].splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.lstrip().startswith("|"))
    block = []
    for ln in lines[start:]:
        if not ln.lstrip().startswith("|"):
            break
        block.append(split_row(ln))
    body = [r for r in block[1:] if not all(set(c) <= set("-: ") for c in r)]
    return Table(block[0], body)


# ----------------------------------------------------------------------------- comparing
def differ(page: str, row: str, column: str, shown: str, computed: str) -> list[str]:
    """One line naming the page, the row, the column and both values; none if they agree."""
    if plain(shown) == plain(computed):
        return []
    return [
        f"{page}, row {row!r}, {column}: the page shows {plain(shown)!r}, "
        f"the data give {plain(computed)!r}"
    ]


#: The time limit of every shipped run (``paper_example``'s and ``jacksboro``'s two hours of
#: search), at which the paired statistics count a miss.
LIMIT_S = 7200.0
#: A table row's data: (shipped file, policy), or (shipped file, policy, team size) for the
#: protocol test, which plays every policy with several team sizes.
Source = tuple[str, str] | tuple[str, str, int]


def source_records(src: Source) -> list[dict[str, Any]]:
    name, policy, *robots = src
    return [r for r in of_policy(name, policy) if not robots or r["robots"] == robots[0]]


def evaluator_cells(sources: Mapping[str, Source]) -> dict[str, dict[str, str]]:
    """Each source's row of ``markdown_table`` and of ``quantile_table`` by column name: what
    ``wisar-eval`` prints for these policies played together, the paired columns against basic
    motion (else the first source) and the times by which 25 / 50 / 75 / 90 % are found
    included."""
    recs = [r for s in sources.values() for r in results(source_records(s))]
    rows = summarise_paired(recs, LIMIT_S)
    by_policy: dict[str, dict[str, str]] = {}
    for table in (markdown(markdown_table(rows)), markdown(quantile_table(rows, LIMIT_S))):
        for r in table.rows:
            by_policy.setdefault(plain(r[0]), {}).update(zip(table.header, r, strict=True))
    return {key: by_policy[src[1]] for key, src in sources.items()}


def check_evaluator_table(
    page: str, text: str, anchors: Sequence[str], sources: Mapping[str, Source],
    not_data: Sequence[str] = (),
) -> list[str]:  # fmt: skip
    """A table in the evaluator's format: each row ``label -> Source``; the columns the
    evaluator prints are compared (others, e.g. v0.1's, are history)."""
    out: list[str] = []
    table = table_after(text, *anchors)
    computed = evaluator_cells(sources)
    for r in table.rows:
        label = plain(r[0])
        keys = sorted((k for k in sources if label.startswith(k)), key=len, reverse=True)
        if not keys and not any(label.startswith(n) for n in not_data):
            out.append(f"{page}, row {label!r}: no shipped data for this row")
        if len(r) != len(table.header):
            out.append(f"{page}, row {label!r}: {len(r)} cells under {len(table.header)} columns")
        for key in keys[:1]:
            cells = computed[key]
            for col in table.header:
                if col not in cells and ("McNemar" in col or col.startswith(("vs ", "Δ"))):
                    out.append(f"{page}, row {label!r}: paired column {col!r} not computed")
            for col, shown in zip(table.header, r, strict=False):
                if col in cells and col != "policy":
                    out += differ(page, label, col, shown, cells[col])
    for key in sources:
        if table.row(key) is None:
            out.append(f"{page}: no single row {key!r} in the table after {anchors[-1]!r}")
    return out


def check_same_table(page: str, shown: Table, computed: Table) -> list[str]:
    """Two tables cell by cell (rows matched by position, named by their first cells)."""
    out: list[str] = []
    if len(shown.rows) != len(computed.rows):
        out.append(f"{page}: {len(shown.rows)} rows shown, {len(computed.rows)} computed")
    for i, (a, b) in enumerate(zip(shown.header, computed.header, strict=False)):
        out += differ(page, "header", f"column {i + 1}", a, b)
    n_key = 2 if computed.header[1:2] == ["robots"] else 1  # the §V-B study: head start, team
    for srow, crow in zip(shown.rows, computed.rows, strict=False):
        label = " / ".join(plain(c) for c in crow[:n_key])
        for col, a, b in zip(computed.header, srow, crow, strict=False):
            out += differ(page, label, col, a, b)
    return out


NUMBER = r"([0-9]+(?:[.,][0-9]+)*(?:e-?[0-9]+)?(?:–[0-9]+(?:[.,][0-9]+)*)?)"


def check_claims(page: str, text: str, claims: Sequence[tuple[str, Sequence[str]]]) -> list[str]:
    """Sentences with numbers: each ``{}`` of a claim is a number on the page, compared with
    the computed string in its place (whitespace and line breaks ignored)."""
    out: list[str] = []
    flat = " ".join(text.split())
    for pattern, computed in claims:
        parts = [re.escape(re.sub(r"\s+", " ", p)) for p in pattern.split("{}")]
        m = re.search(NUMBER.join(parts), flat)
        if m is None:
            out.append(f"{page}: no sentence {pattern!r}")
            continue
        for shown, value in zip(m.groups(), computed, strict=True):
            out += differ(page, pattern, "number", shown, value)
    return out


def assert_none(found: list[str]) -> None:
    assert not found, "page and data disagree:\n" + "\n".join(found)


# ----------------------------------------------------------------------------- the pages
def pct(x: float, digits: int = 1) -> str:
    return f"{100 * x:.{digits}f}"


def ci(k: int, n: int, digits: int = 1) -> str:
    lo, hi = wilson_interval(k, n)
    return f"{pct(lo, digits)}–{pct(hi, digits)}"


def rate(records: Sequence[dict[str, Any]]) -> float:
    return summarise(results(records))[0]["success_rate"]


RESULTS_TABLES: list[tuple[tuple[str, ...], dict[str, tuple[str, str]], tuple[str, ...]]] = [
    (
        ("## The headline grid",),
        {p: ("policies", p) for p in ("basic_motion", "nonprobabilistic", "sweep", "random")},
        (),
    ),
    (
        ("## The headline grid", "Time by which a share of all episodes is found"),
        {p: ("policies", p) for p in ("basic_motion", "nonprobabilistic", "sweep", "random")},
        (),
    ),
    (
        ("## §V-B: probabilistic",),
        {
            "basic_motion": ("vb", "basic_motion"),
            "nonprobabilistic": ("vb", "nonprobabilistic"),
            "random": ("vb", "random"),
        },
        ("[M11]",),
    ),
    (
        ("## Team size 6",),
        {p: ("robots6", p) for p in ("basic_motion", "nonprobabilistic", "random")},
        (),
    ),
]

PPO_8M, PPO_FINAL = "ppo:training/checkpoints/ppo_paper6_8M", "ppo:training/checkpoints/ppo_paper6"
TRAINING_SOURCES = {
    "basic_motion": ("robots6", "basic_motion"),
    "PPO, 8 M": ("ppo6_8M", PPO_8M),
    "nonprobabilistic": ("robots6", "nonprobabilistic"),
    "PPO (final": ("ppo6_final", PPO_FINAL),
    "random": ("robots6", "random"),
}


#: The 6-robot quantile table names its rows as the summary does.
PPO_QUANTILE_SOURCES = {
    p: ("robots6", p) for p in ("basic_motion", "nonprobabilistic", "random")
} | {PPO_8M: ("ppo6_8M", PPO_8M), PPO_FINAL: ("ppo6_final", PPO_FINAL)}


def check_results_tables(text: str) -> list[str]:
    out: list[str] = []
    for anchors, sources, not_data in RESULTS_TABLES:
        out += check_evaluator_table("docs/results.md", text, anchors, sources, not_data)
    return out


def found_by_speed(records: Sequence[dict[str, Any]]) -> dict[str, int]:
    out: dict[str, int] = {}
    for r in sorted(records, key=lambda r: r["target_speed_mps"]):
        key = f"{r['target_speed_mps']:.3f}"
        out[key] = out.get(key, 0) + int(r["found"])
    return out


def check_found_by_speed(text: str) -> list[str]:
    page, out = "docs/results.md", []
    table = table_after(text, "Found, out of 50, by target speed")
    for policy in ("basic_motion", "nonprobabilistic", "random"):
        counts = found_by_speed(of_policy("vb", policy))
        row = table.row(policy)
        if row is None:
            out.append(f"{page}: no row {policy!r} in the table of finds by speed")
            continue
        out += differ(page, "speed (m/s)", "speeds", " ".join(table.header[1:]), " ".join(counts))
        for speed, shown, k in zip(table.header[1:], row[1:], counts.values(), strict=False):
            out += differ(page, policy, f"{speed} m/s", shown, str(k))
    return out


@cache
def study_records(name: str) -> tuple[dict[str, Any], ...]:
    """A study's records as ``baselines.studies.paper`` builds them: condition, summary,
    episodes."""
    groups: dict[str, list[dict[str, Any]]] = {}
    for r in episodes(name):
        groups.setdefault(json.dumps(r["condition"], sort_keys=True), []).append(r)
    return tuple(
        {"condition": json.loads(key), "summary": summarise(results(rs))[0], "episodes": rs}
        for key, rs in groups.items()
    )


def markdown(table: str) -> Table:
    return table_after("\n" + table, "\n")


STUDIES: list[tuple[tuple[str, ...], str, Callable[[Sequence[dict[str, Any]]], str]]] = [
    (("### §V-B as a study",), "study_vb", vb_table),
    (("## Table II", "Ours, basic motion"), "study_rays", rays_table),
    (("## Table II", "`basic_motion_follow_curve`"), "study_rays_follow", rays_table),
    (("### The open hypotheses",), "study_table2", hypotheses_table),
]


def check_studies(text: str) -> list[str]:
    out: list[str] = []
    for anchors, name, make_table in STUDIES:
        computed = markdown(make_table(study_records(name)))
        out += check_same_table("docs/results.md", table_after(text, *anchors), computed)
    return out


def cell(name: str, policy: str, head_s: float, robots: int) -> dict[str, Any]:
    """One cell of the §V-B study: its summary row."""
    for rec in study_records(name):
        lab = rec["condition"]["labels"]
        if (rec["condition"]["policy"], lab["head_start_s"], lab["n_robots"]) == (
            policy,
            head_s,
            robots,
        ):
            return rec["summary"]
    raise AssertionError(f"no study cell {policy} {head_s} {robots}")


def vb_study_claims() -> list[tuple[str, Sequence[str]]]:
    def sr(policy: str, head: float, n: int) -> float:
        return 100 * cell("study_vb", policy, head, n)["success_rate"]

    cells = [(h, n) for h in (900.0, 1800.0, 3600.0, 5400.0) for n in (6, 10, 19)]
    gap = {c: sr("basic_motion", *c) - sr("nonprobabilistic", *c) for c in cells}
    widest = max(gap, key=lambda c: gap[c])
    bare = [sr("basic_motion_no_shelters", *c) - sr("nonprobabilistic_no_shelters", *c)
            for c in cells]  # fmt: skip
    assert min(bare) > 0, "the curves are not ahead in every cell without shelter trips"

    def bare_pair(head: float, n: int) -> list[str]:
        return [
            f"{sr(p + '_no_shelters', head, n):.0f}" for p in ("basic_motion", "nonprobabilistic")
        ]

    return [
        ("largest gap, {} % vs {} % at {} s with {} robots",
         [f"{sr('basic_motion', *widest):.0f}", f"{sr('nonprobabilistic', *widest):.0f}",
          f"{widest[0]:.0f}", str(widest[1])]),
        ("for 19 robots at 5400 s: {} % with them, {} % without",
         [f"{sr('basic_motion', 5400.0, 19):.0f}", bare_pair(5400.0, 19)[0]]),
        ("{} % vs {} % at the paper's 1800 s head start with 19 robots", bare_pair(1800.0, 19)),
        ("{} % vs {} % at 3600 s", bare_pair(3600.0, 19)),
        ("{} % vs {} % at 5400 s with 6 robots", bare_pair(5400.0, 6)),
        ("in every one of the {} cells, by {} to {} points",
         [str(len(cells)), f"{min(bare):.0f}", f"{max(bare):.0f}"]),
    ]  # fmt: skip


def sec6_claims() -> list[tuple[str, Sequence[str]]]:
    recs = episodes("sec6")
    t = np.array([r["found_at_s"] for r in recs if r["found"]])
    k, n = len(t), len(recs)
    q = {
        p: f"{v:.0f}"
        for p, v in zip((25, 75, 5, 95), np.percentile(t, [25, 75, 5, 95]), strict=True)
    }
    relocated = sum(r["clues_found"] >= 1 for r in recs)  # every clue found relocates the curves
    return [
        ("finds the child in **{} of {}** runs", [str(k), str(n)]),
        ("(Wilson 95 % interval {} %)", [ci(k, n)]),
        ("at t = {} s median (quartiles {} s and {} s, 5th–95th percentile {} s, range {} s)",
         [f"{np.median(t):.0f}", q[25], q[75], f"{q[5]}–{q[95]}", f"{t.min():.0f}–{t.max():.0f}"]),
        ("the paper's 3519 s lies at our {}rd percentile", [f"{100 * np.mean(t < 3519.0):.0f}"]),
        ("Mean clues found {};", [f"{np.mean([r['clues_found'] for r in recs]):.2f}"]),
        ("relocated the prediction in {} of the {} runs", [str(relocated), str(n)]),
    ]  # fmt: skip


def vb_claims() -> list[tuple[str, Sequence[str]]]:
    bm, npb = of_policy("vb", "basic_motion"), of_policy("vb", "nonprobabilistic")
    by_speed = found_by_speed(bm)
    (s1, k1), (s2, k2) = list(by_speed.items())[:2]
    return [
        ("The {} people missed", [str(len(bm) - sum(r["found"] for r in bm))]),
        ("{} are the slowest walkers ({} m/s)", [str(50 - k1), s1]),
        ("{} more walk at the next decile's {} m/s", [str(50 - k2), s2]),
        ("raises success by {} points", [f"{100 * (rate(bm) - rate(npb)):.0f}"]),
        ("Goal (≥ 70 %) met: {} %", [pct(rate(of_policy("robots6", "basic_motion")))]),
        ("({} % for the better one)", [pct(rate(of_policy("ppo6_8M", PPO_8M)))]),
    ]


def check_results_page(text: str) -> list[str]:
    """docs/results.md: every table and the numbers of its prose."""
    claims = vb_claims() + vb_study_claims() + sec6_claims()
    return (
        check_results_tables(text)
        + check_found_by_speed(text)
        + check_studies(text)
        + check_claims("docs/results.md", text, claims)
    )


def check_real_terrain_page(text: str) -> list[str]:
    page, out = "docs/real_terrain.md", []
    for scenario in ("jacksboro", "paper_example"):
        src = {"basic_motion": (f"real_terrain_{scenario}", "basic_motion")}
        anchors = ("<!-- results -->", f"`{scenario}` (")
        out += check_evaluator_table(page, text, anchors, src)
        out += check_evaluator_table(page, text, (*anchors, "Time by which a share"), src)
    rates = [pct(rate(episodes(f"real_terrain_{s}"))) for s in ("jacksboro", "paper_example")]
    claims = [
        ("{} % on `jacksboro` against {} % on the procedural", rates),
        ("(median {}°, 99th percentile {}°, steepest cell {}°)", tile_slopes()),
    ]
    return out + check_claims(page, text, claims)


def tile_slopes() -> list[str]:
    """Median, 99th percentile and maximum slope of the shipped tile at its cells (degrees)."""
    from wisar_env.real_terrain import jacksboro_heightmap

    hm = jacksboro_heightmap()
    gy, gx = np.gradient(hm.heights_m.astype(np.float64), hm.cell_size_m, hm.cell_size_m)
    deg = np.degrees(np.arctan(np.hypot(gx, gy)))
    p50, p99 = np.percentile(deg, [50, 99])
    return [f"{p50:.1f}", f"{p99:.1f}", f"{deg.max():.0f}"]


def validation_claims() -> list[tuple[str, Sequence[str]]]:
    path = ROOT / "training/checkpoints/team19/validation.jsonl"
    checks = [json.loads(line) for line in path.read_text().splitlines()]
    best = max(checks, key=lambda c: c["found"])
    at_12m = next(c for c in checks if c["agent_steps"] >= 12e6)
    last = [c for c in checks if c["agent_steps"] > 0.8 * checks[-1]["agent_steps"]]
    return [
        ("rose to {} % by {} M agent-steps",
         [pct(at_12m["success_rate"]), f"{at_12m['agent_steps'] / 1e6:.0f}"]),
        ("({}/{}) at {} M**",
         [str(best["found"]), str(best["episodes"]), f"{best['agent_steps'] / 1e6:.0f}"]),
        ("(mean {} % against",
         [pct(float(np.mean([c["success_rate"] for c in last])))]),
    ]  # fmt: skip


def discordant(ref: Source, other: Source) -> dict[str, str]:
    """The paired counts and McNemar's p of ``other`` against ``ref`` as the summary prints
    them (:func:`baselines.evaluation.stats.compare_paired` on the shipped episodes)."""
    c = compare_paired(results(source_records(ref)), results(source_records(other)), LIMIT_S)
    assert c is not None, f"no common episodes of {ref} and {other}"
    return {"ref": str(c["only_reference"]), "this": str(c["only_this"]),
            "p": f"{c['mcnemar_p']:.2g}"}  # fmt: skip


TEAM19 = "ppo:training/checkpoints/team19"
TEAM19_POLICIES = (TEAM19, "basic_motion", "nonprobabilistic", "random")


def team19_sources(robots: int) -> dict[str, Source]:
    """The rows of the team19 test's table for one team size."""
    return {p: ("team19_test", p, robots) for p in TEAM19_POLICIES}


def both_found(robots: int) -> tuple[int, float, float]:
    """Episodes the learned team and basic motion both found, and each one's median time."""
    mine = {(r["index"], r["seed"]): r for r in source_records(("team19_test", TEAM19, robots))}
    ref = source_records(("team19_test", "basic_motion", robots))
    pairs = [(mine[(r["index"], r["seed"])], r) for r in ref if r["found"]]
    both = [(a["time_to_find_s"], b["time_to_find_s"]) for a, b in pairs if a["found"]]
    t = np.array(both)
    return len(both), float(np.median(t[:, 0])), float(np.median(t[:, 1]))


def team19_claims() -> list[tuple[str, Sequence[str]]]:
    """The prose under the team19 test's tables: the episodes both found, the paired tests."""
    n, mine, ref = both_found(19)
    shorter = [f"{100 * (1 - a / b):.0f}" for _, a, b in (both_found(k) for k in (19, 10, 6))]
    d = discordant(("team19_test", "basic_motion", 19), ("team19_test", TEAM19, 19))
    c = compare_paired(results(source_records(("team19_test", "basic_motion", 19))),
                       results(source_records(("team19_test", TEAM19, 19))), LIMIT_S)  # fmt: skip
    assert c is not None
    med, mean = c["median_ttf_diff_s"], c["mean_ttf_diff_s"]
    by_hour = [sum(r["found"] and r["time_to_find_s"] <= 3600.0 for r in source_records(
        ("team19_test", p, 19))) for p in (TEAM19, "basic_motion")]  # fmt: skip
    last = max(
        r["time_to_find_s"] for r in source_records(("team19_test", TEAM19, 19)) if r["found"]
    )
    return [
        ("(it has found {} people by 60 min, basic motion {}) and finds no one after {} min",
         [*map(str, by_hour), f"{last / 60:.0f}"]),
        ("both teams found ({} of 500 with 19 robots), the learned team's median time to find is "
         "{} s against {} s for basic motion ({} % shorter; {} % with 10 robots, {} % with 6); it "
         "finds {} people basic motion misses and misses {} that",
         [str(n), f"{mine:.0f}", f"{ref:.0f}", *shorter, d["this"], d["ref"]]),
        ("{} episodes found by basic motion alone against {} by the learned team alone, exact "
         "McNemar p = {}.", [d["ref"], d["this"], d["p"]]),
        ("the median is {} s shorter (95 % paired bootstrap interval {} s) but the mean only {} s "
         "(−{} to +{} s", [f"{-med[0]:.0f}", f"{-med[2]:.0f}–{-med[1]:.0f}", f"{-mean[0]:.0f}",
                          f"{mean[2]:.0f}", f"{-mean[1]:.0f}"]),
    ]  # fmt: skip


def check_training_page(text: str) -> list[str]:
    """docs/training.md: the 6-robot table, the team19 test's tables and the prose under them,
    the team of 19's rates and the validation curve."""
    page = "docs/training.md"
    out = check_evaluator_table(page, text, ("**Learned vs scripted",), TRAINING_SOURCES)
    quantiles = ("**Learned vs scripted", "Time by which a share of all episodes is found")
    out += check_evaluator_table(page, text, quantiles, PPO_QUANTILE_SOURCES)
    for n in (19, 10, 6):
        anchors = ("**Test: unseen terrains", f"**{n} robots**")
        out += check_evaluator_table(page, text, anchors, team19_sources(n))
    team19 = {p: of_policy("policies", p) for p in ("basic_motion", "nonprobabilistic", "random")}
    bm = team19["basic_motion"]
    k = sum(r["found"] for r in bm)
    vs_bm = discordant(("robots6", "basic_motion"), ("ppo6_8M", PPO_8M))
    vs_np = discordant(("robots6", "nonprobabilistic"), ("ppo6_8M", PPO_8M))
    claims = [
        ("basic_motion {} % ({} %), nonprobabilistic {} %, random {} %",
         [pct(rate(bm)), ci(k, len(bm)), pct(rate(team19["nonprobabilistic"])),
          pct(rate(team19["random"]))]),
        ("one more episode ends with a find here ({} of 500)",
         [str(sum(r["found"] for r in episodes("ppo6_8M")))]),
        ("the scripted team alone finds the person in {} episodes, the learned team alone in {} "
         "(exact McNemar p = {})", list(vs_bm.values())),
        ("the learned team wins {} discordant episodes to {} (p = {})",
         [vs_np["this"], vs_np["ref"], vs_np["p"]]),
    ]  # fmt: skip
    return out + check_claims(page, text, claims + validation_claims() + team19_claims())


def check_readme(text: str) -> list[str]:
    """README.md's results table."""
    vb = {p: of_policy("vb", p) for p in ("basic_motion", "nonprobabilistic")}
    rays = [
        100 * rec["summary"]["success_rate"]
        for name in ("study_rays", "study_rays_follow")
        for rec in study_records(name)
    ]
    sec6 = [r["found_at_s"] for r in episodes("sec6") if r["found"]]
    six = [of_policy("robots6", "basic_motion"), of_policy("ppo6_8M", PPO_8M)]
    kept_recs = [r for r in episodes("from_strategy_test") if "skipped" not in r]
    kept = [[r for r in kept_recs if (r["policy"], r["task"]) == (p, "unseen-terrain")]
            for p in ("basic_motion", KEPT_NEW)]  # fmt: skip
    kept_c = compare_paired(results(kept[0]), results(kept[1]), LIMIT_S)
    assert kept_c is not None
    kept_pair = [str(kept_c["only_reference"]), str(kept_c["only_this"]),
                 f"{kept_c['mcnemar_p']:.2g}"]  # fmt: skip

    def rate_ci(recs: Sequence[dict[str, Any]]) -> list[str]:
        return [pct(rate(recs)), ci(sum(r["found"] for r in recs), len(recs))]

    claims = [
        ("| basic motion strategy, the default 16 rays (what `make demo` prints) | {} % found "
         "(95 % CI {})", rate_ci(of_policy("policies", "basic_motion"))),
        ("| basic motion strategy, 40 rays | {} % found (95 % CI {})", rate_ci(vb["basic_motion"])),
        ("| non-probabilistic random circles (§V-B) | {} % ({})", rate_ci(vb["nonprobabilistic"])),
        ("flat, {} % on three scenarios", [f"{math.floor(min(rays))}–{math.ceil(max(rays))}"]),
        ("found in {} %, median t = {} s (3519 s at our {}rd percentile)",
         [f"{100 * len(sec6) / len(episodes('sec6')):.0f}", f"{np.median(sec6):.0f}",
          f"{100 * np.mean(np.array(sec6) < 3519.0):.0f}"]),
        ("| {} % ({}) vs {} % ({}); on the same episodes", [*rate_ci(six[0]), *rate_ci(six[1])]),
        ("{} found by basic motion alone vs {} by PPO alone (McNemar p = {})",
         list(discordant(("robots6", "basic_motion"), ("ppo6_8M", PPO_8M)).values())),
        ("[docs/learned_teams.md](docs/learned_teams.md)) | {} % ({}) vs {} % ({}); on the same "
         "episodes {} found by basic motion alone vs {} by the team alone (McNemar p = {}); "
         "median time to find {} s vs {} s",
         [*rate_ci(kept[0]), *rate_ci(kept[1]), *kept_pair,
          *(f"{np.median([r['time_to_find_s'] for r in rs if r['found']]):.0f}" for rs in kept)]),
    ]  # fmt: skip
    return check_claims("README.md", text, claims)


def check_rows(page: str, text: str, computed: str) -> list[str]:
    """Every table row of ``computed`` (a report recomputed from shipped records) is on the
    page, and the page has no other table row."""
    rows = lambda t: [ln for ln in t.splitlines() if ln.startswith("| ")]  # noqa: E731
    shown, want = rows(text), rows(computed)
    return [f"{page}: row {r!r} of the recomputed tables is not on the page"
            for r in want if r not in shown] + [
            f"{page}: row {r!r} is backed by no shipped episode" for r in shown if r not in want
    ]  # fmt: skip


def command_of(name: str) -> str:
    """The command the manifest records for the shipped ``name``."""
    manifest = {e["file"]: e for e in json.loads((DATA / "manifest.json").read_text())["files"]}
    return str(manifest[f"{name}.jsonl.gz"]["command"])


def check_robustness_page(text: str) -> list[str]:
    """docs/robustness.md: every table of the study's report recomputed from the shipped
    episodes (:func:`baselines.studies.robustness.report`), and the numbers of its answer."""
    from baselines.studies.robustness import report

    computed, _ = report(list(episodes("robustness")), 7200.0, command_of("robustness"))
    return check_rows("docs/robustness.md", text, computed) + check_claims(
        "docs/robustness.md", text, robustness_claims()
    )


def check_leaderboard_page(text: str) -> list[str]:
    """docs/leaderboard.md: every table of the benchmark's leaderboard recomputed from the
    shipped records (:func:`baselines.evaluation.benchmark.leaderboard`)."""
    from baselines.evaluation.benchmark import leaderboard

    page = "docs/leaderboard.md"
    recs = list(episodes("benchmark"))
    real = list(episodes("arizona_cases"))  # the real hikers' task, a run of its own
    return check_rows(page, text, leaderboard(recs + real)) + check_claims(
        page, text, leaderboard_claims(recs)
    )


def leaderboard_claims(recs: Sequence[dict[str, Any]]) -> list[tuple[str, Sequence[str]]]:
    """The numbers of docs/leaderboard.md's "Reading it", from the shipped records."""
    recs = [r for r in recs if "skipped" not in r]
    of = lambda p, t: [r for r in recs if (r["policy"], r["task"]) == (p, t)]  # noqa: E731
    bm, home = "basic_motion", "ppo:training/checkpoints/anysize/"
    big = ("paper-19", "unseen-terrain", "real-terrain")

    def behind(policy: str, tasks: Sequence[str]) -> list[float]:
        return [100 * (rate(of(bm, t)) - rate(of(policy, t))) for t in tasks]

    def median_found(policy: str, task: str) -> float:
        return float(np.median([r["time_to_find_s"] for r in of(policy, task) if r["found"]]))

    ps = [c for t in big if (c := compare_paired(of(bm, t), of(KEPT, t), LIMIT_S)) is not None]
    assert len(ps) == len(big)
    share = [100 * median_found(KEPT, t) / median_found(bm, t) for t in big]
    s1 = behind(home + "lstm_s1", [t for t in TASKS if of(home + "lstm_s1", t)])
    t19 = behind("ppo:training/checkpoints/team19", big)
    res = [f"ppo:training/checkpoints/from_strategy/res_s{i}" for i in range(5)]
    tasks = [t for t in TASKS if of(bm, t)]
    kept = [c for t in tasks if (c := compare_paired(of(bm, t), of(KEPT_NEW, t), LIMIT_S))]
    dagger = "ppo:training/checkpoints/from_strategy/dagger"
    return [
        ("play it almost exactly: every one is within {} points of it on every task",
         [f"{max(abs(x) for p in res for x in behind(p, tasks)):.1f}"]),
        ("`res_s4`, within {} with no paired difference significant (its smallest McNemar p is "
         "{})", [f"{max(abs(x) for x in behind(KEPT_NEW, tasks)):.1f}",
                 f"{min(c['mcnemar_p'] for c in kept):.2g}"]),
        ("(`from_strategy/dagger_s0`) is {} points behind on `paper-19`, and PPO from it "
         "(`dagger_ft_s0`) {}.", [f"{behind(dagger + '_s0', ['paper-19'])[0]:.1f}",
                                  f"{behind(dagger + '_ft_s0', ['paper-19'])[0]:.1f}"]),
        ("is within {} points of basic motion on the three 19-robot tasks",
         [f"{max(abs(x) for x in behind(KEPT, big)):.1f}"]),
        ("(McNemar p {} to {})", [f"{min(c['mcnemar_p'] for c in ps):.2g}",
                                  f"{max(c['mcnemar_p'] for c in ps):.2g}"]),
        ("its median time to find is {}–{} % of basic motion's",
         [f"{min(share):.0f}", f"{max(share):.0f}"]),
        ("`anysize/lstm_s1`, is {} to {} points behind everywhere",
         [f"{min(s1):.0f}", f"{max(s1):.0f}"]),
        ("`team19` is {} to {} points behind at 19 robots", [f"{min(t19):.0f}", f"{max(t19):.0f}"]),
    ]  # fmt: skip


def robustness_claims() -> list[tuple[str, Sequence[str]]]:
    """The numbers of docs/robustness.md's answer, from the shipped episodes."""
    recs = episodes("robustness")
    by = lambda w, p: [r for r in recs if (r["world"], r["policy"]) == (w, p)]  # noqa: E731
    r = lambda w, p: pct(rate(by(w, p)))  # noqa: E731

    def vs(w: str, a: str, b: str, world_b: str | None = None) -> list[str]:
        pairs = pair_episodes(by(w, a), by(world_b or w, b))
        only_a = sum(bool(x["found"]) and not y["found"] for x, y in pairs)
        only_b = sum(bool(y["found"]) and not x["found"] for x, y in pairs)
        return [f"{100 * (only_a - only_b) / len(pairs):+.1f}".lstrip("+"), str(only_a),
                str(only_b), f"{mcnemar_exact(only_a, only_b):.2g}"]  # fmt: skip

    def start(w: str) -> str:
        return f"{np.median([x['start_distance_m'] for x in by(w, 'basic_motion')]):.0f}"

    bm, npb, rnd, t19 = (
        "basic_motion",
        "nonprobabilistic",
        "random",
        "ppo:training/checkpoints/team19",
    )
    circ, rand = vs("predictor", bm, npb), vs("predictor", bm, rnd)
    mis = vs("misspecified", bm, bm, "hiker_matched")
    beh_c, beh_r = vs("behavioural", bm, npb), vs("behavioural", bm, rnd)
    return [
        ("basic motion finds {} % against the circles' {} % and the random walkers' {} % (+{} "
         "and +{} points, McNemar p = {} and {} on",
         [r("predictor", bm), r("predictor", npb), r("predictor", rnd), circ[0], rand[0],
          circ[3], rand[3]]),
        ("changes little ({} %, +{} points over the circles)",
         [r("sweep_width", bm), vs("sweep_width", bm, npb)[0]]),
        ("assumes the child's narrow PDF ({} %) than the hiker's own ({} %; {} vs {} episodes "
         "found by one only, p = {})",
         [r("misspecified", bm), r("hiker_matched", bm), *mis[1:]]),
        ("beat the circles by {} points under the wrong PDF and by {} under the right one",
         [vs("misspecified", bm, npb)[0], vs("hiker_matched", bm, npb)[0]]),
        ("(median {} m when the search starts, against {} m for today's person)",
         [start("behavioural"), start("predictor")]),
        ("({} %) and even the random walkers ({} %) beat basic motion ({} %; {} / {} and {} / {} "
         "episodes", [r("behavioural", npb), r("behavioural", rnd), r("behavioural", bm),
                      beh_c[1], beh_c[2], beh_r[1], beh_r[2]]),
        ("detection too ({} % against {} % and {} %)",
         [r("behavioural_sweep", bm), r("behavioural_sweep", npb), r("behavioural_sweep", rnd)]),
        ("{} % against {} % with the hiker's wide PDF",
         [r("hiker_matched", t19), r("hiker_matched", bm)]),
    ]  # fmt: skip


#: The kept any-size team (docs/learned_teams.md) and the shipped records of its runs.
KEPT = "ppo:training/checkpoints/anysize/lstm_s0"
RUN_RECORDS = DATA / "runs"


#: The kept team started from the strategy (the best check of the median seed), its runs'
#: shipped records and the teacher's finds on their validation episodes.
KEPT_NEW = "ppo:training/checkpoints/from_strategy/res_s4"
STRATEGY_RUNS = DATA / "runs_from_strategy"
STRATEGY_BASELINES = ROOT / "training/checkpoints/from_strategy/baselines_validation.json"


def check_learned_teams_page(text: str) -> list[str]:
    """docs/learned_teams.md: the runs' tables recomputed from their shipped records
    (docs/data/runs/, docs/data/runs_from_strategy/), the test tables from the shipped test
    episodes, and the prose."""
    from training.compare_runs import curves_markdown, load_run, runs_markdown, tests_markdown
    from training.imitation import rounds_markdown

    runs = [load_run(p) for p in sorted(RUN_RECORDS.iterdir())]
    computed = runs_markdown(runs) + tests_markdown(list(episodes("anysize_test")), KEPT)
    computed += moved_table()
    teacher = json.loads(STRATEGY_BASELINES.read_text())["policies"]["basic_motion"]["found"]
    new = [load_run(p) for p in sorted(STRATEGY_RUNS.iterdir()) if p.name != "dagger_s0"]
    computed += runs_markdown(new) + curves_markdown(new, teacher)
    computed += rounds_markdown(STRATEGY_RUNS / "dagger_s0", teacher)
    computed += tests_markdown(list(episodes("from_strategy_test")), KEPT_NEW)
    computed += tests_markdown(memory_records(), KEPT_GRU)
    learners = [load_run(p) for p in sorted(LEARNER_RUNS.iterdir())]
    computed += runs_markdown(learners) + curves_markdown(learners, teacher)
    page = "docs/learned_teams.md"
    return check_rows(page, text, computed) + check_claims(
        page,
        text,
        learned_claims(runs)
        + moved_claims()
        + strategy_claims(new, teacher)
        + memory_claims(new)
        + learner_claims(learners),
    )


#: The runs of docs/learned_teams.md's comparison of the learners (SB3's and ours, 3 seeds each).
LEARNER_RUNS = DATA / "runs_learners"


def learner_claims(runs: Sequence[Any]) -> list[tuple[str, Sequence[str]]]:
    """The numbers of "Which learner trains faster", from the shipped run records."""
    ours = [int(r.best["found"]) for r in runs if "torch" in r.path.name]
    sb3 = [int(r.best["found"]) for r in runs if "sb3" in r.path.name]
    gap = lambda xs: f"{100 * (max(xs) - min(xs)) / 288:.1f}"  # noqa: E731
    assert len(ours) == len(sb3) == 3
    by = {r.path.name: r for r in runs}
    for i in range(3):  # "by 3 M agent-steps each is above all its SB3 twin reached in 4 M"
        at3 = next(c for c in by[f"route_torch_s{i}"].checks if c["agent_steps"] >= 3_000_000)
        assert at3["agent_steps"] < 3_100_000
        assert at3["found"] > max(c["found"] for c in by[f"route_sb3_s{i}"].checks)
    return [
        ("ends above every SB3 run ({} to {} of 288 against {} to {})",
         [str(min(ours)), str(max(ours)), str(min(sb3)), str(max(sb3))]),
        ("SB3's three seeds also lie much further apart ({} points against {})",
         [gap(sb3), gap(ours)]),
    ]  # fmt: skip


#: The kept residual with memory (docs/learned_teams.md): a GRU seed on the torch learner.
KEPT_GRU = "ppo:training/checkpoints/from_strategy_gru/res_gru_s0"


def memory_records() -> list[dict[str, Any]]:
    """Basic motion's test episodes (the from-strategy file's) and the kept GRU seed's."""
    bm = [r for r in episodes("from_strategy_test") if r["policy"] == "basic_motion"]
    return bm + list(episodes("memory_test"))


def memory_claims(runs: Sequence[Any]) -> list[tuple[str, Sequence[str]]]:
    """The numbers of docs/learned_teams.md's memory section, from the shipped records."""
    recs = [r for r in memory_records() if "skipped" not in r]
    of = lambda p, t: [r for r in recs if (r["policy"], r["task"]) == (p, t)]  # noqa: E731
    bm = "basic_motion"
    tasks = [t for t in TASKS if of(bm, t)]
    paired = {t: compare_paired(of(bm, t), of(KEPT_GRU, t), LIMIT_S) for t in tasks}
    assert all(c is not None for c in paired.values())
    gap = max(abs(100 * (rate(of(KEPT_GRU, t)) - rate(of(bm, t)))) for t in tasks)
    by = {run.path.name: run for run in runs}
    gru = [by[f"res_gru_s{i}"] for i in range(5)]
    ff = [by[f"res_s{i}"] for i in range(5)]
    best = lambda rs: [int(r.best["found"]) for r in rs]  # noqa: E731
    mean = lambda rs: f"{100 * np.mean([r.best_rate for r in rs]):.1f}"  # noqa: E731
    tail = [int(r.checks[-1]["found"]) for r in gru]  # where each run ended
    lost = [t for t, c in paired.items() if c and c["mcnemar_p"] < 0.05]
    c30 = paired["team-30"]
    est, lo, hi = paired["paper-19"]["median_ttf_diff_s"]  # type: ignore[index]
    median = int(np.median(best(gru)))
    kept_at = next(r.path.name for r in gru if int(r.best["found"]) == median)
    assert lost == ["team-30"] and kept_at == "res_gru_s0"
    old = [r for r in episodes("from_strategy_test") if "skipped" not in r]
    ff_rate = lambda p, t: rate([r for r in old if (r["policy"], r["task"]) == (p, t)])  # noqa: E731
    home = "ppo:training/checkpoints/from_strategy/res_s"
    ff_gap = max(abs(100 * (ff_rate(f"{home}{i}", t) - rate(of(bm, t))))
                 for i in range(5) for t in tasks)  # fmt: skip
    torch_run = by["res_torch_s0"]
    return [
        ("keep checks of {} to {} of 288", [str(min(best(gru))), str(max(best(gru)))]),
        ("is within {} points of basic motion on every test task, with one paired loss "
         "(`team-30`, p = {})", [f"{gap:.1f}", f"{c30['mcnemar_p']:.2g}"]),  # type: ignore[index]
        ("kept checks of {} to {} of 288 ({} % on average, against the feed-forward seeds' {} %), "
         "the worst seed within {} points of the best, and every seed's last check back to {}–{}",
         [str(min(best(gru))), str(max(best(gru))), mean(gru), mean(ff),
          f"{100 * (max(best(gru)) - min(best(gru))) / 288:.1f}", str(min(tail)), str(max(tail))]),
        ("the median, {}, is shared by", [str(median)]),
        ("within {} points of basic motion on every task, loses at 30 robots ({} episodes found by "
         "it only against {} by basic motion, p = {}), and its median time to find on `paper-19` "
         "is {} s later (95 % CI −{} to +{} s)",
         [f"{gap:.1f}", str(c30["only_this"]), str(c30["only_reference"]),  # type: ignore[index]
          f"{c30['mcnemar_p']:.2g}", f"{est:.0f}", f"{-lo:.0f}", f"{hi:.0f}"]),  # type: ignore[index]
        ("differ from it by at most {} checks of 288",
         [str(max(abs(b - int(by[kept_at].best["found"])) for b in best(gru)))]),
        ("kept checks {}–{} against {}–{}, means {} % against {} %",
         [str(min(best(gru))), str(max(best(gru))), str(min(best(ff))), str(max(best(ff))),
          mean(gru), mean(ff)]),
        ("the kept GRU seed is within {} points of basic motion, as the feed-forward seeds are "
         "within {}", [f"{gap:.1f}", f"{ff_gap:.1f}"]),
        ("kept check {}, as theirs ({}–{})", [str(int(torch_run.best["found"])),
                                              str(min(best(ff))), str(max(best(ff)))]),
    ]  # fmt: skip


MOVED_TASKS = ("paper-19", "team-10", "team-6", "unseen-terrain")


def moved_diffs() -> dict[str, list[float]]:
    """The points each change of docs/learned_teams.md's "what moved the number" moved on
    each of :data:`MOVED_TASKS` (and the other LSTM seed's, which the prose gives)."""
    recs = [r for r in episodes("anysize_test") if "skipped" not in r]
    home = "ppo:training/checkpoints/anysize/"

    def r(run: str, task: str) -> float:
        return 100 * rate([x for x in recs if (x["policy"], x["task"]) == (home + run, task)])

    def mean(runs: Sequence[str], task: str) -> float:
        return float(np.mean([r(run, task) for run in runs]))

    ippo, mappo = ("ippo_s0", "ippo_s1", "ippo_s2"), ("mappo_s0", "mappo_s1")
    lstm = ("lstm_s0", "lstm_s1")
    diffs: dict[str, Callable[[str], float]] = {
        "critic": lambda t: mean(mappo, t) - mean(ippo, t),
        "memory": lambda t: mean(lstm, t) - mean(ippo, t),
        "lstm_s0": lambda t: r("lstm_s0", t) - mean(ippo, t),
        "lstm_s1": lambda t: r("lstm_s1", t) - mean(ippo, t),
        "mix": lambda t: r("pool19_s0", t) - mean(ippo, t),
        "pool": lambda t: r("terrains8_s0", t) - r("pool19_s0", t),
    }
    return {k: [f(t) for t in MOVED_TASKS] for k, f in diffs.items()}


def moved_table() -> str:
    """docs/learned_teams.md's "what moved the number": the test's points of each change."""
    d = moved_diffs()
    rows = [
        ("the critic: central instead of shared", "MAPPO (2 seeds) − IPPO (3 seeds), means",
         d["critic"]),
        ("memory: LSTM 64", "LSTM (2 seeds) − IPPO (3 seeds), means", d["memory"]),
        ("memory, the better seed", "`lstm_s0` − IPPO mean", d["lstm_s0"]),
        ("the team-size mix: 19 robots only", "`pool19_s0` − IPPO mean", d["mix"]),
        ("the terrain pool: 8 fixed terrains", "`terrains8_s0` − `pool19_s0`", d["pool"]),
    ]  # fmt: skip
    lines = ["| change | compared | " + " | ".join(MOVED_TASKS) + " |", "|---|---|" + "---|" * 4]
    for name, what, diff in rows:
        cells = " | ".join(f"{x:+.1f}".replace("-", "−") for x in diff)
        lines.append(f"| {name} | {what} | {cells} |")
    return "\n".join(lines) + "\n"


def moved_claims() -> list[tuple[str, Sequence[str]]]:
    """The prose under "what moved the number", from :func:`moved_diffs`."""
    d = moved_diffs()
    # the prose gives magnitudes with their direction in words: check the signs here
    assert min(d["lstm_s0"]) > 0 and max(d["lstm_s1"]) < 0, "the LSTM seeds' sides moved"
    assert max(d["pool"]) < 0 and max(d["critic"]) < 0, "the pool or the critic changed side"

    def span(xs: Sequence[float]) -> list[str]:
        a = sorted(abs(x) for x in xs)
        return [f"{a[0]:.1f}", f"{a[-1]:.1f}"]

    return [
        ("its better seed is {} to {} points above the IPPO mean on every task, its other seed "
         "{} to {} below, and the two LSTM seeds' mean is within {} points of",
         [*span(d["lstm_s0"]), *span(d["lstm_s1"]), f"{max(map(abs, d['memory'])):.1f}"]),
        ("the pool against 8 fixed terrains was worth {}–{} points; the centralised critic cost "
         "{}–{}", [f"{x:.0f}" for x in (min(map(abs, d["pool"])), max(map(abs, d["pool"])),
                                         min(map(abs, d["critic"])), max(map(abs, d["critic"])))]),
    ]  # fmt: skip


def learned_claims(runs: Sequence[Any]) -> list[tuple[str, Sequence[str]]]:
    """The numbers of docs/learned_teams.md's prose, from the shipped records."""
    recs = [r for r in episodes("anysize_test") if "skipped" not in r]
    of = lambda p, t: [r for r in recs if (r["policy"], r["task"]) == (p, t)]  # noqa: E731
    r = lambda p, t: pct(rate(of(p, t)))  # noqa: E731
    bm = "basic_motion"
    ippo = [f"ppo:training/checkpoints/anysize/ippo_s{i}" for i in range(3)]

    def paired(task: str) -> list[str]:
        c = compare_paired(of(bm, task), of(KEPT, task), LIMIT_S)
        assert c is not None
        return [r(KEPT, task), r(bm, task), str(c["only_this"]), str(c["only_reference"]),
                f"{c['mcnemar_p']:.2g}"]  # fmt: skip

    def sooner(task: str) -> list[str]:
        """The kept team's median time to find below basic motion's (misses at the limit):
        seconds, the 95 % CI's ends, the percentage of basic motion's median, that median."""
        c = compare_paired(of(bm, task), of(KEPT, task), LIMIT_S)
        assert c is not None
        est, lo, hi = c["median_ttf_diff_s"]
        ttf = [x["time_to_find_s"] for x in of(bm, task)]  # a find at 0 s is 0, not a miss
        med = float(np.median([LIMIT_S if t is None else min(t, LIMIT_S) for t in ttf]))
        return [f"{-est:.0f}", f"{-hi:.0f}", f"{-lo:.0f}", f"{-100 * est / med:.0f}", f"{med:.0f}"]

    seeds = [100 * rate(of(p, "unseen-terrain")) for p in ippo]
    lstm = [f"ppo:training/checkpoints/anysize/lstm_s{i}" for i in range(2)]
    lstm_gaps = [abs(rate(of(lstm[0], t)) - rate(of(lstm[1], t))) for t in TASKS if of(lstm[0], t)]

    def short_claims() -> list[tuple[str, Sequence[str]]]:
        """The "In short" paragraph: the gaps at 19 robots, the median's gain, the losses at
        10 and 6, the other LSTM seed's gap."""
        at19 = ("paper-19", "unseen-terrain", "real-terrain")
        gaps = [abs(rate(of(KEPT, t)) - rate(of(bm, t))) for t in at19]
        gains = [int(sooner(t)[3]) for t in at19]
        return [
            ("on a real DEM (within {} points, no paired difference", [pct(max(gaps))]),
            ("finds the person {}–{} % sooner at the median", [str(min(gains)), str(max(gains))]),
            ("and at 6 ({} points)", [pct(rate(of(bm, "team-6")) - rate(of(KEPT, "team-6")), 0)]),
            ("the other one is {}–{} points", [pct(min(lstm_gaps), 0), pct(max(lstm_gaps), 0)]),
        ]  # fmt: skip

    best = max(runs, key=lambda run: run.best["found"])
    return [
        (f"the check kept by the rule is `{best.path.name}`'s at {{}} M agent-steps ({{}} of 288",
         [f"{best.best['agent_steps'] / 1e6:.1f}", str(best.best["found"])]),
        ("it finds {} % against basic motion's {} % ({} / {} episodes found by one only, "
         "McNemar p = {})", paired("paper-19")),
        ("on `unseen-terrain` {} % against {} % ({} / {}, p = {})", paired("unseen-terrain")),
        ("on `real-terrain` {} % against {} % ({} / {}, p = {})", paired("real-terrain")),
        ("is {} s shorter on `paper-19` (95 % CI {} to {} s), {} % of basic motion's {} s",
         sooner("paper-19")),
        ("{} s ({} to {}) on `unseen-terrain`, {} % of {} s", sooner("unseen-terrain")),
        ("{} s ({} to {}) on `real-terrain`, {} % of {} s", sooner("real-terrain")),
        ("The two LSTM seeds lie {} to {} points apart on every task",
         [pct(min(lstm_gaps)), pct(max(lstm_gaps))]),
        ("`team-10` {} % against {} % ({} / {}, p = {}", paired("team-10")),
        ("`team-6` {} % against {} % ({} / {}, p = {})", paired("team-6")),
        ("IPPO's three seeds on `unseen-terrain` lie {} points apart ({} % to {} %)",
         [f"{max(seeds) - min(seeds):.1f}", f"{min(seeds):.1f}", f"{max(seeds):.1f}"]),
        *short_claims(),
    ]  # fmt: skip


PAGES: dict[str, Callable[[str], list[str]]] = {
    "docs/results.md": check_results_page,
    "docs/real_terrain.md": check_real_terrain_page,
    "docs/training.md": check_training_page,
    "README.md": check_readme,
    "docs/robustness.md": check_robustness_page,
    "docs/leaderboard.md": check_leaderboard_page,
    "docs/learned_teams.md": check_learned_teams_page,
}


# ----------------------------------------------------------------------------- the tests
@pytest.mark.parametrize("page", sorted(PAGES))
def test_page_agrees_with_its_data(page: str) -> None:
    """Every table (and number in the prose checked above) equals its recomputation."""
    assert_none(PAGES[page](page_text(page)))


def test_manifest_matches_the_files() -> None:
    """Each shipped file has the manifest's size, SHA-256 and episode count, and a command
    and code version; nothing is shipped that the manifest does not list."""
    manifest = json.loads((DATA / "manifest.json").read_text())
    listed = {e["file"] for e in manifest["files"]}
    assert listed == {p.name for p in DATA.glob("*.jsonl.gz")}
    for e in manifest["files"]:
        blob = (DATA / e["file"]).read_bytes()
        assert (len(blob), hashlib.sha256(blob).hexdigest()) == (e["bytes"], e["sha256"]), e["file"]
        assert len(gzip.decompress(blob).splitlines()) == e["episodes"], e["file"]
        assert e["command"] and re.fullmatch(r"[0-9a-f]{40}(-dirty)?", e["code_version"])
        if "copy" in e:  # a checkpoint's test, also in the checkpoint's folder
            assert (ROOT / e["copy"]).read_bytes() == blob, e["copy"]
    checkpoints = {run.checkpoint for run in ship_data.RUNS} - {None}
    assert {str(Path(e["copy"]).parent) for e in manifest["files"] if "copy" in e} == checkpoints
    # 8 MB at most in all (the any-size and from-strategy tests repeat benchmark records)
    assert manifest["total_bytes"] == sum(e["bytes"] for e in manifest["files"]) < 8_000_000
    for page in (
        "docs/results.md",
        "docs/real_terrain.md",
        "docs/robustness.md",
        "docs/leaderboard.md",
        "docs/learned_teams.md",
        "docs/data/README.md",
    ):
        for e in manifest["files"]:
            if page in " ".join(e["pages"]) or page.startswith("docs/data"):
                assert f"`{e['code_version'][:7]}`" in page_text(page), (page, e["file"])


def test_regeneration_ships_every_run() -> None:
    """Every run of docs/regenerate_results.sh has its shipped file (the team19 test's too,
    which TEAM19=0 skips), the script ships them after its runs and then draws the
    pages' time-to-find figures from them."""
    script = (ROOT / "docs/regenerate_results.sh").read_text()
    outs = set(re.findall(r"--out results/(\S+)", script)) | {
        "real_terrain/jacksboro",
        "real_terrain/paper_example",
    }
    folders = {run.folder: run.name for run in ship_data.RUNS}
    assert outs == set(folders), outs ^ set(folders)
    for name in folders.values():
        assert (DATA / f"{name}.jsonl.gz").exists(), name
    ship = script.index("\npython docs/ship_data.py results\n")
    assert ship > max(m.start() for m in re.finditer(r"^\s*(run|\"\$\{T19)", script, re.M))
    for fig in re.findall(r"--plot (docs/figures/\S+)", script):
        assert script.index(fig) > ship and f"({fig})".replace("docs/", "", 1) in " ".join(
            page_text(p) for p in ("docs/results.md", "docs/training.md")
        ), fig  # drawn from the shipped episodes, shown on a page


def _fake_results(root: Path) -> Path:
    """A results folder with one evaluation, one study and one protocol test (3 episodes)."""
    recs = [dict(r) for r in episodes("sec6")[:3]]
    (root / "sec6").mkdir(parents=True)
    (root / "sec6/episodes.jsonl").write_text("".join(json.dumps(r) + "\n" for r in recs))
    (root / "sec6/summary.md").write_text("| table |\n\nCommand: `wisar-eval --out x`  \n")
    (root / "study_vb").mkdir()
    condition = {"policy": "basic_motion", "labels": {"n_robots": 6}}
    study = {"command": "python -m baselines.studies vb", "records": [
        {"condition": condition, "summary": {}, "episodes": recs}]}  # fmt: skip
    (root / "study_vb/study.json").write_text(json.dumps(study))
    (root / "team19_test").mkdir()
    (root / "team19_test/test_episodes.jsonl").write_text(json.dumps(recs[0]) + "\n")
    (root / "team19_test/command.txt").write_text("python -m training.protocol x\n")
    return root


def test_shipping_writes_reproducible_files_and_manifest(tmp_path: Path) -> None:
    """docs/ship_data.py on a results folder: the same bytes twice (no name or time in the
    gzip header), the records as written, the manifest entries; a run absent from a later
    results folder keeps its file and entry."""
    results, data, root = _fake_results(tmp_path / "results"), tmp_path / "data", tmp_path
    first = ship_data.ship(results, "abc", data=data, root=root)
    blobs = {p.name: p.read_bytes() for p in data.glob("*.gz")}
    assert ship_data.ship(results, "abc", data=data, root=root) == first
    assert blobs == {p.name: p.read_bytes() for p in data.glob("*.gz")}
    assert sorted(blobs) == ["sec6.jsonl.gz", "study_vb.jsonl.gz", "team19_test.jsonl.gz"]
    assert all(b[4:8] == b"\0\0\0\0" and not b[3] & 0x08 for b in blobs.values())  # mtime, name
    copy = root / "training/checkpoints/team19" / ship_data.CHECKPOINT_FILE
    assert copy.read_bytes() == blobs["team19_test.jsonl.gz"]  # the checkpoint carries its test
    entries = {e["file"]: e for e in first["files"]}
    assert entries["sec6.jsonl.gz"]["command"] == "wisar-eval --out x"
    assert entries["study_vb.jsonl.gz"]["episodes"] == 3
    assert entries["team19_test.jsonl.gz"]["command"] == "python -m training.protocol x"
    assert list(ship_data.read_episodes("sec6", data)) == list(episodes("sec6")[:3])
    study = list(ship_data.read_episodes("study_vb", data))
    assert study[0] == {
        **episodes("sec6")[0],
        "condition": {"policy": "basic_motion", "labels": {"n_robots": 6}},
    }
    (results / "team19_test/test_episodes.jsonl").unlink()
    (results / "team19_test/command.txt").unlink()
    (results / "team19_test").rmdir()
    copy.unlink()
    again = ship_data.ship(results, "def", data=data, root=root)
    assert copy.read_bytes() == blobs["team19_test.jsonl.gz"]  # rewritten from the shipped file
    assert {e["file"]: e["code_version"] for e in again["files"]}["team19_test.jsonl.gz"] == "abc"


# ----------------------------------------------------------------------------- controls
def _altered(text: str, old: str, new: str) -> str:
    assert text.count(old) >= 1, old
    return text.replace(old, new, 1)


@pytest.mark.parametrize(
    ("page", "old", "new", "named"),
    [
        ("docs/results.md", "| sweep | 16 | 500 | 11.8 % |", "| sweep | 16 | 500 | 11.9 % |",
         ["row 'sweep'", "'11.9 %'", "'11.8 %'"]),
        ("docs/results.md", "| 1800 | 19 | 94.0 % (88–97) | 1045 |",
         "| 1800 | 19 | 94.0 % (88–97) | 1046 |", ["'1800 / 19'", "'1046'", "'1045'"]),
        ("docs/results.md", "| random | 46 | 38 |", "| random | 46 | 39 |",
         ["row 'random'", "0.092 m/s", "'39'", "'38'"]),
        ("docs/results.md", "found 1.06;", "found 1.07;", ["'1.07'", "'1.06'"]),
        ("docs/real_terrain.md", "| 92.4 % | 89.7–94.4 % |", "| 92.4 % | 89.7–94.5 % |",
         ["real_terrain.md", "95 % CI (Wilson)", "'89.7–94.5 %'"]),
        ("docs/training.md", "| 56.4 % | 52.0–60.7 % | 937 |", "| 56.4 % | 52.0–60.7 % | 938 |",
         ["training.md", "row 'PPO (final", "'938'", "'937'"]),
        ("docs/training.md", "| 81 / 63 | 0.16 |", "| 81 / 64 | 0.16 |",
         ["training.md", "row 'PPO, 8 M", "found by basic_motion only", "'81 / 64'", "'81 / 63'"]),
        ("docs/results.md", "| 87 / 16 | 5.4e-13 |", "| 87 / 16 | 5.5e-13 |",
         ["results.md", "row 'nonprobabilistic", "McNemar p", "'5.5e-13'"]),
        ("docs/training.md", "McNemar p = 0.16)", "McNemar p = 0.17)",
         ["training.md", "'0.17'", "'0.16'"]),
        ("docs/training.md", "| 54 / 26 | 0.0023 |", "| 54 / 26 | 0.0024 |",
         ["training.md", "row 'ppo:training/checkpoints/team19'", "'0.0024'", "'0.0023'"]),
        ("docs/training.md", "| 65.2 % | 60.9–69.2 % | 691 |", "| 65.4 % | 60.9–69.2 % | 691 |",
         ["training.md", "row 'ppo:training/checkpoints/team19'", "success", "'65.4 %'"]),
        ("docs/results.md", "| 16 | 261 | 1012 | 2089 |", "| 16 | 261 | 1013 | 2089 |",
         ["results.md", "row 'basic_motion'", "50 %", "'1013'", "'1012'"]),
        ("README.md", "767 s vs 787 s", "767 s vs 788 s", ["README.md", "'788'", "'787'"]),
        ("README.md", "79.0 % (75.2–82.3)", "79.0 % (75.2–82.4)", ["README.md", "'75.2–82.4'"]),
    ],
)  # fmt: skip
def test_an_altered_number_is_caught(page: str, old: str, new: str, named: list[str]) -> None:
    """One number changed on a page: the check reports the page, the row and both values."""
    found = PAGES[page](_altered(page_text(page), old, new))
    assert len(found) == 1, found
    for part in named:
        assert part in found[0], (part, found[0])


def test_a_row_without_data_is_caught() -> None:
    """A row added to a table that no shipped file backs is reported."""
    text = _altered(
        page_text("docs/results.md"),
        "| random | 16 | 500 | 50.0 %",
        "| greedy | 16 | 500 | 60.0 % | 1–2 % | 1 | 1 | 1 | 1 / 1 | 1 | 1 | 1 |\n"
        "| random | 16 | 500 | 50.0 %",
    )
    found = check_results_tables(text)
    assert found == ["docs/results.md, row 'greedy': no shipped data for this row"]


def explained_variance(run: Path) -> float:
    """The critic's explained variance at a run's last logged update (its shipped
    progress.csv's last row)."""
    rows = list(csv.DictReader((run / "progress.csv").open()))
    return float(rows[-1]["train/explained_variance"])


def strategy_claims(runs: Sequence[Any], teacher: int) -> list[tuple[str, Sequence[str]]]:
    """The numbers of docs/learned_teams.md's answer and its first sections (the teams started
    from the strategy), from the shipped records."""
    recs = [r for r in episodes("from_strategy_test") if "skipped" not in r]
    old = [r for r in episodes("anysize_test") if "skipped" not in r]
    of = lambda p, t, rs=recs: [r for r in rs if (r["policy"], r["task"]) == (p, t)]  # noqa: E731
    r = lambda p, t: pct(rate(of(p, t)))  # noqa: E731
    bm, home = "basic_motion", "ppo:training/checkpoints/from_strategy/"
    res = [f"{home}res_s{i}" for i in range(5)]
    tasks = [t for t in TASKS if of(bm, t)]
    big = ("paper-19", "unseen-terrain", "real-terrain")
    gap = lambda p, t: 100 * (rate(of(p, t)) - rate(of(bm, t)))  # noqa: E731
    paired = {t: compare_paired(of(bm, t), of(KEPT_NEW, t), LIMIT_S) for t in tasks}
    by = {run.path.name: run for run in runs}
    checks = lambda name: [int(c["found"]) for c in by[name].checks]  # noqa: E731
    kept = [int(by[f"res_s{i}"].best["found"]) for i in range(5)]

    def spread(t: str) -> float:
        rates = [rate(of(p, t)) for p in res]
        return 100 * (max(rates) - min(rates))

    rounds = list(csv.DictReader((STRATEGY_RUNS / "dagger_s0" / "progress.csv").open()))
    first = ("paper-19", "team-10", "team-6", "unseen-terrain", "real-terrain")
    ippo = [f"ppo:training/checkpoints/anysize/ippo_s{i}" for i in range(3)]
    mean = lambda ps, t, rs: float(np.mean([rate(of(p, t, rs)) for p in ps]))  # noqa: E731
    lead = [100 * (mean(res, t, recs) - mean(ippo, t, old)) for t in first]
    behind = [100 * (rate(of(bm, t)) - rate(of(p, t, old))) for p in ippo for t in first]
    lstm = compare_paired(of(bm, "team-4", old), of(KEPT, "team-4", old), LIMIT_S)
    assert lstm is not None and all(c is not None for c in paired.values())
    p_of = lambda t: f"{paired[t]['mcnemar_p']:.2g}"  # type: ignore[index]  # noqa: E731
    min_p = f"{min(c['mcnemar_p'] for c in paired.values() if c):.2g}"
    ttf = max(abs(paired[t]["median_ttf_diff_s"][0]) for t in big)  # type: ignore[index]
    return [
        ("lie within {} points of basic motion on every one of the 8 test tasks",
         [f"{max(abs(gap(p, t)) for p in res for t in tasks):.1f}"]),
        ("the kept seed is within {} points everywhere, with no paired difference significant "
         "(its smallest McNemar p is {})", [f"{max(abs(gap(KEPT_NEW, t)) for t in tasks):.1f}",
                                             min_p]),
        ("Their validation gains ({} to {} of 288 episodes found, against basic motion's {})",
         [str(min(kept)), str(max(kept)), str(teacher)]),
        ("the clone finds {} % on `paper-19` against basic motion's {} %",
         [r(home + "dagger_s0", "paper-19"), r(bm, "paper-19")]),
        ("and PPO from it recovers to {} %.", [r(home + "dagger_ft_s0", "paper-19")]),
        ("(the first residual run fell from {} to {} of 288 in a million agent-steps)",
         [str(x) for x in checks("abl_sd037")[:2]]),
        ("(`abl_sd037`) fell from {} to {} of 288 at its first check after the warm-up",
         [str(x) for x in checks("abl_sd037")[:2]]),
        ("(`abl_anchor002`) stayed between {} and {} over 3 M agent-steps but fell to {} in the "
         "6 M", [str(min(checks("abl_anchor002"))), str(max(checks("abl_anchor002"))),
                 str(min(checks("abl_anchor002_6M")))]),
        ("(`abl_anchor02`) rose to {}, then fell to {} and came back; 0.5 (the seeds) never fell "
         "below {}", [str(max(checks("abl_anchor02")[:3])), str(min(checks("abl_anchor02"))),
                      str(min(min(checks(f"res_s{i}")) for i in range(5)))]),
        ("(`abl_lr1e4`) the checks fell to {}", [str(min(checks("abl_lr1e4")))]),
        ("its explained variance reached {}, and the checks were {} to {}, as the seeds' again",
         [f"{explained_variance(STRATEGY_RUNS / 'abl_nofind'):.2f}",
          str(min(checks("abl_nofind"))), str(max(checks("abl_nofind")))]),
        ("its explained variance reached {} by the end, and the checks were {} to {}",
         [f"{explained_variance(STRATEGY_RUNS / 'abl_critic10'):.2f}",
          str(min(checks("abl_critic10"))), str(max(checks("abl_critic10")))]),
        ("(`abl_nowarmup`, the seeds' setting otherwise) the checks were {} to {}",
         [str(min(checks("abl_nowarmup"))), str(max(checks("abl_nowarmup")))]),
        ("Their kept checks are {} to {} ({} % to {} %), {} points apart",
         [str(min(kept)), str(max(kept)), pct(min(kept) / 288), pct(max(kept) / 288),
          pct((max(kept) - min(kept)) / 288)]),
        ("within a tenth of top speed and finds {} of 288", [rounds[0]["found"]]),
        ("(the loss rises from {} to {})",
         [f"{float(rounds[0]['loss']):.3f}", f"{float(rounds[-1]['loss']):.3f}"]),
        ("climbs to {} of 288, still {} below the teacher",
         [str(by["dagger_ft_s0"].best["found"]), str(teacher - by["dagger_ft_s0"].best["found"])]),
        ("The kept residual finds {} %, {} % and {} % against {} %, {} % and {} %",
         [r(KEPT_NEW, t) for t in big] + [r(bm, t) for t in big]),
        ("by at most {} s on each", [f"{ttf:.0f}"]),
        ("19 robots, a median time to find within {} s of basic motion's", [f"{ttf:.0f}"]),
        ("`team-10` {} % against {} %, `team-6` {} % against {} %",
         [r(KEPT_NEW, "team-10"), r(bm, "team-10"), r(KEPT_NEW, "team-6"), r(bm, "team-6")]),
        ("The kept residual: {} % against {} % at 4 robots (p = {}), {} % against {} % at 30 "
         "(p = {}), {} % against {} % at 50",
         [r(KEPT_NEW, "team-4"), r(bm, "team-4"), p_of("team-4"), r(KEPT_NEW, "team-30"),
          r(bm, "team-30"), p_of("team-30"), r(KEPT_NEW, "team-50"), r(bm, "team-50")]),
        ("loses at 4 robots, {} % against {} %, p = {}",
         [pct(rate(of(KEPT, "team-4", old))), pct(rate(of(bm, "team-4", old))),
          f"{lstm['mcnemar_p']:.2g}"]),
        ("the seeds lie at most {} points apart there ({} on `team-6`)",
         [f"{max(spread(t) for t in big):.1f}", f"{spread('team-6'):.1f}"]),
        ("+{} to +{} points on the test (the residual is basic motion, the IPPO seeds were {} "
         "to {} behind it)", [f"{min(lead):.0f}", f"{max(lead):.0f}", f"{min(behind):.0f}",
                               f"{max(behind):.0f}"]),
        ("(`dagger_s0`, `dagger_ft_s0`): {} and {} of 288; {} and {} points behind on `paper-19`",
         [rounds[0]["found"], str(by["dagger_ft_s0"].best["found"]),
          f"{-gap(home + 'dagger_s0', 'paper-19'):.1f}",
          f"{-gap(home + 'dagger_ft_s0', 'paper-19'):.1f}"]),
    ]  # fmt: skip
