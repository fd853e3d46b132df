"""The paper's search-success results (Table II, §V-B, §VI) on a reduced grid (slow)."""

from __future__ import annotations

import math

import pytest

from baselines.evaluate import evaluate, summarise

pytestmark = pytest.mark.slow


def _rates(**kw: object) -> dict[tuple[str, int], float]:
    rows = summarise(evaluate(progress=False, workers=2, **kw))  # type: ignore[arg-type]
    return {(r["policy"], r["n_rays"]): r["success_rate"] for r in rows}


@pytest.mark.xfail(
    strict=True,
    reason="Table II (45 % with 3 rays, 100 % with 40) is not reproduced: our success is flat "
    "at ~90 % for 3-40 rays on the full 500-episode grid (docs/results.md). On our terrain the "
    "path-averaged slopes are gentle, so even 3 rays give near-circular curves, and the basic "
    "motion follows circles about the LKP between returns to the curves.",
)
def test_table_ii_success_rises_with_rays() -> None:
    """Table II of [M11]: success rises from 45 % (3 rays) to 100 % (40 rays); we ask for at
    least a 25-point rise on a 5 x 10 grid."""
    r = _rates(policies=["basic_motion"], rays=[3, 40], n_speeds=5, n_directions=10)
    assert r[("basic_motion", 40)] - r[("basic_motion", 3)] >= 0.25


def test_probabilistic_beats_nonprobabilistic() -> None:
    """§V-B of [M11]: the isoprobability curves beat random circles (100 % vs 25 % there; we
    require the ordering with a margin on a 5 x 10 grid)."""
    r = _rates(
        policies=["basic_motion", "nonprobabilistic"], rays=[40], n_speeds=5, n_directions=10
    )
    assert r[("basic_motion", 40)] >= r[("nonprobabilistic", 40)] + 0.05


def test_section_vi_example_is_found() -> None:
    """§VI of [M11]: the child at 0.17 m/s heading -150 deg is found (at 3519 s in the paper's
    run); over 20 seeds ours finds it in every run, within the 2 h of search."""
    res = evaluate(["basic_motion"], fixed_target=(0.17, math.radians(-150.0)), episodes=20,
                   progress=False, workers=2)  # fmt: skip
    assert all(r.found for r in res)
    assert all(r.found_at_s is not None and r.found_at_s <= 9000.0 for r in res)
