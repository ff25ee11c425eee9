"""One-step dynamics models that predict state deltas, and how to score them.

    model = LinearDeltaModel.fit(s, s_next)          # s, s_next: (M, d); Δs = Θᵀ [s, 1]
    pred = rollout(model, s0, horizon=500)           # s0 (B, d) -> (B, 501, d), open loop
    one = one_step_error(model, s, s_next)           # (d,) mean |ŝ_{t+1} − s_{t+1}|
    base = one_step_error(Persistence(), s, s_next)  # predict s_{t+1} = s_t
    curve = recursive_error(model, trajs, horizon=500, stride=25)  # (500, d), horizon 1..500

Any object with `predict(states (..., d)) -> next states (..., d)` is a `OneStepModel`;
every function here takes one, so a residual model (physics prior plus a learned delta)
scores with the same code as the linear fit. Everything is generic over the state
dimension d and carries no units of its own: errors come back in the state's units, per
dimension.

Why deltas: at a 2 ms step s_{t+1} ≈ s_t, so a model that regresses the next state
directly spends its fit reproducing the identity; regressing Δs = s_{t+1} − s_t puts the
whole fit on the dynamics. A least-squares fit of Δs is the same minimizer as a fit of
s_{t+1} with Θ + [I; 0] (the identity is linear), so for this linear family the two
coincide, but the delta form keeps the identity exact in floating point and is the form
residual models extend.

Errors: `one_step_error` starts every prediction from a true state; `recursive_error`
feeds predictions back (open loop), so errors compound with horizon. At horizon 1 the two
are the same number on the same start states.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Protocol

import numpy as np

log = logging.getLogger(__name__)


class OneStepModel(Protocol):
    """Contract: `predict(states)` maps states (..., d) to next states (..., d)."""

    def predict(self, states: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True)
class Persistence:
    """The baseline that predicts no change: s_{t+1} = s_t."""

    def predict(self, states: np.ndarray) -> np.ndarray:
        return np.array(states, dtype=float)


@dataclass(frozen=True)
class LinearDeltaModel:
    """Δs = Θᵀ [s, 1]: an affine one-step model of the state delta."""

    theta: np.ndarray
    """(d + 1, d): rows are the coefficients of s_1..s_d, the last row the constant."""

    @property
    def state_dim(self) -> int:
        return self.theta.shape[1]

    @classmethod
    def fit(cls, states: np.ndarray, next_states: np.ndarray, ridge: float = 0.0) -> LinearDeltaModel:
        """Least-squares Θ for Δs = s_next − s on M transitions, states and next_states (M, d).

        Args:
            ridge: optional Tikhonov weight on the non-constant rows (0: plain least squares).

        Raises:
            ValueError: shapes differ or are not (M, d), or M < d + 1 (underdetermined).
        """
        s, s_next = np.asarray(states, dtype=float), np.asarray(next_states, dtype=float)
        if s.ndim != 2 or s.shape != s_next.shape:
            raise ValueError(f"states {s.shape} and next_states {s_next.shape} must both be (M, d)")
        m, d = s.shape
        if m < d + 1:
            raise ValueError(f"{m} transitions cannot determine the {d + 1} x {d} Θ; need >= {d + 1}")
        features = _features(s)
        delta = s_next - s
        if ridge > 0:
            reg = np.sqrt(ridge) * np.eye(d + 1)[:d]
            features, delta = np.vstack([features, reg]), np.vstack([delta, np.zeros((d, d))])
        theta, _, rank, _ = np.linalg.lstsq(features, delta, rcond=None)
        if rank < d + 1:
            log.warning("rank-deficient fit (rank %d of %d): the states span too little", rank, d + 1)
        return cls(theta=theta)

    def delta(self, states: np.ndarray) -> np.ndarray:
        """Predicted Δs for states (..., d)."""
        return _features(np.asarray(states, dtype=float)) @ self.theta

    def predict(self, states: np.ndarray) -> np.ndarray:
        states = np.asarray(states, dtype=float)
        return states + self.delta(states)


def _features(s: np.ndarray) -> np.ndarray:
    return np.concatenate([s, np.ones(s.shape[:-1] + (1,))], axis=-1)


def rollout(model: OneStepModel, start: np.ndarray, horizon: int) -> np.ndarray:
    """Open-loop predictions from start (..., d): (..., horizon + 1, d), index 0 = start."""
    s = np.asarray(start, dtype=float)
    out = np.empty(s.shape[:-1] + (horizon + 1, s.shape[-1]))
    out[..., 0, :] = s
    for t in range(horizon):
        s = model.predict(s)
        out[..., t + 1, :] = s
    return out


def one_step_error(model: OneStepModel, states: np.ndarray, next_states: np.ndarray,
                   mask: np.ndarray | None = None) -> np.ndarray:
    """Mean |predict(s_t) − s_{t+1}| per state dimension, (d,); mask (M,) picks transitions.

    Returns NaNs where the mask selects no transition.
    """
    err = np.abs(model.predict(states) - np.asarray(next_states, dtype=float))
    if mask is not None:
        err = err[np.asarray(mask, dtype=bool)]
    return err.mean(axis=0) if len(err) else np.full(err.shape[-1], np.nan)


def recursive_error(model: OneStepModel, trajectories: np.ndarray, horizon: int,
                    stride: int = 1) -> np.ndarray:
    """Mean |open-loop prediction − truth| against horizon 1..horizon, (horizon, d).

    Open-loop rollouts start from every `stride`-th state of each trajectory (N, T+1, d)
    that has `horizon` true states after it, and the error at each horizon is averaged over
    all those starts. Row 0 is therefore the one-step error on the same start states.

    Raises:
        ValueError: the trajectories are shorter than horizon + 1 states.
    """
    trajs = np.asarray(trajectories, dtype=float)
    n, length, _ = trajs.shape
    if length < horizon + 1:
        raise ValueError(f"trajectories have {length} states; horizon {horizon} needs >= {horizon + 1}")
    starts = np.arange(0, length - horizon, stride)
    window = starts[:, None] + np.arange(1, horizon + 1)  # (S, horizon)
    pred = rollout(model, trajs[:, starts], horizon)[:, :, 1:]  # (N, S, horizon, d)
    return np.abs(pred - trajs[:, window]).mean(axis=(0, 1))


def rollout_error(model: OneStepModel, trajectory: np.ndarray) -> np.ndarray:
    """|open-loop prediction − truth| at each step after the start of one trajectory (T+1, d): (T, d)."""
    truth = np.asarray(trajectory, dtype=float)
    return np.abs(rollout(model, truth[0], len(truth) - 1)[1:] - truth[1:])
