"""A trot as the policy's prior: the policy learns residuals on a trajectory generator.

    prior = TrotPrior.build(graph, model)           # LegError (one line) for legs the trot cannot drive
    ctrl = prior.ctrl(time_s, qpos, command) + action_scale * action
    obs_extra = prior.phase_obs(time_s)             # sin, cos of the gait phase

As in Lee et al. (2020, blind ANYmal over rough terrain) and PMTG (Iscen et al. 2018): a
periodic foot-trajectory generator (the trot of `transfer.controllers.trot`, with its
stride scaled by the commanded speed and its heading feedback off, since the command
sets the yaw rate) proposes set-points, and the policy adds joint offsets. The policy
sees the gait phase. The generator makes learning fast on two cores; the policy does
the balancing, speed tracking and terrain adaptation. `prior: none` trains from scratch.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from transfer.controllers.trot import TrotController, TrotGait


@dataclass(frozen=True)
class TrotPrior:
    trot: TrotController
    nominal_speed_m_s: float  # the speed the unscaled stride gives (measured: 0.65 of no-slip)

    @staticmethod
    def build(graph, model, gait: TrotGait | None = None) -> TrotPrior:
        """The trot of graph's legs (sizes scaled to them); LegError if it has none the trot can drive."""
        trot = TrotController(graph, model, dataclasses.replace(gait or TrotGait(), heading_gain=0.0, ramp_s=0.0))
        g = trot.gait
        assert g.step_length_m is not None and g.period_s is not None
        return TrotPrior(trot, 0.65 * g.step_length_m / (g.duty * g.period_s))

    def ctrl(self, time_s: np.ndarray, qpos: np.ndarray, command: np.ndarray) -> np.ndarray:
        scale = np.clip(command[:, 0] / self.nominal_speed_m_s, 0.0, 2.0)
        return self.trot(time_s, qpos, np.zeros(0), stride_scale=scale)

    def phase_obs(self, time_s: np.ndarray) -> np.ndarray:
        phase = 2 * np.pi * np.asarray(time_s) / self.trot.period_s
        return np.stack([np.sin(phase), np.cos(phase)], axis=1)
