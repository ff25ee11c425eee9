"""A hopping controller for the 1D hopper: drift at constant speed, pump energy in stance.

    hop = HopController(graph, model, apex_height_m=0.5, drift_m_s=1.5)
    sim.step(hop(sim.time, sim.qpos, sim.qvel))

The x servo's set-point moves at the seed's drift speed (SEEDS.md: vx = 1.5 m/s). The
ground dissipates energy (b = 5 N·s/m), so in stance, while the body rises, the leg
pushes with F = k_E (E* − E) (clipped to the actuator's limit), where E = ½ż² + g z is
the specific energy and E* = g·apex its value at the desired apex: a classic
energy-regulating hopper (Raibert-style thrust), which keeps hopping on any terrain.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from robots.graph import BodyGraph


@dataclass
class HopController:
    """Energy-regulating thrust on the z slide; x set-point moving at drift_m_s."""

    graph: BodyGraph
    model: mujoco.MjModel
    apex_height_m: float = 0.5
    drift_m_s: float = 1.5
    energy_gain: float = 20.0  # thrust per unit specific-energy error [N·kg/J]
    stance_height_m: float = 0.0  # z below which the foot counts as in contact [m]

    def __post_init__(self) -> None:
        m = self.model
        self._x = m.joint("x").qposadr[0]
        self._z = m.joint("z").qposadr[0]
        self._vz = m.joint("z").dofadr[0]
        self._ax = m.actuator("x").id
        self._az = m.actuator("z").id
        self._limit = float(m.actuator("z").ctrlrange[1])
        self._g = float(-m.opt.gravity[2])
        self._x0 = float(m.key("nominal").qpos[self._x])

    def __call__(self, time_s: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        ctrl = np.zeros((len(qpos), self.model.nu))
        ctrl[:, self._ax] = self._x0 + self.drift_m_s * np.asarray(time_s)
        z, vz = qpos[:, self._z], qvel[:, self._vz]
        energy = 0.5 * vz**2 + self._g * z
        target = self._g * self.apex_height_m
        pushing = (z < self.stance_height_m) & (vz > 0)
        thrust = np.clip(self.energy_gain * (target - energy), 0.0, self._limit)
        ctrl[:, self._az] = np.where(pushing, thrust, 0.0)
        return ctrl
