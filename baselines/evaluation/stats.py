"""Statistics of evaluation records: binomial intervals, paired tests, time to find.

Pure functions of numbers or of episode records (an
:class:`~baselines.evaluation.episodes.EpisodeResult`
or its JSON dict, as in ``episodes.jsonl``). Policies evaluated on the same grid meet the same
episodes, so they are compared on matched pairs (:func:`pair_episodes`): McNemar's exact test
on found / not found (:func:`mcnemar_exact`) and a paired bootstrap of a statistic of the time
to find with misses counted at the time limit (:func:`censored_ttf`, :func:`paired_bootstrap`).
The fraction of all episodes found by a search time (:func:`found_by`, :func:`ttf_quantiles`)
is the planner's probability of success over time.

Several training runs (seeds) of one variant, each scored on the same test episodes, are
reported as in Gorsane et al. (NeurIPS 2022) and rliable (Agarwal et al., NeurIPS 2021): the
interquartile mean over seeds (:func:`interquartile_mean`) and the mean, IQM and worst seed with
stratified bootstrap intervals over seeds and episodes (:func:`stratified_bootstrap`,
:func:`seed_spread`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "PAIR_KEY",
    "SeedSpread",
    "bootstrap_interval",
    "censored_ttf",
    "compare_paired",
    "discordant",
    "found_by",
    "interquartile_mean",
    "mcnemar_exact",
    "pair_episodes",
    "paired_bootstrap",
    "seed_spread",
    "stratified_bootstrap",
    "ttf_quantiles",
    "wilson_interval",
]

#: The fields that identify an episode across policies: the same ray count, grid cell and seed.
PAIR_KEY = ("n_rays", "index", "seed")


def wilson_interval(k: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion ``k / n`` (95 % by default).

    Returns ``(0, 1)`` for ``n = 0``.
    """
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (max(0.0, centre - half), min(1.0, centre + half))


def mcnemar_exact(only_a: int, only_b: int) -> float:
    """McNemar's exact test: the two-sided binomial p-value of the discordant pairs.

    Under the null hypothesis (both policies find the person equally often) each discordant
    pair is found by ``a`` alone with probability 1/2, so ``p = min(1, 2 P(X <= min(b, c)))``
    with ``X ~ Binomial(b + c, 1/2)``; 1 when there is no discordant pair.

    Args:
        only_a: Pairs found by the first policy only.
        only_b: Pairs found by the second policy only.
    """
    from scipy.stats import binom

    if only_a < 0 or only_b < 0:
        raise ValueError(f"discordant counts must be >= 0, got {only_a}, {only_b}")
    n = only_a + only_b
    if n == 0:
        return 1.0
    return float(min(1.0, 2.0 * binom.cdf(min(only_a, only_b), n, 0.5)))


def _field(record: Any, name: str) -> Any:
    """A record's field: an attribute (EpisodeResult) or a key (its JSON dict)."""
    return record[name] if isinstance(record, dict) else getattr(record, name)


def pair_episodes(
    recs_a: Iterable[Any], recs_b: Iterable[Any], key_fields: Sequence[str] = PAIR_KEY
) -> list[tuple[Any, Any]]:
    """The records of two policies matched on ``key_fields`` (default ``(n_rays, index,
    seed)``; ``("index", "seed")`` pairs cells of different ray counts), sorted by it (so
    the pairs, and a bootstrap of them, do not depend on the order the records came in).

    Episodes only one side has are left out.

    Raises:
        ValueError: If one side holds two records of the same episode.
    """
    by_key: dict[tuple[Any, ...], Any] = {}
    for r in recs_b:
        key = tuple(_field(r, k) for k in key_fields)
        if key in by_key:
            raise ValueError(f"two records of episode {dict(zip(key_fields, key, strict=True))}")
        by_key[key] = r
    pairs: list[tuple[tuple[Any, ...], Any, Any]] = []
    seen = set()
    for r in recs_a:
        key = tuple(_field(r, k) for k in key_fields)
        if key in seen:
            raise ValueError(f"two records of episode {dict(zip(key_fields, key, strict=True))}")
        seen.add(key)
        if key in by_key:
            pairs.append((key, r, by_key[key]))
    pairs.sort(key=lambda p: p[0])
    return [(a, b) for _, a, b in pairs]


def censored_ttf(records: Iterable[Any], limit_s: float) -> NDArray[np.float64]:
    """Time to find of each record, s since the search started; a miss counts as ``limit_s``."""
    out = []
    for r in records:
        t = _field(r, "time_to_find_s")
        out.append(float(limit_s) if not _field(r, "found") or t is None else float(t))
    return np.asarray(out, dtype=np.float64)


def bootstrap_interval(
    x: Sequence[float] | NDArray[np.float64],
    stat: Callable[[NDArray[np.float64]], float] = np.mean,
    n_boot: int = 2000,
    seed: int = 0,
    level: float = 0.95,
) -> tuple[float, float, float]:
    """``stat(x)`` with its percentile bootstrap interval (resamples of ``len(x)`` values drawn
    with replacement by ``numpy.random.default_rng(seed)``).

    Returns:
        ``(estimate, lo, hi)``.

    Raises:
        ValueError: On an empty or non-1-D input, ``n_boot < 1`` or a level not in (0, 1).
    """
    a = np.asarray(x, dtype=np.float64)
    if a.ndim != 1 or a.size == 0:
        raise ValueError(f"x must be a non-empty 1-D array, got shape {a.shape}")
    return paired_bootstrap(a, np.zeros_like(a), stat, n_boot, seed, level)


def paired_bootstrap(
    x: Sequence[float] | NDArray[np.float64],
    y: Sequence[float] | NDArray[np.float64],
    stat: Callable[[NDArray[np.float64]], float],
    n_boot: int = 2000,
    seed: int = 0,
    level: float = 0.95,
) -> tuple[float, float, float]:
    """``stat(x) - stat(y)`` with its percentile bootstrap interval over paired resamples.

    Each resample draws ``len(x)`` pair indices with replacement (``numpy.random.default_rng
    (seed)``), the same for ``x`` and ``y``, so the pairing is kept.

    Args:
        x, y: Paired values (``x[i]`` and ``y[i]`` belong to the same episode).
        stat: A statistic of a 1-D array (e.g. ``np.median``); one that takes ``axis``
            (``np.median``, ``np.mean``) is applied to all resamples at once.
        n_boot: Resamples.
        seed: The generator's seed (the same seed gives the same interval).
        level: Coverage of the interval.

    Returns:
        ``(estimate, lo, hi)``.

    Raises:
        ValueError: On empty or unequal-length inputs, ``n_boot < 1`` or a level not in (0, 1).
    """
    a, b = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    if a.ndim != 1 or a.shape != b.shape or a.size == 0:
        raise ValueError(f"x and y must be paired 1-D arrays, got shapes {a.shape}, {b.shape}")
    if n_boot < 1 or not 0.0 < level < 1.0:
        raise ValueError(f"n_boot must be >= 1 and level in (0, 1), got {n_boot}, {level}")
    idx = np.random.default_rng(seed).integers(0, a.size, size=(n_boot, a.size))
    diffs = _resampled(a[idx], stat) - _resampled(b[idx], stat)
    lo, hi = np.quantile(diffs, [(1.0 - level) / 2.0, (1.0 + level) / 2.0])
    return float(stat(a)) - float(stat(b)), float(lo), float(hi)


def _resampled(
    rows: NDArray[np.float64], stat: Callable[[NDArray[np.float64]], float]
) -> NDArray[np.float64]:
    """``stat`` of each row: in one call where it takes ``axis`` (``np.median``, ``np.mean``)."""
    try:
        out = np.asarray(stat(rows, axis=1), dtype=np.float64)  # type: ignore[call-arg]
    except TypeError:
        out = np.array([float(stat(r)) for r in rows])
    if out.shape != rows.shape[:1]:
        out = np.array([float(stat(r)) for r in rows])
    return out


def found_by(records: Sequence[Any], times_s: Sequence[float] | NDArray[np.float64]) -> Any:
    """The fraction of ALL episodes found within each search time (s since the search started).

    Misses count in the denominator, so the curve ends at the success rate, not at 1.
    """
    t = np.sort(censored_ttf([r for r in records if _field(r, "found")], math.inf))
    return np.searchsorted(t, np.asarray(times_s, dtype=np.float64), side="right") / max(
        len(records), 1
    )


def ttf_quantiles(
    records: Sequence[Any], percents: Sequence[int] = (25, 50, 75, 90)
) -> dict[int, float | None]:
    """The search time by which ``p`` % of ALL episodes are found, per ``p`` (None: not
    reached, the success rate is below ``p`` %).

    The smallest ``t`` with :func:`found_by` ``>= p / 100``: the ``ceil(p n / 100)``-th
    shortest time to find.
    """
    t = np.sort(censored_ttf([r for r in records if _field(r, "found")], math.inf))
    out: dict[int, float | None] = {}
    for p in percents:
        k = -(-int(p) * len(records) // 100)  # ceil in integers
        out[int(p)] = float(t[k - 1]) if 1 <= k <= t.size else None
    return out


def discordant(pairs: Sequence[tuple[Any, Any]]) -> tuple[int, int]:
    """``(only_a, only_b)``: the pairs (:func:`pair_episodes`) found by the first side only
    and by the second only, the counts McNemar's test (:func:`mcnemar_exact`) reads."""
    only_a = sum(bool(_field(a, "found")) and not _field(b, "found") for a, b in pairs)
    only_b = sum(bool(_field(b, "found")) and not _field(a, "found") for a, b in pairs)
    return only_a, only_b


def compare_paired(
    recs_ref: Sequence[Any], recs: Sequence[Any], limit_s: float, n_boot: int = 2000, seed: int = 0
) -> dict[str, Any] | None:
    """A policy against a reference on their common episodes (:func:`pair_episodes`).

    Returns:
        None if they share no episode, else ``pairs``, ``only_reference`` and ``only_this``
        (episodes found by one side only), ``mcnemar_p`` (:func:`mcnemar_exact`), and
        ``median_ttf_diff_s`` / ``mean_ttf_diff_s``: ``[estimate, lo, hi]`` of this policy's
        median / mean time to find minus the reference's, misses at ``limit_s``
        (:func:`censored_ttf`), with the 95 % :func:`paired_bootstrap` interval.
    """
    pairs = pair_episodes(recs, recs_ref)
    if not pairs:
        return None
    mine, ref = [p[0] for p in pairs], [p[1] for p in pairs]
    only_this, only_ref = discordant(pairs)
    x, y = censored_ttf(mine, limit_s), censored_ttf(ref, limit_s)
    return {
        "pairs": len(pairs),
        "only_reference": only_ref,
        "only_this": only_this,
        "mcnemar_p": mcnemar_exact(only_ref, only_this),
        "median_ttf_diff_s": list(paired_bootstrap(x, y, np.median, n_boot, seed)),
        "mean_ttf_diff_s": list(paired_bootstrap(x, y, np.mean, n_boot, seed)),
    }


# ---------------------------------------------------------------------- several seeds
#: Values drawn per chunk of bootstrap replicates (episode and seed indices): bounds the memory
#: of :func:`stratified_bootstrap` to a few arrays of this size, whatever ``n_boot``.
_CHUNK_CELLS = 1 << 20
#: The accepted range of bootstrap replicates.
_N_BOOT_RANGE = (100, 1_000_000)


def interquartile_mean(x: Sequence[float] | NDArray[np.float64]) -> float:
    """The interquartile mean (IQM): the mean of the middle 50 % of the values.

    rliable's IQM, ``scipy.stats.trim_mean(x, 0.25)``: ``floor(n / 4)`` values are cut from each
    end of the sorted ``x``, so for ``n`` not a multiple of 4 slightly more than half is kept
    (3 of 5), and for ``n <= 3`` nothing is cut (the mean).

    Args:
        x: Values, shape ``(n,)``, ``n >= 1``, all finite.

    Raises:
        ValueError: If ``x`` is not a non-empty 1-D array or holds a non-finite value.
    """
    from scipy.stats import trim_mean

    a = np.asarray(x, dtype=np.float64)
    if a.ndim != 1 or a.size == 0:
        raise ValueError(f"x must be a non-empty 1-D array, got shape {a.shape}")
    if not np.isfinite(a).all():
        raise ValueError(f"x must be finite, got {int(np.sum(~np.isfinite(a)))} non-finite values")
    return float(trim_mean(a, 0.25))


def _iqm_rows(rows: NDArray[np.float64]) -> NDArray[np.float64]:
    """:func:`interquartile_mean` of each row of ``rows`` (shape ``(n, S)``), in one call."""
    from scipy.stats import trim_mean

    return np.asarray(trim_mean(rows, 0.25, axis=1), dtype=np.float64)


def _check_outcomes(outcomes: Sequence[Sequence[float]] | NDArray[Any]) -> NDArray[np.float64]:
    """``outcomes`` as a float (S, E) array, checked: S >= 1 seeds, E >= 1 episodes, finite."""
    x = np.asarray(outcomes, dtype=np.float64)
    if x.ndim != 2 or x.shape[0] < 1 or x.shape[1] < 1:
        raise ValueError(
            f"outcomes must be a 2-D (seeds, episodes) array with seeds >= 1 and episodes >= 1, "
            f"got shape {x.shape}"
        )
    if not np.isfinite(x).all():
        raise ValueError(
            f"outcomes must be finite, got {int(np.sum(~np.isfinite(x)))} non-finite values"
        )
    return x


def _check_n_boot(n_boot: int) -> None:
    lo, hi = _N_BOOT_RANGE
    if (
        isinstance(n_boot, bool)
        or not isinstance(n_boot, int | np.integer)
        or not lo <= n_boot <= hi
    ):
        raise ValueError(f"n_boot must be an integer in [{lo:_}, {hi:_}], got {n_boot!r}")


def _resampled_seed_means(
    x: NDArray[np.float64], n_boot: int, seed: int
) -> Iterator[NDArray[np.float64]]:
    """The per-seed means of ``n_boot`` two-level resamples of ``x`` (S, E), in chunks.

    Each replicate draws S seed indices and E episode indices with replacement, the episode
    indices shared by all drawn seeds (the episodes are paired across seeds), and yields the
    drawn seeds' means over the drawn episodes: one row of a chunk of shape ``(c, S)``. Per
    chunk, the seed indices ``(c, S)`` are drawn first, then the episode indices ``(c, E)``,
    from ``numpy.random.default_rng(seed)``; ``c`` depends only on S and E, so the same seed
    and shape give the same replicates. The mean over the drawn episodes is taken for every
    seed at once as ``counts @ x.T / E`` (``counts``: how often each episode was drawn), so no
    ``(c, S, E)`` block is ever formed.
    """
    s, e = x.shape
    rng = np.random.default_rng(seed)
    chunk = max(1, _CHUNK_CELLS // (s + e))
    xt = np.ascontiguousarray(x.T)
    for start in range(0, n_boot, chunk):
        c = min(chunk, n_boot - start)
        seeds = rng.integers(0, s, size=(c, s))
        episodes = rng.integers(0, e, size=(c, e))
        flat = (episodes + e * np.arange(c)[:, None]).ravel()
        counts = np.bincount(flat, minlength=c * e).reshape(c, e).astype(np.float64)
        means = counts @ xt / e  # (c, S): every seed's mean over this replicate's episodes
        yield np.take_along_axis(means, seeds, axis=1)


def _bootstrap_intervals(
    x: NDArray[np.float64],
    row_stats: Sequence[Callable[[NDArray[np.float64]], NDArray[np.float64]]],
    names: Sequence[str],
    n_boot: int,
    seed: int,
    level: float,
) -> list[tuple[float, float]]:
    """Percentile intervals of several statistics over the same two-level resamples.

    ``row_stats[i]`` maps a chunk of per-seed means ``(c, S)`` to its ``(c,)`` statistics.
    """
    reps = np.empty((len(row_stats), n_boot), dtype=np.float64)
    start = 0
    for rows in _resampled_seed_means(x, n_boot, seed):
        for i, f in enumerate(row_stats):
            reps[i, start : start + rows.shape[0]] = f(rows)
        start += rows.shape[0]
    out = []
    for i, name in enumerate(names):
        bad = ~np.isfinite(reps[i])
        if bad.any():
            raise ValueError(f"{name} returned {int(bad.sum())} non-finite values of {n_boot}")
        lo, hi = np.quantile(reps[i], [(1.0 - level) / 2.0, (1.0 + level) / 2.0])
        out.append((float(lo), float(hi)))
    return out


def stratified_bootstrap(
    outcomes: Sequence[Sequence[float]] | NDArray[Any],
    statistic: Callable[[NDArray[np.float64]], float],
    *,
    n_boot: int = 2000,
    seed: int = 0,
    level: float = 0.95,
) -> tuple[float, float]:
    """Percentile bootstrap interval of a statistic of the per-seed means, over seeds and episodes.

    Two-level resampling (rliable's stratified bootstrap, Gorsane et al.'s protocol): each of
    ``n_boot`` replicates draws S seeds with replacement and E episodes with replacement, one
    episode index shared by all drawn seeds since every seed met the same episodes (the same
    seeded people), and computes ``statistic`` on the drawn seeds' means over the drawn
    episodes, an ``(S,)`` array. The interval is the replicates' ``(1 - level) / 2`` and
    ``(1 + level) / 2`` quantiles. With S = 1 the seed level has nothing to resample and the
    interval comes from the episodes alone; with E = 1, from the seeds alone. Replicates are
    drawn in chunks (``numpy.random.default_rng(seed)``), so the memory stays bounded whatever
    ``n_boot``; the same seed and shape give the same interval.

    Args:
        outcomes: Per-episode scores, shape ``(S, E)``: S seeds (training runs) of one variant,
            each scored on the same E test episodes (1.0 found / 0.0 missed, or any finite
            score), ``outcomes[s, e]`` the score of seed ``s`` on episode ``e``.
        statistic: A statistic of the per-seed means, shape ``(S,)`` -> float (``np.mean``,
            ``np.min``, :func:`interquartile_mean`); one that takes ``axis`` (``np.mean``,
            ``np.min``) is applied to a whole chunk of replicates at once.
        n_boot: Replicates, in [100, 1_000_000].
        seed: The generator's seed.
        level: Coverage of the interval, in (0, 1).

    Returns:
        ``(lo, hi)``, ``lo <= hi``.

    Raises:
        ValueError: If ``outcomes`` is not a finite (S, E) array with S >= 1 and E >= 1,
            ``n_boot`` or ``level`` is out of range, or ``statistic`` returns a non-finite
            value.
    """
    x = _check_outcomes(outcomes)
    _check_n_boot(n_boot)
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must be in (0, 1), got {level!r}")

    def rows_stat(rows: NDArray[np.float64]) -> NDArray[np.float64]:
        return _resampled(rows, statistic)

    return _bootstrap_intervals(x, [rows_stat], ["statistic"], n_boot, seed, level)[0]


@dataclass(frozen=True)
class SeedSpread:
    """How a variant's score spreads over its training seeds (:func:`seed_spread`).

    The intervals are 95 % stratified bootstrap intervals (:func:`stratified_bootstrap`),
    all from the same replicates.
    """

    #: Seeds (training runs), S.
    seeds: int
    #: Test episodes per seed, E.
    episodes: int
    #: Each seed's mean score over its episodes, in seed order (length S).
    per_seed: tuple[float, ...]
    #: The mean over seeds of the per-seed means.
    mean: float
    mean_ci: tuple[float, float]
    #: The interquartile mean of the per-seed means (:func:`interquartile_mean`).
    iqm: float
    iqm_ci: tuple[float, float]
    #: The worst seed's mean (the minimum over seeds).
    worst: float
    worst_ci: tuple[float, float]
    #: The best seed's mean (the maximum over seeds).
    best: float

    @property
    def spread(self) -> float:
        """``best - worst``: the range of the per-seed means (0 for one seed)."""
        return self.best - self.worst


def seed_spread(
    outcomes: Sequence[Sequence[float]] | NDArray[Any], *, n_boot: int = 2000, seed: int = 0
) -> SeedSpread:
    """The mean, IQM, worst and best of the per-seed means, with 95 % bootstrap intervals.

    The point estimates are functions of the per-seed means ``outcomes.mean(axis=1)`` alone;
    the intervals of the mean, the IQM and the worst seed come from the same ``n_boot``
    two-level replicates (:func:`stratified_bootstrap`: seeds and, with one index shared
    across seeds, episodes, resampled with replacement), so ``mean_ci`` is
    ``stratified_bootstrap(outcomes, np.mean, n_boot=n_boot, seed=seed)``. With S = 1 the seed
    level has nothing to resample: the intervals then come from the episodes alone (and mean,
    IQM, worst and best coincide). The bootstrap of a minimum is biased upwards at the seed
    level (a replicate's worst seed is never below the sample's worst over the same
    episodes), so read ``worst_ci`` as indicative, for a handful of seeds especially.

    Args:
        outcomes: Per-episode scores, shape ``(S, E)``, as in :func:`stratified_bootstrap`.
        n_boot: Replicates, in [100, 1_000_000].
        seed: The generator's seed (the same seed gives the same intervals).

    Raises:
        ValueError: If ``outcomes`` is not a finite (S, E) array with S >= 1 and E >= 1, or
            ``n_boot`` is out of range.
    """
    x = _check_outcomes(outcomes)
    _check_n_boot(n_boot)
    per_seed = x.mean(axis=1)

    def mean_rows(rows: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(np.mean(rows, axis=1), dtype=np.float64)

    def min_rows(rows: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(np.min(rows, axis=1), dtype=np.float64)

    mean_ci, iqm_ci, worst_ci = _bootstrap_intervals(
        x, [mean_rows, _iqm_rows, min_rows], ["mean", "iqm", "worst"], n_boot, seed, 0.95
    )
    return SeedSpread(
        seeds=x.shape[0],
        episodes=x.shape[1],
        per_seed=tuple(float(v) for v in per_seed),
        mean=float(np.mean(per_seed)),
        mean_ci=mean_ci,
        iqm=interquartile_mean(per_seed),
        iqm_ci=iqm_ci,
        worst=float(np.min(per_seed)),
        worst_ci=worst_ci,
        best=float(np.max(per_seed)),
    )
