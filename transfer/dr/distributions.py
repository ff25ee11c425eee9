"""The three distributions a DR term draws from, on a bounded interval [low, high].

    check("truncnormal", 0.8, 1.2, where="dr.kp")           # UserError on bad bounds
    x = draw("truncnormal", 0.8, 1.2, rng, (512, 4, 1))     # (512, 4, 1), all in [0.8, 1.2]
    cdf("truncnormal", 0.8, 1.2, np.array([1.0]))           # [0.5]
    edges = np.linspace(0.7, 1.3, 21)
    binned_tv(cdf("uniform", 0.8, 1.2, edges), target_values, edges)   # in [0, 1]

- `uniform`: flat on [low, high].
- `loguniform`: flat in log on [low, high]; both bounds must be > 0 (scale factors
  spanning decades, friction from 0.1 to 1).
- `truncnormal`: a normal with mean at the centre (low + high)/2 and standard deviation
  (high - low)/4, truncated to [low, high], i.e. at ±2σ. It keeps 95.4 % of the normal's
  mass, so it is close to the untruncated normal but never leaves the bounds.

low == high is a point mass. low and high broadcast against each other and the shape
drawn, so per-component bounds ((width,) arrays) work. Draws take the generator
explicitly; truncnormal rejects and redraws the 4.6 % outside ±2σ, so the same
generator state gives the same values.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from robots.errors import UserError, did_you_mean

DISTRIBUTIONS = ("uniform", "loguniform", "truncnormal")
TRUNC_SIGMAS = 2.0
"""truncnormal: std = (high - low) / (2 · TRUNC_SIGMAS), so the bounds sit at ±2σ."""

_erf = np.frompyfunc(math.erf, 1, 1)


def check(distribution: str, low: ArrayLike, high: ArrayLike, where: str) -> None:
    """UserError (one line, naming `where`) for an unknown distribution or bad bounds."""
    if distribution not in DISTRIBUTIONS:
        raise UserError(
            f"{where}: unknown distribution {distribution!r}{did_you_mean(distribution, DISTRIBUTIONS)}; "
            f"valid: {', '.join(DISTRIBUTIONS)}"
        )
    low, high = np.asarray(low, float), np.asarray(high, float)
    if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):
        raise UserError(f"{where}: bounds must be finite numbers, got low={_fmt(low)}, high={_fmt(high)}")
    if np.any(low > high):
        raise UserError(f"{where}: low={_fmt(low)} > high={_fmt(high)}; swap them")
    if distribution == "loguniform" and np.any(low <= 0):
        raise UserError(
            f"{where}: loguniform needs bounds > 0, got low={_fmt(low)}; use uniform, or positive bounds"
        )


def draw(distribution: str, low, high, rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """Samples of `shape` on [low, high] (low, high broadcast to shape)."""
    low = np.broadcast_to(np.asarray(low, float), shape)
    high = np.broadcast_to(np.asarray(high, float), shape)
    if distribution == "uniform":
        return low + rng.random(shape) * (high - low)
    if distribution == "loguniform":
        a, b = np.log(low), np.log(high)
        return np.exp(a + rng.random(shape) * (b - a))
    z = rng.standard_normal(shape)
    while True:
        bad = np.abs(z) > TRUNC_SIGMAS
        if not bad.any():
            break
        z[bad] = rng.standard_normal(int(bad.sum()))
    centre, sigma = (low + high) / 2, (high - low) / (2 * TRUNC_SIGMAS)
    return np.clip(centre + sigma * z, low, high)


def cdf(distribution: str, low, high, x) -> np.ndarray:
    """P(X <= x), elementwise, for X on [low, high]; low == high is a step at low."""
    x = np.asarray(x, float)
    low, high = np.broadcast_arrays(np.asarray(low, float), np.asarray(high, float), x)[:2]
    width = high - low
    point = width <= 0
    safe = np.where(point, 1.0, width)
    if distribution == "uniform":
        u = (x - low) / safe
    elif distribution == "loguniform":
        span = np.where(point, 1.0, np.log(high / low))
        u = np.log(np.maximum(x, 1e-300) / low) / span
    else:
        sigma = safe / (2 * TRUNC_SIGMAS)
        z = np.clip((x - (low + high) / 2) / sigma, -TRUNC_SIGMAS, TRUNC_SIGMAS)
        lo, hi = _phi(-TRUNC_SIGMAS), _phi(TRUNC_SIGMAS)
        u = (_phi(z) - lo) / (hi - lo)
    return np.where(point, (x >= low).astype(float), np.clip(u, 0.0, 1.0))


def binned_tv(cdf_at_edges: np.ndarray, samples: np.ndarray, edges: np.ndarray) -> float:
    """Total variation between a distribution and samples, on bins with these edges.

    Args:
        cdf_at_edges: (nbins + 1,) the distribution's CDF at `edges`.
        samples: (m,) draws of the other distribution (a target family's values).
        edges: (nbins + 1,) increasing bin edges; they should cover both supports, since
            mass outside them is dropped.

    Returns:
        0.5 · Σ_bins |p - q| in [0, 1]: 0 for the same binned distribution, 1 for
        disjoint ones. A single target value (m = 1) gives 1 - p(its bin).
    """
    p = np.diff(cdf_at_edges)
    counts, _ = np.histogram(np.asarray(samples, float), bins=edges)
    q = counts / max(len(samples), 1)
    return float(0.5 * np.abs(p - q).sum())


def _phi(z) -> np.ndarray:
    """Standard normal CDF."""
    return 0.5 * (1.0 + np.asarray(_erf(np.asarray(z, float) / math.sqrt(2.0)), dtype=float))


def _fmt(a: np.ndarray) -> str:
    return f"{float(a):g}" if a.ndim == 0 else "[" + ", ".join(f"{v:g}" for v in a.ravel()) + "]"
