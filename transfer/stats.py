"""Small-sample statistics for evaluation: intervals, pairwise and paired tests, Holm correction.

    lo, hi = wilson_interval(19, 20)                       # success rate 95 % interval
    rng = np.random.default_rng(0)
    lo, hi = bootstrap_mean_interval(speeds_cm_s, rng)     # mean speed 95 % interval
    p = compare_rates(19, 20, 11, 20)                      # Fisher exact, two-sided
    p_adj = holm([p_success_ab, p_success_ac, p_success_bc])
    c = compare_paired(narrow_err_m, wide_err_m, rng)      # the same seeds: b lower in c.b_lower of c.n

Sizes follow the LittleDog protocol: 20 runs per board and method, success rates often
near 0 or 1. That rules out the normal approximations: the Wald interval p ± z·√(p(1−p)/n)
collapses to zero width at 0/20 and 20/20, and the chi-square test needs expected cell
counts of at least 5, which a 19/20 vs 20/20 table does not have. Hence Wilson intervals,
Fisher's exact test and a permutation test for means; all three are valid at n = 20.
Paired data (two models scored on the same seeds) get the sign test and the Wilcoxon
signed-rank test on the per-unit differences, not a two-sample test that ignores the pairing.

The computations are scipy's (`binomtest(...).proportion_ci(method="wilson")`,
`bootstrap`, `permutation_test`, `fisher_exact`, `wilcoxon`); this module fixes their
options, drops NaNs and handles the degenerate inputs. The bootstrap and permutation
draws are those of the hand-written versions this module had before (one
`rng.integers(0, n, (chunk, n))` per chunk of resamples; one shuffle per permutation), so
the same rng gives the same intervals and p-values, with two exceptions in
`compare_means`: when `n_perm` reaches the number of distinct splits of the pooled values,
or a sample holds one value, all splits are enumerated (an exact p-value, no rng drawn),
and ties with the observed statistic are detected with scipy's relative tolerance (100
ulp of it) instead of the former absolute 1e-9 · max |value|. scipy has no Holm correction
(`false_discovery_control` does Benjamini–Hochberg/Yekutieli only), so `holm` stays here.

NaNs (e.g. a time-to-fall of an episode that did not fall) are dropped before any mean,
interval or test; a statistic of no values is NaN, never an exception. Functions that
resample take an explicit `rng: np.random.Generator`: the same seed gives the same result.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import special, stats

_MAX_DRAWS = 4_000_000
"""Resampled entries per batch: n_boot × n (or n_perm × n) is processed in chunks below this."""


def _z(confidence: float) -> float:
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence!r} (e.g. 0.95)")
    return float(special.ndtri(0.5 + confidence / 2.0))


def _finite(values: Sequence[float] | np.ndarray) -> np.ndarray:
    x = np.asarray([np.nan if v is None else v for v in values], dtype=float).ravel()
    return x[np.isfinite(x)]


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion; (0, 1) when n = 0.

    centre = (p̂ + z²/2n) / (1 + z²/n), half-width = z/(1 + z²/n) · √(p̂(1−p̂)/n + z²/4n²),
    computed by `scipy.stats.binomtest(successes, n).proportion_ci(method="wilson")`.
    At 0/n the lower bound is exactly 0 and at n/n the upper bound exactly 1.

    Raises:
        ValueError: if n < 0 or successes is outside [0, n].
    """
    _z(confidence)
    if n < 0 or not 0 <= successes <= n:
        raise ValueError(f"need 0 <= successes <= n, got successes={successes!r}, n={n!r}")
    if n == 0:
        return 0.0, 1.0
    ci = stats.binomtest(int(successes), int(n)).proportion_ci(confidence_level=confidence, method="wilson")
    return float(ci.low), float(ci.high)


def bootstrap_mean_interval(
    values: Sequence[float] | np.ndarray,
    rng: np.random.Generator,
    confidence: float = 0.95,
    n_boot: int = 2000,
) -> tuple[float, float]:
    """Percentile-bootstrap interval of the mean of the finite values (`scipy.stats.bootstrap`).

    Returns (nan, nan) for no finite values and (v, v) for one (or all equal), drawing
    nothing from rng then. The percentile method under-covers a little at n = 20 (about
    93 % for a nominal 95 % on normal data); it is reported as a description of spread,
    while decisions rest on `compare_means`.
    """
    _z(confidence)
    x = _finite(values)
    if x.size == 0:
        return math.nan, math.nan
    if x.size == 1 or np.all(x == x[0]):
        return float(x[0]), float(x[0])
    res = stats.bootstrap((x,), np.mean, n_resamples=n_boot, batch=max(1, _MAX_DRAWS // x.size),
                          vectorized=True, confidence_level=confidence, method="percentile", rng=rng)
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def compare_rates(s1: int, n1: int, s2: int, n2: int) -> float:
    """Two-sided p-value of Fisher's exact test of s1/n1 against s2/n2; 1.0 if n1 or n2 is 0.

    Fisher's test conditions on the table margins and is exact at any n, so it stays
    valid for the 20 runs per board of the LittleDog protocol, where rates near 0 or 1
    leave expected cell counts below 5 and chi-square or z-tests give wrong p-values.
    It is conservative (p-values a little too large), which suits a claim of "better".
    """
    for s, n in ((s1, n1), (s2, n2)):
        if n < 0 or not 0 <= s <= n:
            raise ValueError(f"need 0 <= successes <= n, got successes={s!r}, n={n!r}")
    if n1 == 0 or n2 == 0:
        return 1.0
    _, p = stats.fisher_exact([[s1, n1 - s1], [s2, n2 - s2]], alternative="two-sided")
    return float(min(1.0, p))


def _abs_mean_difference(x: np.ndarray, y: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.abs(x.mean(axis=axis) - y.mean(axis=axis))


def compare_means(
    a: Sequence[float] | np.ndarray,
    b: Sequence[float] | np.ndarray,
    rng: np.random.Generator,
    n_perm: int = 10_000,
) -> float:
    """Two-sided permutation test of mean(a) = mean(b); NaN if either has no finite value.

    A permutation test rather than Welch's t: per-episode speeds are not normal at
    n = 20 (fallen episodes pile up near 0 cm/s, so the distribution is bimodal), and the
    permutation test needs only exchangeability under the null. The statistic is
    |mean(a) − mean(b)| (`scipy.stats.permutation_test`, one-sided on it);
    p = (1 + #{perm ≥ observed}) / (1 + n_perm), which is never 0 (Phipson & Smyth 2010),
    so its resolution is 1/(1 + n_perm). When n_perm reaches the number of distinct splits
    of the pooled values (C(n_a + n_b, n_a): 3432 at 7 + 7), scipy enumerates them all and
    p is exact, #{split ≥ observed} / #splits; a sample of one value is always enumerated
    (its n_a + n_b splits), since scipy needs two per sample.
    """
    x, y = _finite(a), _finite(b)
    if x.size == 0 or y.size == 0:
        return math.nan
    if min(x.size, y.size) == 1:  # scipy wants two per sample; the n + 1 splits are few, enumerate them
        pooled = np.concatenate([x, y])
        rest = (pooled.sum() - pooled) / (pooled.size - 1)
        null = np.abs(pooled - rest)
        observed = float(_abs_mean_difference(x, y))
        return float(np.mean(null >= observed - 100 * np.finfo(float).eps * observed))
    res = stats.permutation_test((x, y), _abs_mean_difference, n_resamples=n_perm, vectorized=True,
                                 batch=max(1, _MAX_DRAWS // (x.size + y.size)), alternative="greater", rng=rng)
    return float(res.pvalue)


@dataclass(frozen=True)
class PairedComparison:
    """a against b on the same n units (e.g. two models scored on the same seeds), lower is better.

    Pairs with a NaN on either side are dropped first. Intervals are `confidence`-level:
    percentile-bootstrap for the means, Wilson for the share.
    """

    n: int
    """Pairs compared."""
    mean_a: float
    mean_a_ci: tuple[float, float]
    mean_b: float
    mean_b_ci: tuple[float, float]
    mean_diff: float
    """mean(b − a): negative where b is lower on average."""
    mean_diff_ci: tuple[float, float]
    b_lower: int
    """Pairs with b < a (strictly)."""
    ties: int
    """Pairs with b == a."""
    b_lower_share: float
    """b_lower / n (ties count as not lower); NaN for n = 0."""
    b_lower_share_ci: tuple[float, float]
    sign_p: float
    """Two-sided exact sign test (binomial, p = 1/2) on the n − ties untied pairs; 1.0 if none."""
    wilcoxon_p: float
    """Two-sided Wilcoxon signed-rank test of b − a (zero differences dropped); 1.0 if all are zero."""


def compare_paired(
    a: Sequence[float] | np.ndarray,
    b: Sequence[float] | np.ndarray,
    rng: np.random.Generator,
    confidence: float = 0.95,
) -> PairedComparison:
    """Means, their intervals, the share of pairs where b is lower and two paired tests.

    The sign test asks only whether b < a more often than not, so one seed's large error
    cannot sway it; the Wilcoxon test also weighs the size of each difference by its rank.
    The rng draws the three bootstrap intervals, in the order a, b, b − a.

    Raises:
        ValueError: a and b differ in length.
    """
    x, y = np.asarray(a, dtype=float).ravel(), np.asarray(b, dtype=float).ravel()
    if x.shape != y.shape:
        raise ValueError(f"paired samples need equal lengths, got {x.size} and {y.size}")
    keep = np.isfinite(x) & np.isfinite(y)
    x, y = x[keep], y[keep]
    d = y - x
    n, lower, ties = int(x.size), int(np.count_nonzero(d < 0)), int(np.count_nonzero(d == 0))
    untied = n - ties
    sign_p = float(stats.binomtest(lower, untied).pvalue) if untied else 1.0
    wilcoxon_p = float(stats.wilcoxon(d[d != 0]).pvalue) if untied else 1.0
    nan = math.nan
    return PairedComparison(
        n=n, mean_a=float(x.mean()) if n else nan, mean_a_ci=bootstrap_mean_interval(x, rng, confidence),
        mean_b=float(y.mean()) if n else nan, mean_b_ci=bootstrap_mean_interval(y, rng, confidence),
        mean_diff=float(d.mean()) if n else nan, mean_diff_ci=bootstrap_mean_interval(d, rng, confidence),
        b_lower=lower, ties=ties, b_lower_share=lower / n if n else nan,
        b_lower_share_ci=wilson_interval(lower, n, confidence), sign_p=sign_p,
        wilcoxon_p=wilcoxon_p)


def holm(pvalues: Sequence[float] | np.ndarray) -> list[float]:
    """Holm–Bonferroni adjusted p-values, in the input order; NaNs stay NaN and do not count.

    With the m finite p-values sorted, p_(1) ≤ … ≤ p_(m):
    adj_(i) = max_{j ≤ i} min(1, (m − j + 1) · p_(j)). Rejecting adj < α controls the
    family-wise error rate at α under any dependence between the tests.
    """
    p = np.asarray([np.nan if v is None else v for v in pvalues], dtype=float)
    adjusted = np.full(p.shape, np.nan)
    idx = np.flatnonzero(np.isfinite(p))
    if idx.size == 0:
        return adjusted.tolist()
    order = idx[np.argsort(p[idx], kind="stable")]
    m = order.size
    scaled = np.minimum(1.0, (m - np.arange(m)) * p[order])
    adjusted[order] = np.maximum.accumulate(scaled)
    return adjusted.tolist()
