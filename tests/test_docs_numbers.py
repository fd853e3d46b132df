"""The numbers README.md and CHANGELOG.md's current section quote match the pages they come from.

Each :class:`Quote` names a figure where it is quoted (``source``, a regex whose groups are the
quoted numbers) and where it is measured (``page``, a regex whose groups are the page's numbers,
in the same order). The test reads both files and compares the groups as text, after an optional
``derive`` that turns the page's groups into what the quote shows (a rounding, a ratio). A quote
or a page row that is reworded so that its regex no longer matches fails too: update the entry
with the text. Add an entry for every new figure the README or the changelog quotes.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
N = r"([\d.,]+)"  # one number as the page prints it (digits, commas, a point)
Derive = Callable[[tuple[str, ...]], tuple[str, ...]]


@dataclass(frozen=True)
class Quote:
    """One quoted figure: where it is quoted and where it comes from."""

    source: str
    quoted: str
    page: str
    locator: str
    derive: Derive | None = None


def _num(s: str) -> float:
    return float(s.replace(",", ""))


def _hundreds(groups: tuple[str, ...]) -> tuple[str, ...]:
    """``1,681`` -> ``1,700``: the README rounds env-steps/s to hundreds."""
    return tuple(f"{round(_num(g), -2):,.0f}" for g in groups)


def _thousands(groups: tuple[str, ...]) -> tuple[str, ...]:
    """``31,939`` -> ``32``: agent-steps/s in thousands."""
    return tuple(f"{round(_num(g) / 1000):.0f}" for g in groups)


def _tens_of_thousands(groups: tuple[str, ...]) -> tuple[str, ...]:
    """``387,996`` -> ``390``: "~390 k" (thousands, rounded to tens)."""
    return tuple(f"{round(_num(g), -4) / 1000:.0f}" for g in groups)


def _agent_k(groups: tuple[str, ...]) -> tuple[str, ...]:
    """Env-steps/s of 19 robots as agent-steps/s in thousands."""
    return _thousands(tuple(str(_num(g) * 19) for g in groups))


def _ratio(groups: tuple[str, ...]) -> tuple[str, ...]:
    """``a, b`` -> ``a / b`` to one decimal."""
    return (f"{_num(groups[0]) / _num(groups[1]):.1f}",)


def _round0(groups: tuple[str, ...]) -> tuple[str, ...]:
    return tuple(f"{_num(g):.0f}" for g in groups)


def _table_ii_range(groups: tuple[str, ...]) -> tuple[str, ...]:
    """Every Table II success cell of results.md -> ``floor(min)``, ``ceil(max)``."""
    text = (ROOT / "docs/results.md").read_text()
    section = text[text.index("## Table II") : text.index("## §VI")]
    rows = [r for r in section.splitlines() if r.startswith("| paper_example") or
            r.startswith("| likely_direction") or r.startswith("| rugged")]  # fmt: skip
    cells = [float(v) for r in rows for v in re.findall(r"\| ([\d.]+) % \(", r)]
    assert len(cells) == 6 * 5, f"Table II's 5 rows of 6 ray counts, found {len(cells)} cells"
    return (f"{int(min(cells))}", f"{-int(-max(cells) // 1)}")


def _count_fixes(groups: tuple[str, ...]) -> tuple[str, ...]:
    """results.md's numbered departures plus "a fifth" -> the count in words."""
    numbered, fifth = int(groups[0]), "a fifth" in (ROOT / "docs/results.md").read_text()
    words = {4: "four", 5: "five", 6: "six"}
    return (words[numbered + int(fifth)],)


def _us(b: int) -> str:
    """A bench_core row of batch size ``b``; its group is the µs per env-step."""
    return rf"\| {b} \| [\d,]+ \| [\d,]+ \| (\d+) \|[^\n]*\n"


RESULTS, TRAINING, BENCH = "docs/results.md", "docs/training.md", "docs/benchmarks.md"
README, CHANGES, USING = "README.md", "CHANGELOG.md", "docs/using.md"

QUOTES: list[Quote] = [
    # README: results at a glance
    Quote(README, r"basic motion strategy, 40 rays \| " + N + r" % found \(95 % CI " + N + "–" + N,
          RESULTS, r"\| basic_motion \(isoprobability curves\) \| 40 \| 500 \| " + N + r" % \| "
          + N + "–" + N + " %"),
    Quote(README, r"non-probabilistic random circles \(§V-B\) \| " + N + r" % \(" + N + "–" + N,
          RESULTS, r"\| nonprobabilistic \(random circles\) \| 40 \| 500 \| " + N + r" % \| "
          + N + "–" + N + " %"),
    Quote(README, r"flat, (\d+)–(\d+) % on three scenarios", RESULTS, r"(## Table II)",
          _table_ii_range),
    Quote(README, r"found in (\d+) %, median t = " + N + r" s \(" + N + r" s at our (\d+)rd",
          RESULTS, r"(?s)in \*\*(\d+) of 100\*\* runs.*?at t = " + N + r" s median.*?the paper's "
          + N + r" s lies at our (\d+)rd percentile"),
    Quote(README, r"\| " + N + r" % \(" + N + "–" + N + r"\) vs " + N + r" % \(" + N + "–" + N
          + r"\); on the same episodes", TRAINING,
          r"\| basic_motion \(\[M11\] §IV\) \| 500 \| \*\*" + N + r" %\*\* \| " + N + "–" + N
          + r" % \|.*\n\| PPO, 8 M agent-steps[^|]*\| 500 \| \*\*" + N + r" %\*\* \| " + N + "–"
          + N + " %"),
    Quote(README, r"(\d+) found by basic motion alone vs (\d+) by PPO alone \(McNemar p = "
          + N + r"\)", TRAINING, r"the scripted team alone finds\s+the person in (\d+)\s+"
          r"episodes, the learned team alone in (\d+)\s+\(exact\s+McNemar p = " + N + r"\)"),
    Quote(README, r"departed from the paper in (\w+) places", RESULTS,
          r"(?s)^(\d)\. \*\*[^\n]*\n(?!.*^\d\. \*\*)", _count_fixes),
    # docs/using.md (the README's continuation): speed
    Quote(USING, r"~" + N + r" k agent-steps/s at B = 256", BENCH,
          r"\| 256 \| [\d,]+ \| " + N + r" \| \d+ \| 1\.1 \|", _tens_of_thousands),
    Quote(USING, r"against (\d+)–(\d+) k for one env \(" + N + "–" + N + " env-steps/s", BENCH,
          r"continuous / discrete actions \| " + N + " / " + N + " env-steps/s",
          lambda g: (*_agent_k(g), g[0], g[1])),
    Quote(USING, r"steps ~" + N + r" k agent-steps/s at B = 1024 \(" + N + r"× VMAS-CPU", BENCH,
          r"\| 1024 \| [\d,]+ \| " + N + r" \|(?s:.*?)\nVMAS simple_spread N=19 CPU B=1024: [\d,]+ "
          r"env-steps/s, " + N + " agent-steps/s",
          lambda g: (_thousands(g[:1])[0], f"{_num(g[0]) / _num(g[1]):.1f}")),
    Quote(USING, N + r"× the numpy core it replaced", BENCH,
          r"agent-steps/s \| µs/env-step[^\n]*\n[^\n]*\n(?:\|[^\n]*\n){3}\| 1024 \| [\d,]+ \| "
          + N + r" \|(?s:.*?)\nThe numpy core, same block(?s:.*?)\n\| 1024 \| [\d,]+ \| " + N,
          _ratio),
    Quote(USING, r"the single env " + N + "–" + N + r" env-steps/s\s+\(" + N + "–" + N + "×",
          BENCH, r"continuous / discrete actions \| " + N + " / " + N + r" env-steps/s \| [\d,]+ "
          r"/ [\d,]+ \| " + N + "× / " + N + "×",
          lambda g: (*_hundreds(g[:2]), g[2], g[3])),
    Quote(USING, r"500-episode grid in (\d+) s on one worker \(" + N + "×", BENCH,
          r"one worker, whole command \| " + N + r" s \| [\d.]+ s \| " + N + "×",
          lambda g: (_round0(g[:1])[0], g[1])),
    Quote(USING, r"19-robot training setting runs " + N + "× faster", BENCH,
          r"coverage term on\) \| [\d,]+ agent-steps/s \| [\d,]+ \| " + N + "×"),
    Quote(USING, r"compile once per install \(~(\d+) s\)", BENCH,
          r"cold cache \(compiles\) \| " + N + " s", _round0),
    # CHANGELOG, the unreleased section
    Quote(CHANGES, r"8 M PPO checkpoint's row, " + N + " → " + N + " %", TRAINING,
          r"where it read " + N + r" %(?s:.*?)\| PPO, 8 M agent-steps[^|]*\| 500 \| \*\*" + N),
    Quote(CHANGES, r"paired\s+episodes \(McNemar p = " + N + r"\)", TRAINING,
          r"exact\s+McNemar p = " + N + r"\), so the"),
    Quote(CHANGES, r"\(" + N + " vs " + N + r" env-steps/s on\s+`paper_example`", BENCH,
          r"continuous\s+agents= 19\s+steps= 20000\s+episodes=\s+\d+\s+" + N + r" env steps/s"
          r"(?s:.*?)# 0\.1's simulator \(f99a49d\), same block\n"
          r"wisar_v0/paper_example/continuous\s+agents= 19\s+steps= 20000\s+episodes=\s+\d+\s+"
          + N, lambda g: tuple(f"{round(_num(v)):,}" for v in g)),
    # the pages quoting each other
    Quote(TRAINING, r"basic_motion " + N + r" %\n\(" + N + "–" + N + r" %\), nonprobabilistic "
          + N + r" %, random " + N + " %", RESULTS,
          r"\| basic_motion \| 16 \| 500 \| " + N + r" % \| " + N + "–" + N + r" % \|.*\n"
          r"\| nonprobabilistic \| 16 \| 500 \| " + N + r" % \|.*\n\| sweep .*\n"
          r"\| random \| 16 \| 500 \| " + N + " %"),
    Quote(TRAINING, r"give (\d+) / (\d+) µs after the\s+one-simulator port and (\d+) / (\d+) µs",
          BENCH, r"(?s)" + _us(1) + _us(64) + r".*?\$ python bench/bench_core.py --steps 240"
          r"[^\n]*\n[^\n]*\n[^\n]*\n" + _us(1) + _us(64),
          lambda g: (g[2], g[3], g[0], g[1])),
    Quote(RESULTS, r"\(" + N + r" % for the better one\)", TRAINING,
          r"\| PPO, 8 M agent-steps[^|]*\| 500 \| \*\*" + N + r" %\*\*"),
]  # fmt: skip


def _read(name: str) -> str:
    text = (ROOT / name).read_text()
    if name == CHANGES:  # the current section: the unreleased one and the newest release
        newest = text.index("\n## [0.")
        text = text[: text.index("\n## [0.", newest + 1)]
    return text


def check(quote: Quote, source_text: str, page_text: str) -> str | None:
    """Why ``quote`` does not match its page, or None when it does."""
    q = re.search(quote.quoted, source_text, flags=re.M)
    if q is None:
        return f"{quote.source}: the quote {quote.quoted!r} is not there (reworded? update it)"
    p = re.search(quote.locator, page_text, flags=re.M)
    if p is None:
        return f"{quote.page}: the row {quote.locator!r} is not there (reworded? update it)"
    shown = p.groups() if quote.derive is None else quote.derive(p.groups())
    if tuple(q.groups()) != tuple(shown):
        return f"{quote.source} quotes {q.groups()} where {quote.page} gives {tuple(shown)}"
    return None


@pytest.mark.parametrize("quote", QUOTES, ids=lambda q: f"{q.source}:{q.quoted[:40]}")
def test_quoted_numbers_match_their_pages(quote: Quote) -> None:
    problem = check(quote, _read(quote.source), _read(quote.page))
    assert problem is None, problem


def _alter(text: str, match: re.Match[str]) -> str:
    """The text with the first digit of the match's first group changed (3 -> 4, 9 -> 8); a
    number in words gets a letter more (``five`` -> ``fivex``)."""
    digits = [i for i, c in enumerate(match.group(1)) if c.isdigit()]
    if not digits:
        return text[: match.end(1)] + "x" + text[match.end(1) :]
    start = match.start(1) + digits[0]
    digit = text[start]
    return text[:start] + ("8" if digit == "9" else str(int(digit) + 1)) + text[start + 1 :]


@pytest.mark.parametrize("quote", QUOTES, ids=lambda q: f"{q.source}:{q.quoted[:40]}")
def test_an_altered_quote_fails(quote: Quote) -> None:
    """Control: a number changed in the quote (or on the page) is reported."""
    source, page = _read(quote.source), _read(quote.page)
    altered = _alter(source, re.search(quote.quoted, source, flags=re.M))  # type: ignore[arg-type]
    assert check(quote, altered, page) is not None
    if quote.derive is None:  # derived figures may absorb a page digit (a rounding)
        moved = _alter(page, re.search(quote.locator, page, flags=re.M))  # type: ignore[arg-type]
        assert check(quote, source, moved) is not None


def test_the_changelog_section_is_the_current_one() -> None:
    """The changelog quotes come from the unreleased section and the newest release (0.2.0),
    not from older history."""
    text = _read(CHANGES)
    assert text.count("\n## [") == 2 and "## [Unreleased]" in text and "## [0.2.0]" in text


def test_team19_baseline_lines_come_from_the_stored_counts(tmp_path: Path) -> None:
    """training.md's dashed lines of learning_curve_team19.png are the counts stored beside the
    checkpoint, which ``plot_curve --ref-file`` reads; a malformed entry is refused."""
    from training.plot_curve import load_refs

    stored = ROOT / "training/checkpoints/team19/baselines_validation.json"
    refs = load_refs(stored)
    assert refs == {"basic_motion (validation episodes)": 1.0,
                    "nonprobabilistic (validation episodes)": 0.85}  # fmt: skip
    m = re.search(r"basic motion (\d+) of (\d+) and non-probabilistic (\d+) of\s+(\d+)",
                  _read(TRAINING))  # fmt: skip
    assert m is not None and (int(m[1]) / int(m[2]), int(m[3]) / int(m[4])) == (1.0, 0.85)
    bad = tmp_path / "bad.json"
    bad.write_text('{"policies": {"x": {"found": 5, "episodes": 4}}}')
    with pytest.raises(ValueError, match=r"policies\.x needs integers 0 <= found <= episodes"):
        load_refs(bad)
