"""The statistics of a study (docs/study.md, "Statistics"): one-sided tests, effect sizes and
95 % bootstrap confidence intervals, pure functions over per-run values.

Every test returns an `Outcome`: the effect (a difference of means, a rate, Kendall's τ), its
bootstrap CI, the p-value (None for a rate, which is compared with a threshold fixed in the
protocol), and the number of runs. Bootstrap draws come from the seed given, so the same values
give the same interval.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats

__all__ = ["Outcome", "one_sample", "paired", "rate", "trend", "unpaired", "versus_control"]

ALTERNATIVES = ("greater", "less")


@dataclass(frozen=True)
class Outcome:
    effect: float | None
    ci_low: float | None
    ci_high: float | None
    p: float | None
    runs: int
    test: str


def _p(value: float) -> float:
    """scipy gives nan where every value ties: no evidence either way."""
    return 1.0 if value is None or math.isnan(value) else float(value)


def _ci(
    stat: Callable[[np.random.Generator], float], boot: int, seed: int
) -> tuple[float | None, float | None]:
    rng = np.random.default_rng(seed)
    draws = np.array([stat(rng) for _ in range(boot)])
    draws = draws[np.isfinite(draws)]
    if not len(draws):
        return None, None
    lo, hi = np.percentile(draws, [2.5, 97.5])
    return float(lo), float(hi)


def paired(
    a: Sequence[float], b: Sequence[float], alternative: str, boot: int = 2000, seed: int = 0
) -> Outcome:
    """Runs paired by seed: Wilcoxon signed-rank on a - b; effect = mean of a - b."""
    d = np.asarray(a, float) - np.asarray(b, float)
    if not len(d):
        return Outcome(None, None, None, None, 0, "Wilcoxon signed-rank, paired")
    p = 1.0 if not np.any(d) else _p(stats.wilcoxon(d, alternative=alternative).pvalue)
    lo, hi = _ci(lambda r: float(np.mean(r.choice(d, len(d)))), boot, seed)
    return Outcome(float(np.mean(d)), lo, hi, p, len(d), "Wilcoxon signed-rank, paired")


def unpaired(
    a: Sequence[float], b: Sequence[float], alternative: str, boot: int = 2000, seed: int = 0
) -> Outcome:
    """Independent runs: Mann-Whitney U; effect = mean(a) - mean(b)."""
    x, y = np.asarray(a, float), np.asarray(b, float)
    if not len(x) or not len(y):
        return Outcome(None, None, None, None, min(len(x), len(y)), "Mann-Whitney U")
    p = _p(stats.mannwhitneyu(x, y, alternative=alternative).pvalue)
    stat = lambda r: float(np.mean(r.choice(x, len(x))) - np.mean(r.choice(y, len(y))))  # noqa: E731
    lo, hi = _ci(stat, boot, seed)
    return Outcome(float(np.mean(x) - np.mean(y)), lo, hi, p, len(x) + len(y), "Mann-Whitney U")


def one_sample(
    a: Sequence[float], mu: float, alternative: str, boot: int = 2000, seed: int = 0
) -> Outcome:
    """Runs against a fixed value (chance): Wilcoxon signed-rank on a - mu; effect = mean - mu."""
    out = paired(a, [mu] * len(a), alternative, boot, seed)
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
    x, y = np.asarray(a, bool), np.asarray(control, bool)
    if not len(x) or not len(y):
        return Outcome(None, None, None, None, 0, "Fisher exact vs control")
    table = [[int(x.sum()), int(len(x) - x.sum())], [int(y.sum()), int(len(y) - y.sum())]]
    p = _p(stats.fisher_exact(table, alternative="greater").pvalue)
    stat = lambda r: float(np.mean(r.choice(x, len(x))) - np.mean(r.choice(y, len(y))))  # noqa: E731
    lo, hi = _ci(stat, boot, seed)
    return Outcome(
        float(x.mean() - y.mean()), lo, hi, p, len(x) + len(y), "Fisher exact vs control"
    )


def trend(
    xs: Sequence[float], ys: Sequence[float], alternative: str, boot: int = 2000, seed: int = 0
) -> Outcome:
    """A monotone trend of ys over xs: Kendall's τ (one-sided); effect = τ, CI over runs
    resampled with their x."""
    x, y = np.asarray(xs, float), np.asarray(ys, float)
    if len(x) < 3 or len(set(x)) < 2:
        return Outcome(None, None, None, None, len(x), "Kendall tau trend")
    res = stats.kendalltau(x, y, alternative=alternative)
    tau = float(res.statistic) if not math.isnan(res.statistic) else 0.0

    def stat(r: np.random.Generator) -> float:
        i = r.integers(0, len(x), len(x))
        return float(stats.kendalltau(x[i], y[i]).statistic)

    lo, hi = _ci(stat, boot, seed)
    return Outcome(tau, lo, hi, _p(res.pvalue), len(x), "Kendall tau trend")
