"""baselines.evaluation.stats against closed forms and published values: Wilson's interval,
McNemar's exact test, the pairing of episodes, censored times to find, the paired bootstrap
(reproducible, and covering the true difference in a Monte Carlo check), the fraction found by a
time and its quantiles, and the multi-seed report: the interquartile mean and the stratified (seeds
x episodes) bootstrap, by hand and in a Monte Carlo check of its coverage."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.stats import binomtest

import baselines.evaluation.stats as stats_module
from baselines.evaluation.episodes import EpisodeResult
from baselines.evaluation.stats import (
    SeedSpread,
    censored_ttf,
    compare_paired,
    found_by,
    interquartile_mean,
    mcnemar_exact,
    pair_episodes,
    paired_bootstrap,
    seed_spread,
    stratified_bootstrap,
    ttf_quantiles,
    wilson_interval,
)


def _rec(i: int, t: float | None, policy: str = "a", n_rays: int = 16) -> EpisodeResult:
    return EpisodeResult(
        policy=policy, n_rays=n_rays, index=i, seed=i, target_speed_mps=0.1,
        target_heading_rad=0.0, found=t is not None,
        found_at_s=None if t is None else 600.0 + t, time_to_find_s=t, clues_found=0,
        mass_swept=0.0, steps=10,
    )  # fmt: skip


# ---------------------------------------------------------------------- Wilson
@pytest.mark.parametrize(("k", "n"), [(0, 10), (5, 10), (10, 10), (45, 100), (499, 500)])
def test_wilson_interval_closed_form(k: int, n: int) -> None:
    """Wilson's interval is the set of p with |k/n - p| <= z sqrt(p (1 - p) / n): the roots of
    (1 + z^2/n) p^2 - (2 k/n + z^2/n) p + (k/n)^2 = 0, z = 1.959964 (95 %)."""
    z, ph = 1.959964, k / n
    roots = np.sort(np.roots([1 + z * z / n, -(2 * ph + z * z / n), ph * ph]).real)
    np.testing.assert_allclose(wilson_interval(k, n), roots, atol=1e-9)
    assert wilson_interval(0, 10)[1] == pytest.approx(0.2775, abs=1e-4)  # textbook value


def test_wilson_interval_for_45_of_50_by_hand() -> None:
    """Wilson (1927) score interval for 45 of 50 at 95 %, computed by hand: 0.7864-0.9565."""
    lo, hi = wilson_interval(45, 50)
    assert lo == pytest.approx(0.7864, abs=1e-4)
    assert hi == pytest.approx(0.9565, abs=1e-4)


@pytest.mark.parametrize(
    ("k", "n", "lo", "hi"),
    [(81, 263, 0.2553, 0.3662), (15, 148, 0.0624, 0.1605), (0, 20, 0.0, 0.1611),
     (1, 29, 0.0061, 0.1718)],
)  # fmt: skip
def test_wilson_interval_matches_newcombe_1998(k: int, n: int, lo: float, hi: float) -> None:
    """Newcombe (1998), Stat. Med. 17:857, Table I, method 3 (score interval without
    continuity correction)."""
    got = wilson_interval(k, n)
    assert got[0] == pytest.approx(lo, abs=1e-4) and got[1] == pytest.approx(hi, abs=1e-4)
    assert wilson_interval(0, 0) == (0.0, 1.0)


# ---------------------------------------------------------------------- McNemar
@pytest.mark.parametrize(
    ("b", "c", "p"),
    [(0, 0, 1.0), (0, 3, 2 / 8), (1, 5, 2 * 7 / 64), (4, 1, 2 * 6 / 32), (0, 6, 2 / 64),
     (3, 3, 1.0), (2, 3, 1.0)],
)  # fmt: skip
def test_mcnemar_exact_by_hand(b: int, c: int, p: float) -> None:
    """p = min(1, 2 P(X <= min(b, c))), X ~ Bin(b + c, 1/2), counted by hand: e.g. 1 vs 5
    discordant pairs, P(X <= 1) = (1 + 6) / 64."""
    assert mcnemar_exact(b, c) == pytest.approx(p, rel=1e-12)
    assert mcnemar_exact(c, b) == pytest.approx(p, rel=1e-12)


@pytest.mark.parametrize(("b", "c"), [(1, 9), (7, 12), (81, 63), (30, 30), (0, 17), (40, 2)])
def test_mcnemar_exact_is_scipys_binomial_test(b: int, c: int) -> None:
    assert mcnemar_exact(b, c) == pytest.approx(binomtest(b, b + c, 0.5).pvalue, rel=1e-9)


def test_mcnemar_of_the_six_robot_table() -> None:
    """docs/training.md: 81 episodes found by basic motion alone, 63 by PPO alone: p = 0.16."""
    assert round(mcnemar_exact(81, 63), 2) == 0.16
    with pytest.raises(ValueError, match=">= 0"):
        mcnemar_exact(-1, 3)


# ---------------------------------------------------------------------- pairing, censoring
def test_pair_episodes_matches_rays_index_and_seed() -> None:
    a = [_rec(0, 10.0), _rec(1, None), _rec(2, 30.0), _rec(3, 5.0, n_rays=40)]
    b = [_rec(2, None, "b"), _rec(0, 20.0, "b"), _rec(3, 5.0, "b"), _rec(9, 1.0, "b")]
    pairs = pair_episodes(a, b)
    assert [(x.index, y.index) for x, y in pairs] == [(0, 0), (2, 2)]  # 3: other rays; 1, 9
    as_dicts = pair_episodes([{"n_rays": 16, "index": 2, "seed": 2}], [vars_of(r) for r in b])
    assert as_dicts[0][1]["policy"] == "b"
    with pytest.raises(ValueError, match="two records"):
        pair_episodes(a, [*b, _rec(0, 1.0, "b")])


def vars_of(r: EpisodeResult) -> dict[str, Any]:
    from dataclasses import asdict

    return asdict(r)


def test_censored_ttf_counts_misses_at_the_limit() -> None:
    recs = [_rec(0, 100.0), _rec(1, None), {"found": True, "time_to_find_s": 7.5},
            {"found": False, "time_to_find_s": None}]  # fmt: skip
    np.testing.assert_array_equal(censored_ttf(recs, 1800.0), [100.0, 1800.0, 7.5, 1800.0])


# ---------------------------------------------------------------------- paired bootstrap
def test_paired_bootstrap_is_reproducible_and_paired() -> None:
    rng = np.random.default_rng(3)
    x, y = rng.normal(size=40), rng.normal(size=40)
    one = paired_bootstrap(x, y, np.mean, n_boot=500, seed=11)
    assert one == paired_bootstrap(x, y, np.mean, n_boot=500, seed=11)
    assert one != paired_bootstrap(x, y, np.mean, n_boot=500, seed=12)
    assert one[0] == pytest.approx(np.mean(x) - np.mean(y))
    assert one[1] < one[0] < one[2]
    # pairs resampled together: y = x + 3 gives a difference of exactly -3 in every resample
    assert paired_bootstrap(x, x + 3.0, np.median, n_boot=200, seed=0) == pytest.approx(
        (-3.0, -3.0, -3.0)
    )
    # the interval by hand: the percentiles of the resampled differences, same generator
    idx = np.random.default_rng(11).integers(0, 40, size=(500, 40))
    d = np.array([np.mean(x[i]) - np.mean(y[i]) for i in idx])
    assert one[1:] == pytest.approx(tuple(np.quantile(d, [0.025, 0.975])))
    with pytest.raises(ValueError, match="paired"):
        paired_bootstrap(x, y[:-1], np.mean)
    with pytest.raises(ValueError, match="n_boot"):
        paired_bootstrap(x, y, np.mean, n_boot=0)


@pytest.mark.parametrize("stat", [np.mean, np.median])
def test_paired_bootstrap_covers_the_true_difference(stat: Any) -> None:
    """Monte Carlo: 200 paired samples of 100 episodes whose per-episode difficulty is shared
    (exponential) and whose second policy is 40 s slower on every episode plus noise; the
    95 % interval of stat(y) - stat(x) covers the true 40 s in at least 90 % of them (the
    mean's in at most 99 %; the difference of two medians is conservative: every time here)."""
    rng = np.random.default_rng(2024)
    covered = 0
    for trial in range(200):
        base = rng.exponential(600.0, size=100)
        x = base + rng.normal(0.0, 60.0, size=100)
        y = base + 40.0 + rng.normal(0.0, 60.0, size=100)
        # the true difference of the statistic: the noise is symmetric and the same for both
        _, lo, hi = paired_bootstrap(y, x, stat, n_boot=400, seed=trial)
        covered += lo <= 40.0 <= hi
    assert covered / 200 >= 0.90, covered
    if stat is np.mean:
        assert covered / 200 <= 0.99, covered


# ---------------------------------------------------------------------- found by t, quantiles
def test_found_by_counts_all_episodes() -> None:
    """Fraction of ALL episodes found within t (misses in the denominator), right-continuous."""
    recs = [_rec(0, 100.0), _rec(1, None), _rec(2, 300.0), _rec(3, None), _rec(4, 100.0)]
    got = found_by(recs, [0.0, 99.9, 100.0, 299.0, 300.0, 1800.0, math.inf])
    np.testing.assert_allclose(got, [0, 0, 0.4, 0.4, 0.6, 0.6, 0.6])
    assert found_by([], [10.0]).tolist() == [0.0]


def test_ttf_quantiles_by_hand() -> None:
    """10 episodes, 9 found at 10, 20, ..., 90 s: 25 % are found by the 3rd (30 s), 50 % by
    the 5th, 75 % by the 8th, 90 % by the 9th (9 of 10, not 9.000000000000002); 95 % never."""
    recs = [_rec(i, 10.0 * (i + 1)) for i in range(9)] + [_rec(9, None)]
    q = ttf_quantiles(recs, (25, 50, 75, 90, 95))
    assert q == {25: 30.0, 50: 50.0, 75: 80.0, 90: 90.0, 95: None}
    for p, t in q.items():  # the quantile is where found_by first reaches p %
        if t is not None:
            assert found_by(recs, [t])[0] >= p / 100 > found_by(recs, [t - 1e-6])[0]


# ---------------------------------------------------------------------- a comparison
def test_compare_paired_by_hand() -> None:
    ref = [_rec(0, 100.0, "r"), _rec(1, 200.0, "r"), _rec(2, None, "r"), _rec(3, 50.0, "r")]
    mine = [_rec(0, None), _rec(1, 100.0), _rec(2, 400.0), _rec(3, None), _rec(7, 1.0)]
    c = compare_paired(ref, mine, 1000.0, n_boot=300, seed=5)
    assert c is not None
    assert (c["pairs"], c["only_reference"], c["only_this"]) == (4, 2, 1)
    assert c["mcnemar_p"] == pytest.approx(1.0)
    # censored: mine 1000, 100, 400, 1000 (median 700, mean 625); ref 100, 200, 1000, 50
    # (median 150, mean 337.5)
    assert c["median_ttf_diff_s"][0] == pytest.approx(550.0)
    assert c["mean_ttf_diff_s"][0] == pytest.approx(287.5)
    x, y = np.array([1000.0, 100.0, 400.0, 1000.0]), np.array([100.0, 200.0, 1000.0, 50.0])
    assert c["mean_ttf_diff_s"] == pytest.approx(list(paired_bootstrap(x, y, np.mean, 300, 5)))
    assert compare_paired(ref, [_rec(9, 1.0)], 1000.0) is None


def test_protocol_test_table_pairs_each_policy_with_basic_motion() -> None:
    """training.protocol's test summary (learned vs scripted teams) carries the paired columns
    per team size, the reference being basic motion; without a time limit, none."""
    from dataclasses import asdict

    from baselines.evaluation.report import summarise_teams, teams_markdown

    times = {"ppo:run/best": [100.0, None, 300.0, None], "basic_motion": [200.0, 50.0, None, None]}
    records = [{**asdict(_rec(i, t, policy)), "robots": n, "terrain": 300}
               for n in (6, 19) for policy, ts in times.items()
               for i, t in enumerate(ts)]  # fmt: skip
    rows = summarise_teams(records, 1800.0)
    by = {(r["robots"], r["policy"]): r for r in rows}
    assert by[(6, "basic_motion")]["paired"] is None
    p = by[(19, "ppo:run/best")]["paired"]
    assert (p["reference"], p["pairs"], p["only_reference"], p["only_this"]) == (
        "basic_motion", 4, 1, 1
    )  # fmt: skip
    table = teams_markdown(rows, 1800.0)
    assert table.count("vs basic_motion: found by basic_motion only / by this only") == 2
    assert "| ppo:run/best | 16 | 4 | 50.0 % |" in table and "| 1 / 1 | 1 |" in table
    assert "paired" not in summarise_teams(records)[0]


# ---------------------------------------------------------------------- several seeds
def test_interquartile_mean_by_hand() -> None:
    """floor(n / 4) values cut from each end of the sorted values (rliable's IQM)."""
    assert interquartile_mean([8, 1, 7, 2, 6, 3, 5, 4]) == pytest.approx(4.5)  # mean of 3..6
    assert interquartile_mean([5, 1, 4, 2, 3]) == pytest.approx(3.0)  # 2, 3, 4 of 5
    assert interquartile_mean([10.0, 1.0, 2.0, 3.0]) == pytest.approx(2.5)  # 2, 3
    assert interquartile_mean([0.0, 0.0, 9.0]) == pytest.approx(3.0)  # n <= 3: the mean
    assert interquartile_mean(np.full(7, 0.35)) == pytest.approx(0.35, abs=1e-15)
    assert interquartile_mean([100.0] * 12 + [-1e9, 1e9]) == pytest.approx(100.0)


@given(st.lists(st.floats(-1e6, 1e6), min_size=1, max_size=40))
def test_interquartile_mean_is_the_mean_of_the_middle(values: list[float]) -> None:
    srt, n = sorted(values), len(values)
    middle = srt[n // 4 : n - n // 4]
    got = interquartile_mean(values)
    assert got == pytest.approx(sum(middle) / len(middle), rel=1e-9, abs=1e-6)
    assert srt[0] - 1e-6 <= got <= srt[-1] + 1e-6


@pytest.mark.parametrize("bad", [[], [[1.0, 2.0]], [1.0, math.nan], [math.inf, 1.0]])
def test_interquartile_mean_rejects_empty_and_non_finite(bad: Any) -> None:
    with pytest.raises(ValueError, match=r"^x must"):
        interquartile_mean(bad)


def _by_hand(
    x: np.ndarray, stat: Any, n_boot: int, seed: int, chunk: int, level: float = 0.95
) -> tuple[float, float]:
    """The two-level bootstrap spelt out, replicate by replicate: per chunk of replicates, the
    seed indices, then the episode indices, one row shared by all drawn seeds."""
    s, e = x.shape
    rng = np.random.default_rng(seed)
    reps = []
    for start in range(0, n_boot, chunk):
        c = min(chunk, n_boot - start)
        seeds, episodes = rng.integers(0, s, size=(c, s)), rng.integers(0, e, size=(c, e))
        reps += [float(stat(x[seeds[b]][:, episodes[b]].mean(axis=1))) for b in range(c)]
    lo, hi = np.quantile(reps, [(1 - level) / 2, (1 + level) / 2])
    return float(lo), float(hi)


@pytest.mark.parametrize("stat", [np.mean, np.min, interquartile_mean])
@pytest.mark.parametrize("shape", [(4, 30), (1, 25), (6, 1)])
def test_stratified_bootstrap_by_hand(stat: Any, shape: tuple[int, int]) -> None:
    """The interval is the percentiles of the statistic over replicates drawn as documented
    (one chunk here); S = 1 resamples the episodes alone, E = 1 the seeds alone."""
    x = (np.random.default_rng(7).random(shape) < 0.4).astype(np.float64)
    x[:, 0] = 0.25  # a non-binary score too
    got = stratified_bootstrap(x, stat, n_boot=300, seed=3, level=0.9)
    assert got == pytest.approx(_by_hand(x, stat, 300, 3, 300, level=0.9), rel=1e-12, abs=1e-15)


def test_stratified_bootstrap_in_several_chunks(monkeypatch: pytest.MonkeyPatch) -> None:
    """Small chunks (4 replicates of 3 seeds + 10 episodes in 64 cells, the last one partial)
    give the replicates of the spelt-out loop with the same chunks."""
    monkeypatch.setattr(stats_module, "_CHUNK_CELLS", 64)
    x = np.random.default_rng(1).normal(size=(3, 10))
    for stat in (np.mean, np.max):
        got = stratified_bootstrap(x, stat, n_boot=102, seed=5)
        assert got == pytest.approx(_by_hand(x, stat, 102, 5, 4), rel=1e-12)


def test_stratified_bootstrap_shares_the_episodes_across_seeds() -> None:
    """Seeds with identical rows: with one episode index per replicate shared by the seeds,
    every replicate's seeds agree, so the interval is that of one seed (same width, within
    Monte Carlo error), not sqrt(S) narrower as with independent indices per seed."""
    row = (np.random.default_rng(0).random(100) < 0.5).astype(np.float64)
    one = stratified_bootstrap(row[None, :], np.mean, n_boot=2000, seed=1)
    six = stratified_bootstrap(np.tile(row, (6, 1)), np.mean, n_boot=2000, seed=1)
    assert six[1] - six[0] == pytest.approx(one[1] - one[0], rel=0.15)
    half = 1.959964 * math.sqrt(row.mean() * (1 - row.mean()) / 100)  # the normal interval
    assert six[1] - six[0] == pytest.approx(2 * half, rel=0.15)


@pytest.mark.parametrize("value", [0.0, 1.0, 0.5])
@pytest.mark.parametrize("shape", [(1, 1), (1, 50), (3, 1), (5, 200)])
def test_seed_spread_collapses_when_all_outcomes_are_equal(
    value: float, shape: tuple[int, int]
) -> None:
    sp = seed_spread(np.full(shape, value), n_boot=100, seed=0)
    assert (sp.seeds, sp.episodes) == shape
    assert sp.per_seed == (value,) * shape[0]
    assert (sp.mean, sp.iqm, sp.worst, sp.best, sp.spread) == (value, value, value, value, 0.0)
    assert sp.mean_ci == sp.iqm_ci == sp.worst_ci == (value, value)
    assert stratified_bootstrap(np.full(shape, value), np.median, n_boot=100) == (value, value)


def test_seed_spread_by_hand() -> None:
    """Three seeds on four episodes: found 4, 2 and 1 of them."""
    x = np.array([[1, 1, 1, 1], [1, 0, 1, 0], [0, 0, 0, 1]], dtype=np.float64)
    sp = seed_spread(x, n_boot=500, seed=9)
    assert sp.per_seed == (1.0, 0.5, 0.25)
    assert sp.mean == pytest.approx(1.75 / 3)
    assert sp.iqm == pytest.approx(1.75 / 3)  # 3 seeds: nothing cut
    assert (sp.worst, sp.best, sp.spread) == (0.25, 1.0, 0.75)
    assert sp.mean_ci == stratified_bootstrap(x, np.mean, n_boot=500, seed=9)
    assert sp.iqm_ci == stratified_bootstrap(x, interquartile_mean, n_boot=500, seed=9)
    assert sp.worst_ci == stratified_bootstrap(x, np.min, n_boot=500, seed=9)
    assert 0.0 <= sp.worst_ci[0] <= sp.worst_ci[1] <= 1.0
    with pytest.raises(AttributeError):
        sp.mean = 0.0  # type: ignore[misc]  # frozen


_outcomes = st.tuples(st.integers(1, 6), st.integers(1, 12), st.booleans()).flatmap(
    lambda t: arrays(
        np.float64, (t[0], t[1]),
        elements=st.sampled_from([0.0, 1.0]) if t[2] else st.floats(0.0, 1.0, width=32),
    )
)  # fmt: skip


@given(_outcomes, st.integers(0, 2**32 - 1))
def test_seed_spread_points_are_functions_of_the_per_seed_means(x: np.ndarray, seed: int) -> None:
    sp = seed_spread(x, n_boot=200, seed=seed)
    per_seed = x.mean(axis=1)
    assert isinstance(sp, SeedSpread)
    assert (sp.seeds, sp.episodes) == x.shape
    assert sp.per_seed == tuple(per_seed.tolist())
    assert sp.mean == float(np.mean(per_seed))
    assert sp.iqm == interquartile_mean(per_seed)
    assert (sp.worst, sp.best) == (float(per_seed.min()), float(per_seed.max()))
    assert sp.spread == sp.best - sp.worst >= 0.0
    for lo, hi in (sp.mean_ci, sp.iqm_ci, sp.worst_ci):
        assert 0.0 <= lo <= hi <= 1.0 + 1e-12
    assert sp.mean_ci[0] - 1e-12 <= sp.mean <= sp.mean_ci[1] + 1e-12
    assert sp.worst_ci[0] <= sp.iqm_ci[1] and sp.mean_ci[0] <= sp.iqm_ci[1] + 1e-12


def test_stratified_bootstrap_covers_the_population_mean() -> None:
    """Monte Carlo: 200 variants of 5 seeds x 200 paired Bernoulli episodes. Seed s finds the
    person of episode e with probability 0.6 + u_s + v_e, u_s ~ U(-0.08, 0.08) (the training
    run), v_e ~ U(-0.2, 0.2) (the episode's difficulty, shared by all seeds), so the population
    mean is exactly 0.6. The 95 % interval of the mean covers it in 90-99 % of the variants
    (about 95.5 % over 2000 variants; fewer than 5 seeds or a larger seed spread undercover,
    as percentile intervals over a handful of seeds do)."""
    rng = np.random.default_rng(2022)
    covered, widths = 0, []
    for trial in range(200):
        u, v = rng.uniform(-0.08, 0.08, size=(5, 1)), rng.uniform(-0.2, 0.2, size=(1, 200))
        x = (rng.random((5, 200)) < 0.6 + u + v).astype(np.float64)
        lo, hi = stratified_bootstrap(x, np.mean, n_boot=300, seed=trial)
        covered += lo <= 0.6 <= hi
        widths.append(hi - lo)
    assert 0.90 <= covered / 200 <= 0.99, covered
    # sd of the grand mean: sqrt(0.08^2/3/5 + 0.2^2/3/200 + ~0.6*0.4/1000) = 0.0296
    assert np.mean(widths) == pytest.approx(2 * 1.96 * 0.0296, rel=0.2)


def test_stratified_bootstrap_is_reproducible() -> None:
    x = np.random.default_rng(4).random((4, 60))
    one = stratified_bootstrap(x, np.mean, n_boot=400, seed=11)
    assert one == stratified_bootstrap(x, np.mean, n_boot=400, seed=11)
    assert one != stratified_bootstrap(x, np.mean, n_boot=400, seed=12)
    assert seed_spread(x, n_boot=400, seed=11) == seed_spread(x, n_boot=400, seed=11)
    wide = stratified_bootstrap(x, np.mean, n_boot=400, seed=11, level=0.99)
    assert wide[0] <= one[0] <= one[1] <= wide[1]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"outcomes": [1.0, 0.0]}, "^outcomes must be a 2-D"),
     ({"outcomes": np.zeros((0, 5))}, "^outcomes must be a 2-D"),
     ({"outcomes": np.zeros((3, 0))}, "^outcomes must be a 2-D"),
     ({"outcomes": [[1.0, math.nan]]}, "^outcomes must be finite"),
     ({"outcomes": [[1.0], [-math.inf]]}, "^outcomes must be finite"),
     ({"n_boot": 99}, r"^n_boot must be an integer in \[100, 1_000_000\]"),
     ({"n_boot": 1_000_001}, "^n_boot must"), ({"n_boot": 500.0}, "^n_boot must"),
     ({"n_boot": True}, "^n_boot must"), ({"level": 0.0}, r"^level must be in \(0, 1\)"),
     ({"level": 1.0}, "^level must"), ({"level": math.nan}, "^level must"),
     ({"statistic": lambda m: math.nan}, "^statistic returned 100 non-finite"),
     ({"statistic": lambda m: math.inf if m.max() > 0.75 else 0.0}, "^statistic returned")],
)  # fmt: skip
def test_stratified_bootstrap_rejects_bad_input(kwargs: dict[str, Any], match: str) -> None:
    args: dict[str, Any] = {"outcomes": [[1.0, 0.0], [0.0, 0.0]], "statistic": np.mean,
                            "n_boot": 100, **kwargs}  # fmt: skip
    with pytest.raises(ValueError, match=match):
        stratified_bootstrap(**args)
    if "statistic" not in kwargs and "level" not in kwargs:
        with pytest.raises(ValueError, match=match):
            seed_spread(args["outcomes"], n_boot=args["n_boot"])
