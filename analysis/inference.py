"""The statistics of a study (docs/study.md, "Statistics"): one-sided tests, effect sizes,
Hodges–Lehmann estimates with the intervals their rank tests give, 95 % bootstrap intervals,
multiplicity corrections, pure functions over per-run values.

Every test returns an `Outcome`: the effect (a difference of means, a rate, Kendall's τ), its
bootstrap CI (`scipy.stats.bootstrap`, percentile, from the seed given), the p-value in the
claim's direction and `p_other` in the other, and for the rank tests the Hodges–Lehmann shift
with an interval got by inverting the same test: its lower end is the smallest shift the
one-sided test at α no longer rejects, so the interval excludes 0 on the claimed side exactly
when the test holds (and on the other side exactly when the other direction's test does). A
rate has no p-value: it is compared with a threshold fixed in the protocol.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats

__all__ = [
    "Outcome",
    "bh",
    "holm",
    "one_sample",
    "paired",
    "power",
    "rate",
    "trend",
    "unpaired",
    "versus_control",
]

ALTERNATIVES = ("greater", "less")
OTHER = {"greater": "less", "less": "greater"}


@dataclass(frozen=True)
class Outcome:
    effect: float | None
    ci_low: float | None
    ci_high: float | None
    p: float | None
    runs: int
    test: str
    p_other: float | None = None  # the same test in the other direction
    hl: float | None = None  # Hodges–Lehmann shift (rank tests)
    hl_low: float | None = None  # the shifts the one-sided tests at α do not reject
    hl_high: float | None = None


def _p(value: float) -> float:
    """scipy gives nan where every value ties: no evidence either way."""
    return 1.0 if value is None or math.isnan(value) else float(value)


def _ci(
    data: tuple[np.ndarray, ...],
    stat: Callable[..., np.ndarray],
    boot: int,
    seed: int,
    paired: bool = False,
) -> tuple[float | None, float | None]:
    """A 95 % percentile bootstrap interval of `stat` (vectorised over resamples)."""
    if any(len(d) < 2 for d in data) or all(np.ptp(d) == 0 for d in data):
        # one value, or none varies: every resample gives the same statistic
        if all(len(d) for d in data):
            v = float(stat(*[d[None, :] for d in data], axis=-1)[0])
            return v, v
        return None, None
    res = stats.bootstrap(
        data,
        stat,
        n_resamples=boot,
        method="percentile",
        paired=paired,
        vectorized=True,
        random_state=np.random.default_rng(seed),
    )
    lo, hi = float(res.confidence_interval.low), float(res.confidence_interval.high)
    return (lo, hi) if math.isfinite(lo) and math.isfinite(hi) else (None, None)


def _mean(x: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.mean(x, axis=axis)


def _mean_diff(x: np.ndarray, y: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.mean(x, axis=axis) - np.mean(y, axis=axis)


def _wilcoxon(d: np.ndarray, alternative: str) -> float:
    """Wilcoxon's signed-rank p: exact without ties or zeros (n <= 50), else the normal
    approximation with scipy's tie correction, as R's wilcox.test does (scipy's own 'auto'
    then runs a permutation test, seconds a call for 13 runs)."""
    if not np.any(d):
        return 1.0
    a = np.abs(d[d != 0])
    exact = len(a) <= 50 and len(a) == len(d) and len(np.unique(a)) == len(a)
    method = "exact" if exact else "approx"
    return _p(stats.wilcoxon(d, alternative=alternative, method=method).pvalue)


def _invert(
    shifts: np.ndarray, p_of: Callable[[float], float], alpha: float, side: str
) -> float | None:
    """The end of the interval on `side` ('low' or 'high'): with the sorted candidate shifts
    (Walsh averages or pairwise differences) the p-value is constant between neighbours, so
    test at their midpoints and return the neighbour where the test stops rejecting."""
    s = np.unique(shifts)
    if not len(s):
        return None
    mids = np.concatenate(([s[0] - 1.0], (s[:-1] + s[1:]) / 2, [s[-1] + 1.0]))
    # 'low': the one-sided 'greater' test of x - δ rejects for δ below the bound, not above:
    # find the first midpoint (going up) where p >= α; its left neighbour is the bound.
    if side == "low":
        lo, hi = 0, len(mids) - 1
        if p_of(mids[hi]) < alpha:
            return float(s[-1])
        while lo < hi:
            m = (lo + hi) // 2
            if p_of(mids[m]) >= alpha:
                hi = m
            else:
                lo = m + 1
        return float(s[lo - 1]) if lo > 0 else float("-inf")
    lo, hi = 0, len(mids) - 1
    if p_of(mids[lo]) < alpha:
        return float(s[0])
    while lo < hi:
        m = (lo + hi + 1) // 2
        if p_of(mids[m]) >= alpha:
            lo = m
        else:
            hi = m - 1
    return float(s[lo]) if lo < len(s) else float("inf")


def _finite(v: float | None) -> float | None:
    return v if v is not None and math.isfinite(v) else None


def paired(
    a: Sequence[float],
    b: Sequence[float],
    alternative: str,
    boot: int = 2000,
    seed: int = 0,
    alpha: float = 0.05,
) -> Outcome:
    """Runs paired by seed: Wilcoxon signed-rank on a - b; effect = mean of a - b; the
    Hodges–Lehmann shift is the median of the Walsh averages of a - b."""
    d = np.asarray(a, float) - np.asarray(b, float)
    test = "Wilcoxon signed-rank, paired"
    if not len(d):
        return Outcome(None, None, None, None, 0, test)
    p = _wilcoxon(d, alternative)
    p_other = _wilcoxon(d, OTHER[alternative])
    lo, hi = _ci((d,), _mean, boot, seed)
    i, j = np.triu_indices(len(d))
    walsh = (d[i] + d[j]) / 2
    low = _invert(walsh, lambda s: _wilcoxon(d - s, "greater"), alpha, "low")
    high = _invert(walsh, lambda s: _wilcoxon(d - s, "less"), alpha, "high")
    return Outcome(
        float(np.mean(d)),
        lo,
        hi,
        p,
        len(d),
        test,
        p_other,
        float(np.median(walsh)),
        _finite(low),
        _finite(high),
    )


def _mwu(x: np.ndarray, y: np.ndarray, alternative: str) -> float:
    return _p(stats.mannwhitneyu(x, y, alternative=alternative).pvalue)


def unpaired(
    a: Sequence[float],
    b: Sequence[float],
    alternative: str,
    boot: int = 2000,
    seed: int = 0,
    alpha: float = 0.05,
) -> Outcome:
    """Independent runs: Mann-Whitney U; effect = mean(a) - mean(b); the Hodges–Lehmann shift
    is the median of all differences a_i - b_j."""
    x, y = np.asarray(a, float), np.asarray(b, float)
    test = "Mann-Whitney U"
    if not len(x) or not len(y):
        return Outcome(None, None, None, None, min(len(x), len(y)), test)
    p, p_other = _mwu(x, y, alternative), _mwu(x, y, OTHER[alternative])
    lo, hi = _ci((x, y), _mean_diff, boot, seed)
    diffs = (x[:, None] - y[None, :]).ravel()
    low = _invert(diffs, lambda s: _mwu(x - s, y, "greater"), alpha, "low")
    high = _invert(diffs, lambda s: _mwu(x - s, y, "less"), alpha, "high")
    return Outcome(
        float(np.mean(x) - np.mean(y)),
        lo,
        hi,
        p,
        len(x) + len(y),
        test,
        p_other,
        float(np.median(diffs)),
        _finite(low),
        _finite(high),
    )


def one_sample(
    a: Sequence[float],
    mu: float,
    alternative: str,
    boot: int = 2000,
    seed: int = 0,
    alpha: float = 0.05,
) -> Outcome:
    """Runs against a fixed value (chance): Wilcoxon signed-rank on a - mu; effect = mean - mu."""
    out = paired(a, [mu] * len(a), alternative, boot, seed, alpha)
    return dataclasses.replace(out, test="Wilcoxon signed-rank vs a constant")


def rate(successes: Sequence[bool]) -> Outcome:
    """An existence claim: the share of runs in which it holds, with its exact (Clopper-Pearson)
    95 % interval; the protocol's threshold decides, so there is no p-value."""
    n, k = len(successes), int(sum(bool(s) for s in successes))
    if not n:
        return Outcome(None, None, None, None, 0, "rate")
    ci = stats.binomtest(k, n).proportion_ci(0.95, method="exact")
    return Outcome(k / n, float(ci.low), float(ci.high), None, n, "rate, Clopper-Pearson CI")


def versus_control(
    a: Sequence[bool], control: Sequence[bool], boot: int = 2000, seed: int = 0
) -> Outcome:
    """An existence claim against its negative control: one-sided Fisher exact test that it
    holds in more runs; effect = rate - control's rate."""
    x, y = np.asarray(a, float), np.asarray(control, float)
    if not len(x) or not len(y):
        return Outcome(None, None, None, None, 0, "Fisher exact vs control")
    table = [[int(x.sum()), int(len(x) - x.sum())], [int(y.sum()), int(len(y) - y.sum())]]
    p = _p(stats.fisher_exact(table, alternative="greater").pvalue)
    p_other = _p(stats.fisher_exact(table, alternative="less").pvalue)
    lo, hi = _ci((x, y), _mean_diff, boot, seed)
    return Outcome(
        float(x.mean() - y.mean()), lo, hi, p, len(x) + len(y), "Fisher exact vs control", p_other
    )


def _tau(x: np.ndarray, y: np.ndarray, axis: int = -1) -> np.ndarray:
    """Kendall's τ-b of each resample (rows of x and y), as scipy's `kendalltau` gives it, to
    the bit: its pair counts are integers, taken here over sign matrices for many resamples at
    once (one scipy call per resample was 2,000 calls per interval)."""
    x2, y2 = np.atleast_2d(x), np.atleast_2d(y)
    out = np.empty(len(x2))
    step = max(1, 2_000_000 // max(1, x2.shape[1] ** 2))  # resamples per block: a few MB
    for at in range(0, len(x2), step):
        sx = np.sign(x2[at : at + step, :, None] - x2[at : at + step, None, :]).astype(np.int8)
        sy = np.sign(y2[at : at + step, :, None] - y2[at : at + step, None, :]).astype(np.int8)
        # each unordered pair is counted twice (i, j) and (j, i): halve the exact sums
        con_minus_dis = np.einsum("rij,rij->r", sx, sy, dtype=np.int64) // 2
        untied_x = np.count_nonzero(sx, axis=(1, 2)) // 2  # scipy's tot - xtie
        untied_y = np.count_nonzero(sy, axis=(1, 2)) // 2
        with np.errstate(divide="ignore", invalid="ignore"):
            tau = con_minus_dis / np.sqrt(untied_x) / np.sqrt(untied_y)
        tau = np.where((untied_x == 0) | (untied_y == 0), np.nan, np.clip(tau, -1.0, 1.0))
        out[at : at + step] = tau
    return out


def trend(
    xs: Sequence[float],
    ys: Sequence[float],
    alternative: str,
    boot: int = 2000,
    seed: int = 0,
    alpha: float = 0.05,
) -> Outcome:
    """A monotone trend of ys over xs: Kendall's τ (one-sided); effect = τ, CI over runs
    resampled with their x."""
    x, y = np.asarray(xs, float), np.asarray(ys, float)
    if len(x) < 3 or len(set(x)) < 2:
        return Outcome(None, None, None, None, len(x), "Kendall tau trend")
    res = stats.kendalltau(x, y, alternative=alternative)
    other = stats.kendalltau(x, y, alternative=OTHER[alternative])
    tau = float(res.statistic) if not math.isnan(res.statistic) else 0.0
    lo, hi = _ci((x, y), _tau, boot, seed, paired=True)
    return Outcome(tau, lo, hi, _p(res.pvalue), len(x), "Kendall tau trend", _p(other.pvalue))


# --- a family of tests ------------------------------------------------------------------------


def holm(ps: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p-values (family-wise error at α)."""
    m = len(ps)
    order = sorted(range(m), key=lambda i: ps[i])
    out = [1.0] * m
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * ps[i]))
        out[i] = running
    return out


def bh(ps: Sequence[float]) -> list[float]:
    """Benjamini–Hochberg adjusted p-values (q-values: false discovery rate at q)."""
    m = len(ps)
    order = sorted(range(m), key=lambda i: ps[i], reverse=True)
    out = [1.0] * m
    running = 1.0
    for k, i in enumerate(order):
        rank = m - k
        running = min(running, m * ps[i] / rank)
        out[i] = min(1.0, running)
    return out


def power(
    test: Callable[[np.ndarray], float],
    pool: np.ndarray,
    n: int,
    alpha: float,
    sims: int = 400,
    seed: int = 0,
) -> float:
    """The share of `sims` simulated studies of n runs, drawn with replacement from `pool`
    (development runs' values, one per row: a difference, or an (a, b) pair), in which
    `test(sample) < alpha`: the power a confirmation of n runs has, if the development runs
    are what it will meet."""
    rng = np.random.default_rng(seed)
    hits = 0
    for _ in range(sims):
        sample = pool[rng.integers(0, len(pool), n)]
        hits += test(sample) < alpha
    return hits / sims
