"""Intervals and tests against closed forms, scipy and published values; seeds reproduce."""

import itertools
import math

import numpy as np
import pytest
from scipy import stats

from transfer.stats import (
    bootstrap_mean_interval,
    compare_means,
    compare_paired,
    compare_rates,
    holm,
    wilson_interval,
)


def _wilson_closed_form(s, n, z=1.959963984540054):
    p = s / n
    centre = (p + z**2 / (2 * n)) / (1 + z**2 / n)
    half = z / (1 + z**2 / n) * math.sqrt(p * (1 - p) / n + z**2 / (4 * n**2))
    return centre - half, centre + half


@pytest.mark.parametrize("s", [0, 1, 10, 13, 19, 20])
def test_wilson_matches_closed_form(s):
    assert wilson_interval(s, 20) == pytest.approx(_wilson_closed_form(s, 20), abs=1e-12)


def test_wilson_published_and_edge_values():
    assert wilson_interval(10, 20) == pytest.approx((0.2993, 0.7007), abs=5e-4)
    lo, hi = wilson_interval(0, 20)
    assert lo == 0.0 and hi == pytest.approx(0.1611, abs=5e-4)
    lo, hi = wilson_interval(20, 20)
    assert hi == 1.0 and lo == pytest.approx(0.8389, abs=5e-4)
    assert wilson_interval(0, 0) == (0.0, 1.0)
    lo90, hi90 = wilson_interval(10, 20, confidence=0.90)
    assert 0.2993 < lo90 < hi90 < 0.7007


@pytest.mark.parametrize("args", [(21, 20), (-1, 20), (0, -1)])
def test_wilson_rejects_impossible_counts(args):
    with pytest.raises(ValueError, match="0 <= successes <= n"):
        wilson_interval(*args)


def test_wilson_rejects_bad_confidence():
    with pytest.raises(ValueError, match="confidence must lie in"):
        wilson_interval(1, 2, confidence=95)


def test_bootstrap_contains_mean_and_shrinks_with_n():
    rng = np.random.default_rng(1)
    small, large = rng.normal(5.0, 2.0, 20), rng.normal(5.0, 2.0, 2000)
    lo_s, hi_s = bootstrap_mean_interval(small, np.random.default_rng(0))
    lo_l, hi_l = bootstrap_mean_interval(large, np.random.default_rng(0))
    assert lo_s < small.mean() < hi_s
    assert lo_l < large.mean() < hi_l
    assert hi_l - lo_l < (hi_s - lo_s) / 5
    # width near the normal-theory 2·1.96·s/√n
    assert hi_l - lo_l == pytest.approx(2 * 1.96 * large.std() / math.sqrt(large.size), rel=0.15)


def test_bootstrap_same_seed_same_interval_and_nans_dropped():
    x = [1.0, 2.0, np.nan, 4.0, 8.0, None]
    a = bootstrap_mean_interval(x, np.random.default_rng(7))
    b = bootstrap_mean_interval(x, np.random.default_rng(7))
    c = bootstrap_mean_interval([1.0, 2.0, 4.0, 8.0], np.random.default_rng(7))
    assert a == b == c
    assert all(math.isfinite(v) for v in a)


def test_bootstrap_degenerate_inputs():
    rng = np.random.default_rng(0)
    assert all(math.isnan(v) for v in bootstrap_mean_interval([np.nan], rng))
    assert bootstrap_mean_interval([3.0], rng) == (3.0, 3.0)
    assert bootstrap_mean_interval([2.0] * 20, rng) == (2.0, 2.0)


def test_fisher_matches_scipy_and_known_case():
    expected = stats.fisher_exact([[19, 1], [11, 9]])[1]
    assert compare_rates(19, 20, 11, 20) == pytest.approx(expected)
    # tea-tasting table [[3, 1], [1, 3]]: two-sided p = 34/70
    assert compare_rates(3, 4, 1, 4) == pytest.approx(34 / 70)
    assert compare_rates(10, 20, 10, 20) == pytest.approx(1.0)
    assert compare_rates(20, 20, 0, 20) < 1e-10
    assert compare_rates(0, 0, 5, 20) == 1.0


def test_permutation_test_detects_and_ignores():
    rng = np.random.default_rng(3)
    a, b = rng.normal(0.0, 1.0, 20), rng.normal(3.0, 1.0, 20)
    assert compare_means(a, b, np.random.default_rng(0)) < 0.001
    same = rng.normal(0.0, 1.0, 20)
    assert compare_means(same, same, np.random.default_rng(0)) == 1.0
    assert math.isnan(compare_means([np.nan], b, np.random.default_rng(0)))
    assert compare_means(a, b, np.random.default_rng(5)) == compare_means(a, b, np.random.default_rng(5))


def test_permutation_agrees_with_welch_on_normal_data():
    rng = np.random.default_rng(11)
    a, b = rng.normal(0.0, 1.0, 20), rng.normal(0.7, 1.0, 20)
    welch = stats.ttest_ind(a, b, equal_var=False).pvalue
    assert compare_means(a, b, np.random.default_rng(0)) == pytest.approx(welch, abs=0.02)


def test_holm_known_vector():
    # sorted 0.005, 0.01, 0.03, 0.04 → 4·0.005, 3·0.01, 2·0.03, max(0.06, 0.04)
    adjusted = holm([0.01, 0.04, 0.03, 0.005])
    assert adjusted == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert holm([0.5, 0.9]) == pytest.approx([1.0, 1.0])
    assert holm([]) == []
    with_nan = holm([0.01, np.nan, 0.02])
    assert math.isnan(with_nan[1]) and with_nan[0] == pytest.approx(0.02) and with_nan[2] == pytest.approx(0.02)


def _former_bootstrap(x, rng, confidence=0.95, n_boot=2000):
    """The hand-written percentile bootstrap this module had before it called scipy."""
    means = x[rng.integers(0, x.size, size=(n_boot, x.size))].mean(axis=1)
    return tuple(np.quantile(means, [(1 - confidence) / 2, (1 + confidence) / 2]))


def _former_permutation(x, y, rng, n_perm=10_000):
    """The hand-written two-sided permutation test of |mean difference| this module had before."""
    pooled = np.concatenate([x, y])
    perm = rng.permuted(np.broadcast_to(pooled, (n_perm, pooled.size)), axis=1)
    diff = np.abs(perm[:, : x.size].mean(axis=1) - perm[:, x.size:].mean(axis=1))
    tol = 1e-9 * max(1.0, float(np.abs(pooled).max()))
    return (1 + np.count_nonzero(diff >= abs(x.mean() - y.mean()) - tol)) / (1 + n_perm)


@pytest.mark.parametrize("n", [1, 7, 20, 50, 200])
def test_wilson_is_scipys_and_the_closed_form(n):
    for s in range(n + 1):
        ci = stats.binomtest(s, n).proportion_ci(method="wilson")
        assert wilson_interval(s, n) == pytest.approx((ci.low, ci.high), abs=1e-15)
        assert wilson_interval(s, n) == pytest.approx(_wilson_closed_form(s, n), abs=1e-12)


def test_bootstrap_is_scipys_with_the_former_draws():
    data = np.random.default_rng(2)
    for x in (data.normal(5.0, 2.0, 20), data.exponential(1.0, 7), np.round(data.normal(0, 3, 40))):
        new, old = np.random.default_rng(9), np.random.default_rng(9)
        assert bootstrap_mean_interval(x, new) == pytest.approx(_former_bootstrap(x, old), abs=1e-12)
        assert new.integers(1 << 30) == old.integers(1 << 30)  # the rng is left where it was before
        ref = stats.bootstrap((x,), np.mean, n_resamples=2000, method="percentile", rng=np.random.default_rng(9))
        assert bootstrap_mean_interval(x, np.random.default_rng(9)) == pytest.approx(
            (ref.confidence_interval.low, ref.confidence_interval.high), abs=1e-12)


def test_permutation_is_scipys_with_the_former_draws():
    data = np.random.default_rng(4)
    cases = [(data.normal(0, 1, 20), data.normal(0.5, 1, 20)), (data.normal(0, 1, 9), data.normal(0, 2, 17)),
             (10.0 * data.integers(0, 2, 20), 10.0 * data.integers(0, 2, 20))]  # returns: many exact ties
    for x, y in cases:
        new, old = np.random.default_rng(1), np.random.default_rng(1)
        assert compare_means(x, y, new) == _former_permutation(x, y, old)
        assert new.integers(1 << 30) == old.integers(1 << 30)
        ref = stats.permutation_test((x, y), lambda a, b, axis: np.abs(a.mean(axis) - b.mean(axis)),
                                     alternative="greater", n_resamples=10_000, rng=np.random.default_rng(1))
        assert compare_means(x, y, np.random.default_rng(1)) == ref.pvalue


@pytest.mark.parametrize("sizes", [(4, 3), (1, 5), (5, 1), (1, 1)])
def test_permutation_is_exact_when_the_splits_are_few(sizes):
    data = np.random.default_rng(sum(sizes))
    x, y = data.normal(0, 1, sizes[0]), data.normal(1, 1, sizes[1])
    pooled, observed = np.concatenate([x, y]), abs(x.mean() - y.mean())
    splits = [np.array(c) for c in itertools.combinations(range(pooled.size), x.size)]
    null = [abs(pooled[c].mean() - np.delete(pooled, c).mean()) for c in splits]
    exact = np.mean(np.array(null) >= observed * (1 - 1e-12))
    rng = np.random.default_rng(0)
    assert compare_means(x, y, rng) == pytest.approx(exact)
    assert rng.integers(1 << 30) == np.random.default_rng(0).integers(1 << 30)  # nothing drawn


def test_paired_comparison_matches_scipy():
    data = np.random.default_rng(6)
    a = data.normal(1.0, 0.2, 30)
    b = a + data.normal(-0.05, 0.1, 30)
    b[:3] = a[:3]  # three ties
    a[5] = np.nan  # dropped with its pair
    c = compare_paired(a, b, np.random.default_rng(0))
    keep = np.isfinite(a)
    x, y = a[keep], b[keep]
    d = y - x
    assert c.n == 29 and c.ties == 3 and c.b_lower == np.count_nonzero(d < 0)
    assert c.b_lower_share == c.b_lower / 29
    ci = stats.binomtest(c.b_lower, 29).proportion_ci(method="wilson")
    assert c.b_lower_share_ci == pytest.approx((ci.low, ci.high))
    assert c.sign_p == pytest.approx(stats.binomtest(c.b_lower, 26).pvalue)
    assert c.wilcoxon_p == pytest.approx(stats.wilcoxon(d[d != 0]).pvalue)
    assert c.mean_a == pytest.approx(x.mean()) and c.mean_diff == pytest.approx(d.mean())
    for mean, ci_ in ((c.mean_a, c.mean_a_ci), (c.mean_b, c.mean_b_ci), (c.mean_diff, c.mean_diff_ci)):
        assert ci_[0] < mean < ci_[1]
    assert c == compare_paired(a, b, np.random.default_rng(0))


def test_paired_comparison_degenerate_inputs():
    same = compare_paired([1.0, 2.0], [1.0, 2.0], np.random.default_rng(0))
    assert same.ties == 2 and same.b_lower == 0 and same.sign_p == 1.0 and same.wilcoxon_p == 1.0
    empty = compare_paired([np.nan], [1.0], np.random.default_rng(0))
    assert empty.n == 0 and math.isnan(empty.mean_a) and math.isnan(empty.b_lower_share)
    assert empty.b_lower_share_ci == (0.0, 1.0)
    with pytest.raises(ValueError, match="equal lengths, got 2 and 3"):
        compare_paired([1.0, 2.0], [1.0, 2.0, 3.0], np.random.default_rng(0))
