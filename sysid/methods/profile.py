"""Profile-likelihood intervals: how far one Param can move, the others refitted, before the fit gets worse.

    prof = profile(replay, pdict, x, jac, r, cov, s2, inflate)
    prof.lower, prof.upper        # (p,) interval ends [scaled units]; -inf/+inf: never crossed
    prof.best_x, prof.best_cost   # the lowest point any profile reached

Why not only the Gauss-Newton (Wald) intervals: on contact-rich logs the cost is rough
at the intervals' scale (a contact made a physics step earlier or later: a jump of two
noise variances for 0.001 % of kp on LittleDog) and its valleys are curved, so the
curvature of J^T J from secants describes walls the Params never have to climb. On the
README's acceptance log, with the other Params refitted, the cost stayed within one
noise variance of the estimate's while kp moved 8 of its Gauss-Newton standard deviations
(which predict a rise of 64), and trunk mass found a point 3.6 lower 6 stds away.

The profile of Param i is traced from the estimate along the linearized profile
direction cov[:, i] / sqrt(cov[i, i]), at `STEPS` marginal standard deviations either
side; at each point the other Params take `GN_ITERS` Gauss-Newton chord steps (on the
estimate's Jacobian, Param i held), each kept where it lowers the cost. Every point of every
profile is rolled out in one batched call per iteration. An end of the interval is where
the profile leaves `LEVEL` (chi-square, 1 dof, 95 %) times `inflate[i]` over
the lowest cost found, linearly interpolated; `inflate` is the ratio of the
window-clustered to the Gauss-Newton variance (>= 1), the adjustment of a likelihood
ratio for residuals that are correlated within a window. A profile that never rises
that far leaves that end open (+-inf): the caller reports the prior bound there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.stats

STEPS = (2.0, 4.0, 8.0, 16.0)
"""Profile points, in marginal Gauss-Newton standard deviations from the estimate."""
GN_ITERS = 2
"""Gauss-Newton chord steps of the other Params at each profile point."""
LENGTHS = (1.0,)
"""Line search: the chord step at these fractions (adding 0.5 changed nothing on the
acceptance log and cost 11 s of the 5-minute budget)."""
LEVEL = float(scipy.stats.chi2.ppf(0.95, 1))
"""Rise of the cost (in noise variances) that ends a 95 % profile interval."""


@dataclass(frozen=True)
class Profile:
    """Interval ends of every Param and the lowest point the profiles found (scaled units)."""

    lower: np.ndarray
    upper: np.ndarray
    best_x: np.ndarray
    best_cost: float
    points: np.ndarray
    """(p, 2, len(STEPS)) cost - lowest cost at each profile point (noise variances)."""


def profile(replay, pdict, x: np.ndarray, jac: np.ndarray, r: np.ndarray, cov: np.ndarray, s2: float,
            inflate: np.ndarray) -> Profile:
    """The profiles of every free Param of pdict about x (module docstring).

    Args:
        replay: the `Replay` whose residual is fitted (states and projection as at the end).
        pdict: its ParameterDict with the free Params; left at x.
        x: (p,) estimate, scaled; jac: (N, p) Jacobian there; r: (N,) residual there.
        cov: (p, p) Gauss-Newton covariance of x; s2: the noise variance cost is measured in.
        inflate: (p,) factors >= 1 on the threshold (clustered / Gauss-Newton variance).
    """
    p = len(x)
    lo_b, hi_b = pdict.get_bounds()
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    steps = np.asarray(STEPS)
    # columns: Param i, side s (+, -), step k
    index = [(i, s, k) for i in range(p) for s in (1.0, -1.0) for k in range(len(steps))]
    fixed = np.array([i for i, _, _ in index])
    start = np.stack([x + s * steps[k] * cov[:, i] / max(sd[i], 1e-300) for i, s, k in index], axis=1)
    pts = np.clip(start, lo_b[:, None], hi_b[:, None])
    res = replay.residual(pdict, pts)
    cost = np.einsum("nk,nk->k", res, res) / s2
    solvers = [np.linalg.pinv(np.delete(jac, i, axis=1), rcond=1e-10) for i in range(p)]
    for _ in range(GN_ITERS):
        trials, owners = [], []
        for m, i in enumerate(fixed):
            d = np.insert(-(solvers[i] @ res[:, m]), i, 0.0)
            for frac in LENGTHS:
                trials.append(np.clip(pts[:, m] + frac * d, lo_b, hi_b))
                owners.append(m)
        t_res = replay.residual(pdict, np.stack(trials, axis=1))
        t_cost = np.einsum("nk,nk->k", t_res, t_res) / s2
        owners_ = np.asarray(owners)
        for m in range(len(index)):
            mine = np.flatnonzero(owners_ == m)
            b = mine[int(np.argmin(t_cost[mine]))]
            if t_cost[b] < cost[m]:
                pts[:, m], res[:, m], cost[m] = trials[b], t_res[:, b], t_cost[b]
    pdict.update_from_vector(x)
    c0 = float(r @ r) / s2
    best = int(np.argmin(cost))
    best_cost = min(c0, float(cost[best]))
    best_x = pts[:, best].copy() if cost[best] < c0 else x.copy()
    rise = (cost - best_cost).reshape(p, 2, len(steps))  # the order of `index`
    moved = pts.reshape(p, p, 2, len(steps))  # [Param value, profile i, side, step]
    lower, upper = np.full(p, -np.inf), np.full(p, np.inf)
    for i in range(p):
        level = LEVEL * max(float(inflate[i]), 1.0)
        upper[i], lower[i] = (
            _crossing(np.concatenate([[x[i]], moved[i, i, side]]), np.concatenate([[c0 - best_cost], rise[i, side]]), level)
            for side in range(2)
        )
    # the interval always holds the estimate it is reported with
    lower, upper = np.minimum(lower, np.minimum(x, best_x)), np.maximum(upper, np.maximum(x, best_x))
    return Profile(lower, upper, best_x, best_cost, rise)


def _crossing(values: np.ndarray, rises: np.ndarray, level: float) -> float:
    """Where a profile (values outward from the estimate, their rises) leaves level for good; +-inf if never.

    The outermost point still within level, interpolated towards the next: on a rough
    profile a point above level can be followed by one below it again.
    """
    within = np.flatnonzero(rises <= level)
    k = int(within[-1]) if len(within) else 0
    if k == len(values) - 1:
        return float(np.sign(values[-1] - values[0]) * np.inf) if values[-1] != values[0] else float(values[-1])
    lo, hi = rises[k], rises[k + 1]
    frac = float(np.clip((level - lo) / (hi - lo), 0.0, 1.0)) if hi > lo else 0.0
    return float(values[k] + frac * (values[k + 1] - values[k]))
