"""Profile-likelihood intervals (sysid.methods.profile) where the Wald interval is too narrow.

A fake replay stands in for the window rollouts, with two unknowns (x, y):
r = [tanh((x - 1) / w) + noise, (y - x) / e + noise]: x's signal saturates, so the cost
rises fast near the estimate (what the Jacobian sees) but levels off further out, and y
follows x (the profile must refit it). The Wald interval of x is then about 1.7 times
narrower than the range where the profile stays within chi2(1) of its minimum.
"""

from __future__ import annotations

import numpy as np
import pytest

from sysid.methods import profile


class _Pdict:
    def __init__(self, x, lower, upper):
        self.x, self.lower, self.upper = np.array(x, float), np.array(lower, float), np.array(upper, float)

    def get_bounds(self):
        return self.lower, self.upper

    def update_from_vector(self, x):
        self.x = np.array(x, float)

    def as_vector(self):
        return self.x.copy()


class _Saturating:
    """residual(pdict, X) -> (N, k), as `Replay.residual`; it moves pdict as mujoco.sysid does."""

    def __init__(self, n=100, w=0.1, e=0.01, seed=0):
        rng = np.random.default_rng(seed)
        self.n, self.w, self.e = n, w, e
        self.amplitude = np.sqrt(1.2 * profile.LEVEL / n)  # x's cost levels off at 1.2 LEVEL noise variances
        noise = rng.normal(size=(2, n))
        self.noise = (noise - noise.mean(axis=1, keepdims=True)).ravel()  # zero-mean: the fit lands on x = y = 1

    def residual(self, pdict, X):
        X = np.asarray(X, float).reshape(2, -1)
        pdict.update_from_vector(X[:, -1])
        a = self.amplitude * np.tanh((X[0] - 1.0) / self.w)
        b = (X[1] - X[0]) / self.e
        return np.vstack([np.repeat(a[None], self.n, 0), np.repeat(b[None], self.n, 0)]) + self.noise[:, None]

    def jacobian(self, x, h=1e-6):
        pd = _Pdict(x, [-10, -10], [10, 10])
        return np.stack([(self.residual(pd, x + h * np.eye(2)[i])[:, 0] - self.residual(pd, x - h * np.eye(2)[i])[:, 0])
                         / (2 * h) for i in range(2)], 1)


def _costs(model, X):
    r = model.residual(_Pdict(X[:, 0], [-10, -10], [10, 10]), X)
    return np.einsum("nk,nk->k", r, r)


def _profile_at(model, x):
    """(pdict, Gauss-Newton covariance, noise variance, Profile) of the fake at x."""
    pd = _Pdict(x, [-10, -10], [10, 10])
    r = model.residual(pd, x[:, None])[:, 0]
    jac = model.jacobian(x)
    s2 = float(r @ r) / (len(r) - 2)
    cov = s2 * np.linalg.inv(jac.T @ jac)
    return pd, cov, s2, profile.profile(model, pd, x, jac, r, cov, s2, np.ones(2))


def test_profile_interval_reaches_where_the_saturating_cost_levels_off():
    model = _Saturating()
    g0, g1 = np.meshgrid(np.linspace(0.8, 1.2, 401), np.linspace(0.8, 1.2, 401))  # step 0.001
    grid = np.stack([g0.ravel(), g1.ravel()])
    x = grid[:, int(np.argmin(_costs(model, grid)))]  # the least-squares point (what a fit returns)
    pd, cov, s2, prof = _profile_at(model, x)
    # the exact profile of x: y refitted (y = x minimizes its rows up to the noise), on a fine grid
    xs = np.linspace(x[0] - 0.5, x[0] + 0.5, 2001)
    rows = np.stack([xs, xs - model.e * np.mean(model.noise[model.n:])])
    exact = _costs(model, rows) / s2
    inside = xs[exact - exact.min() <= profile.LEVEL]
    wald = 1.96 * np.sqrt(cov[0, 0])
    assert inside.max() - inside.min() > 1.5 * 2 * wald  # the Wald interval is too narrow here
    # the profile finds the exact interval's ends to within one of its steps
    step = 2.0 * np.sqrt(cov[0, 0])
    assert inside.min() - step <= prof.lower[0] <= inside.min() + step
    assert inside.max() - step <= prof.upper[0] <= inside.max() + step
    np.testing.assert_array_equal(pd.as_vector(), x)  # pdict is left at the estimate


def test_a_param_the_cost_never_pins_has_an_open_profile_interval():
    model = _Saturating()
    model.amplitude /= 2.0  # now the cost of x levels off below LEVEL: no end on either side
    x = np.array([1.0, 1.0])
    _, _, _, prof = _profile_at(model, x)
    assert prof.lower[0] == -np.inf and prof.upper[0] == np.inf


@pytest.mark.parametrize("rises, expected", [
    ([0.0, 1.0, 2.0, 9.0, 20.0], 2 + (3.84 - 2.0) / 7.0),   # crosses between the 3rd and 4th point
    ([0.0, 5.0, 1.0, 9.0, 20.0], 2 + (3.84 - 1.0) / 8.0),   # a rough dip below the level counts
    ([0.0, 1.0, 1.0, 1.0, 1.0], np.inf),                      # never rises: open
])
def test_crossing_is_where_the_profile_leaves_the_level_for_good(rises, expected):
    values = np.arange(5.0)
    assert profile._crossing(values, np.asarray(rises), 3.84) == pytest.approx(expected)
