"""Signed-derivative policy search (Kolter & Ng; the LittleDog paper's adaptation of one maneuver).

    sd = SignedDerivative(sign=np.array([[1.0], [1.0], [-1.0], [-1.0]]), step_size=2e-3)
    theta = np.zeros((5, 1))                             # a policy linear in 5 features
    for trial in range(60):
        log = climb.run(sim, lambda phi: float(phi @ theta[:, 0]))   # one real trial
        theta = sd.update(theta, log.features, climb.cost_gradient(log.states), log.active)

When only the signs of the effect of a control on later states are known, replace the
Jacobians ∂s_t'/∂u_t by a sign matrix S (states × controls) and descend

    ∇̃_{u_t} J = Σ_{t' > t} Sᵀ ∇_s C(s_t'),        θ ← θ − (α / H) Σ_t φ(s_t) ∇̃_{u_t}ᵀ

for a policy u_t = θᵀ φ(s_t) linear in features φ, with H the number of steps the
policy acted. Every quantity comes from the trial's own states (its outcome): no model,
no simulator gradient, no finite differences. `horizon` limits t' to t < t' ≤ t +
horizon (None: to the end of the trial, as in the paper).

`search` runs trials until the first success and then `after_success` more, updating
after every trial (the paper keeps learning, too), and reports trials to the first
success and the success rate over the trials after it.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SignedDerivative:
    """The update rule (module docstring); sign is S, (n_states, n_controls)."""

    sign: np.ndarray
    step_size: float
    horizon: int | None = None

    def gradient(self, features: np.ndarray, cost_grad: np.ndarray, active: np.ndarray) -> np.ndarray:
        """(n_features, n_controls) (1/H) Σ_t φ_t ∇̃_{u_t}ᵀ over the active steps.

        Args:
            features: φ(s_t), (T, n_features).
            cost_grad: ∇_s C(s_t), (T, n_states).
            active: (T,) bool, the steps where the policy chose u_t.
        """
        per_step = np.asarray(cost_grad) @ np.asarray(self.sign, float)  # (T, n_u): Sᵀ ∇C(s_t')
        total = np.cumsum(per_step[::-1], axis=0)[::-1]  # Σ_{t' >= t}
        future = np.vstack([total[1:], np.zeros((1, per_step.shape[1]))])  # Σ_{t' > t}
        if self.horizon is not None:
            h = int(self.horizon)
            beyond = np.vstack([total[h + 1 :], np.zeros((min(h + 1, len(total)), per_step.shape[1]))])
            future = future - beyond
        act = np.asarray(active, bool)
        if not act.any():
            return np.zeros((features.shape[1], per_step.shape[1]))
        return np.asarray(features)[act].T @ future[act] / act.sum()

    def update(self, theta: np.ndarray, features: np.ndarray, cost_grad: np.ndarray, active: np.ndarray) -> np.ndarray:
        return theta - self.step_size * self.gradient(features, cost_grad, active)


@dataclass
class SearchLog:
    """Per trial: success, total cost over the active steps, θ used."""

    success: list[bool] = field(default_factory=list)
    cost: list[float] = field(default_factory=list)
    theta: list[np.ndarray] = field(default_factory=list)

    @property
    def first_success(self) -> int | None:
        """1-based number of the first successful trial, or None."""
        return next((i + 1 for i, s in enumerate(self.success) if s), None)

    def success_rate_after(self, n: int) -> float | None:
        """Success rate of the n trials after the first success (None without n of them)."""
        k = self.first_success
        if k is None or len(self.success) < k + n:
            return None
        return float(np.mean(self.success[k : k + n]))


RunTrial = Callable[[np.ndarray], tuple[bool, np.ndarray, np.ndarray, np.ndarray, float]]
"""θ -> (success, features (T, k), ∇_s C (T, n), active (T,), total cost): one trial."""


def search(run_trial: RunTrial, sd: SignedDerivative, theta0: np.ndarray, max_trials: int,
           after_success: int = 20) -> SearchLog:
    """Trials until the first success plus after_success more (or max_trials), updating after each."""
    theta = np.array(theta0, float)
    out = SearchLog()
    for i in range(max_trials):
        success, phi, grad, active, cost = run_trial(theta)
        out.success.append(bool(success))
        out.cost.append(float(cost))
        out.theta.append(theta.copy())
        log.info("trial %d: %s, cost %.4f, theta %s", i + 1, "success" if success else "failure", cost,
                 np.array2string(theta.ravel(), precision=4))
        theta = sd.update(theta, phi, grad, active)
        first = out.first_success
        if first is not None and len(out.success) >= first + after_success:
            break
    return out
