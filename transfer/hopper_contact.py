"""A one-step hopper model that can represent contact, and open-loop windows that contain it.

    model = SwitchedDeltaModel.fit(s, s_next, h)            # s, s_next (M, 2) [m, m/s]; h (M,) [m]
    s1 = model.predict(s, h)                                  # (..., 2)
    pred = terrain_rollout(model, s0, heights)                # s0 (..., 2), heights (..., H) -> (..., H + 1, 2)
    starts = touchdown_windows(roll.contact, horizon=500, stride=25)   # (E, S) bool
    err = window_error(model, roll.states, heights, starts, horizon=500, stride=25)  # mean |z error| [m]

The linear model of `transfer.delta_models` sees [z, ż, 1] only: it cannot tell stance from
flight, so it fits one average of the two laws. This one adds the smallest piece of
information that makes contact representable, the terrain height h under the hopper
(what a height map or a foot sensor gives), and with it the clearance z − h:

    Δs = Θ_stanceᵀ φ   if z ≤ h,      Δs = Θ_flightᵀ φ   otherwise,      φ = [z, ż, h, 1]

Both Θ (4, 2) are least-squares fits on the transitions of their own piece, the pieces
decided by the same clearance rule in fitting and in rollout, so the model is a function
of (s, h) alone. The true hopper (`transfer.hopper_model`) is in this class only up to
its hybrid details: it compresses against h(x_c), the height where it touched down
(frozen while the hopper drifts on at vx), touches down only when descending, and lifts
off at h(x_c) + 1 mm. The model sees h(x) under the drifting hopper instead, so on a
slope its stance piece is off by k (h(x) − h(x_c)) / m and its switch fires early or late;
how far depends on the slopes met during stance, so the least-squares compromise depends
on the terrains the data came from. That is a domain-randomization question this model
can answer; the linear one cannot represent contact at all. (On flat grounds with a zero
liftoff margin the hopper is exactly in the class, and the fit recovers its constants.)

`TerrainModel` is the contract of every model here: `predict(states, heights)`;
`IgnoresTerrain` wraps any `delta_models.OneStepModel` into it, so the linear models and
the persistence baseline score on the same windows with the same code.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from transfer.delta_models import OneStepModel

log = logging.getLogger(__name__)
FEATURES = ("z", "z_dot", "h", "1")
"""Rows of each Θ of `SwitchedDeltaModel`."""


class TerrainModel(Protocol):
    """Contract: `predict(states (..., 2), heights (...)) -> next states (..., 2)`; heights [m]."""

    def predict(self, states: np.ndarray, heights: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True)
class IgnoresTerrain:
    """A model of the state alone, as a `TerrainModel` that ignores the heights."""

    model: OneStepModel

    def predict(self, states: np.ndarray, heights: np.ndarray) -> np.ndarray:
        return self.model.predict(states)


def in_contact(states: np.ndarray, heights: np.ndarray) -> np.ndarray:
    """The model's stance piece: z ≤ h, states (..., 2), heights (...) -> (...) bool."""
    return np.asarray(states)[..., 0] <= heights


def _features(states: np.ndarray, heights: np.ndarray) -> np.ndarray:
    s = np.asarray(states, dtype=float)
    return np.concatenate([s, np.asarray(heights, dtype=float)[..., None], np.ones(s.shape[:-1] + (1,))], axis=-1)


@dataclass(frozen=True)
class SwitchedDeltaModel:
    """Two affine delta models of φ = [z, ż, h, 1], switched by the clearance z − h."""

    flight: np.ndarray
    """(4, 2): Θ where z > h; rows in `FEATURES` order, columns Δz [m], Δż [m/s]."""
    stance: np.ndarray
    """(4, 2): Θ where z ≤ h."""

    @classmethod
    def fit(cls, states: np.ndarray, next_states: np.ndarray, heights: np.ndarray) -> SwitchedDeltaModel:
        """Least squares on each piece; states, next_states (M, 2), heights (M,).

        Raises:
            ValueError: shapes disagree, or a piece holds fewer than 4 transitions (its Θ is
                underdetermined: the data never touch the ground, or never leave it).
        """
        s, s_next, h = (np.asarray(a, dtype=float) for a in (states, next_states, heights))
        if s.ndim != 2 or s.shape[1] != 2 or s.shape != s_next.shape or h.shape != s.shape[:1]:
            raise ValueError(f"states {s.shape}, next_states {s_next.shape} must be (M, 2) and heights "
                             f"{h.shape} (M,)")
        stance = in_contact(s, h)
        thetas = {}
        for name, mask in (("flight", ~stance), ("stance", stance)):
            if mask.sum() < len(FEATURES):
                raise ValueError(f"{int(mask.sum())} {name} transitions (z {'>' if name == 'flight' else '<='} h) "
                                 f"cannot determine its {len(FEATURES)} x 2 Θ; the data need both modes")
            phi = _features(s[mask], h[mask])
            theta, _, rank, _ = np.linalg.lstsq(phi, s_next[mask] - s[mask], rcond=None)
            if rank < len(FEATURES):
                log.warning("rank-deficient %s fit (rank %d of %d)", name, rank, len(FEATURES))
            thetas[name] = theta
        return cls(**thetas)

    def predict(self, states: np.ndarray, heights: np.ndarray) -> np.ndarray:
        s = np.asarray(states, dtype=float)
        phi = _features(s, heights)
        delta = np.where(in_contact(s, heights)[..., None], phi @ self.stance, phi @ self.flight)
        return s + delta


def terrain_rollout(model: TerrainModel, start: np.ndarray, heights: np.ndarray) -> np.ndarray:
    """Open loop from start (..., 2) with heights (..., H) under the hopper at steps 0..H−1: (..., H + 1, 2)."""
    s = np.asarray(start, dtype=float)
    h = np.asarray(heights, dtype=float)
    out = np.empty(s.shape[:-1] + (h.shape[-1] + 1, 2))
    out[..., 0, :] = s
    for t in range(h.shape[-1]):
        s = model.predict(s, h[..., t])
        out[..., t + 1, :] = s
    return out


def touchdown_windows(contact: np.ndarray, horizon: int, stride: int) -> np.ndarray:
    """(E, S) bool: which of the starts 0, stride, .. (those with horizon transitions after them) see a touchdown.

    A touchdown is a stance transition t whose predecessor was flight (every trajectory of
    `hopper_model.simulate` starts in flight); window j holds transitions j .. j + horizon − 1.

    Raises:
        ValueError: the trajectories hold fewer than horizon transitions.
    """
    c = np.asarray(contact, dtype=bool)
    n, steps = c.shape
    if steps < horizon:
        raise ValueError(f"trajectories have {steps} transitions; horizon {horizon} needs >= {horizon}")
    touchdown = c & ~np.concatenate([np.zeros((n, 1), dtype=bool), c[:, :-1]], axis=1)
    count = np.concatenate([np.zeros((n, 1), dtype=int), np.cumsum(touchdown, axis=1)], axis=1)
    starts = np.arange(0, steps - horizon + 1, stride)
    return count[:, starts + horizon] > count[:, starts]


def window_error(model: TerrainModel, states: np.ndarray, heights: np.ndarray, chosen: np.ndarray,
                 horizon: int, stride: int) -> float:
    """Mean |z error| [m] of horizon-step open-loop rollouts from the chosen starts; NaN if none.

    Args:
        states: (E, T + 1, 2) true trajectories.
        heights: (E, T + 1) terrain height under the hopper at each state [m].
        chosen: (E, S) bool over the starts 0, stride, .. (from `touchdown_windows`).
    """
    traj, start = np.nonzero(chosen)
    if traj.size == 0:
        return float("nan")
    j = start * stride
    steps = j[:, None] + np.arange(horizon + 1)  # (W, horizon + 1)
    pred = terrain_rollout(model, states[traj, j], heights[traj[:, None], steps[:, :-1]])
    return float(np.abs(pred[:, 1:, 0] - states[traj[:, None], steps[:, 1:], 0]).mean())
