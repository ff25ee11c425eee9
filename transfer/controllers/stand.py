"""Hold the nominal pose: servo set-points fixed at robot.yaml's standing angles.

    stand = StandController(graph, model)
    s2r run robot=solo12 controller=stand duration_s=5
    s2r run robot=solo12 controller=stand 'set={actuator/.*/kp:0,actuator/.*/kd:0}'  # limp: falls

The baseline of any robot, imported ones included: it shows whether the model stands
under gravity, and with the gains set to zero whether it collapses sensibly.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from robots.graph import NOMINAL_KEY, BodyGraph


@dataclass
class StandController:
    """ctrl = the nominal keyframe's set-points (zero for torque motors), every step."""

    graph: BodyGraph
    model: mujoco.MjModel

    def __post_init__(self) -> None:
        self._ctrl = self.model.key(NOMINAL_KEY).ctrl.copy()

    def __call__(self, time_s: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        return np.broadcast_to(self._ctrl, (len(qpos), self.model.nu))
