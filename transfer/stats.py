"""Small-sample statistics for evaluation: intervals, pairwise tests, Holm correction.

    lo, hi = wilson_interval(19, 20)                       # success rate 95 % interval
    rng = np.random.default_rng(0)
    lo, hi = bootstrap_mean_interval(speeds_cm_s, rng)     # mean speed 95 % interval
    p = compare_rates(19, 20, 11, 20)                      # Fisher exact, two-sided
    p_adj = holm([p_success_ab, p_success_ac, p_success_bc])

Sizes follow the LittleDog protocol: 20 runs per board and method, success rates often
near 0 or 1. That rules out the normal approximations: the Wald interval p ± z·√(p(1−p)/n)
collapses to zero width at 0/20 and 20/20, and the chi-square test needs expected cell
counts of at least 5, which a 19/20 vs 20/20 table does not have. Hence Wilson intervals,
Fisher's exact test and a permutation test for means; all three are valid at n = 20.

NaNs (e.g. a time-to-fall of an episode that did not fall) are dropped before any mean,
interval or test; a statistic of no values is NaN, never an exception. Functions that
resample take an explicit `rng: np.random.Generator`: the same seed gives the same result.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy import special, stats


def _z(confidence: float) -> float:
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence!r} (e.g. 0.95)")
    return float(special.ndtri(0.5 + confidence / 2.0))


def _finite(values: Sequence[float] | np.ndarray) -> np.ndarray:
    x = np.asarray([np.nan if v is None else v for v in values], dtype=float).ravel()
    return x[np.isfinite(x)]


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion; (0, 1) when n = 0.

    centre = (p̂ + z²/2n) / (1 + z²/n), half-width = z/(1 + z²/n) · √(p̂(1−p̂)/n + z²/4n²).
    At 0/n the lower bound is exactly 0 and at n/n the upper bound exactly 1.

    Raises:
        ValueError: if n < 0 or successes is outside [0, n].
    """
    z = _z(confidence)
    if n < 0 or not 0 <= successes <= n:
        raise ValueError(f"need 0 <= successes <= n, got successes={successes!r}, n={n!r}")
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == n else min(1.0, centre + half)
    return low, high


def bootstrap_mean_interval(
    values: Sequence[float] | np.ndarray,
    rng: np.random.Generator,
    confidence: float = 0.95,
    n_boot: int = 2000,
) -> tuple[float, float]:
    """Percentile-bootstrap interval of the mean of the finite values.

    Returns (nan, nan) for no finite values and (v, v) for one. The percentile method
    under-covers a little at n = 20 (about 93 % for a nominal 95 % on normal data); it is reported as a
    description of spread, while decisions rest on `compare_means`.
    """
    alpha = 1.0 - confidence
    _z(confidence)
    x = _finite(values)
    if x.size == 0:
        return math.nan, math.nan
    if x.size == 1 or np.all(x == x[0]):
        return float(x[0]), float(x[0])
    # resample in chunks so that n_boot × n indices stay below ~4 M entries
    chunk = max(1, 4_000_000 // x.size)
    means = np.concatenate([
        x[rng.integers(0, x.size, size=(min(chunk, n_boot - start), x.size))].mean(axis=1)
        for start in range(0, n_boot, chunk)
    ])
    low, high = np.quantile(means, [alpha / 2, 1 - alpha / 2])
    return float(low), float(high)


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
    |mean(a) − mean(b)|; p = (1 + #{perm ≥ observed}) / (1 + n_perm), which is never 0
    (Phipson & Smyth 2010), so its resolution is 1/(1 + n_perm).
    """
    x, y = _finite(a), _finite(b)
    if x.size == 0 or y.size == 0:
        return math.nan
    pooled = np.concatenate([x, y])
    observed = abs(x.mean() - y.mean())
    # tolerance so that rounding in permuted sums does not decide ties
    tol = 1e-9 * max(1.0, float(np.abs(pooled).max()))
    count, chunk = 0, max(1, 4_000_000 // pooled.size)
    for start in range(0, n_perm, chunk):
        m = min(chunk, n_perm - start)
        perm = rng.permuted(np.broadcast_to(pooled, (m, pooled.size)), axis=1)
        diff = np.abs(perm[:, : x.size].mean(axis=1) - perm[:, x.size :].mean(axis=1))
        count += int(np.count_nonzero(diff >= observed - tol))
    return (1 + count) / (1 + n_perm)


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
