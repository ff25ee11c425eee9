"""Shared by the sysid tests (no tests here): a two-link arm robot, and logs from a Sim.

The arm is fixed to the world (no free joint), hangs nowhere near the ground (its geoms
collide with nothing), and has PD servos with a control history, so a replay is cheap
and every actuator and joint Param of the issue, and a link mass, can be identified on
it in a second or two. LittleDog tests use `record_littledog`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from robots.graph import BodyGraph, load_robot
from transfer.excitation import ExcitationController, fixed_base
from transfer.parameter_set import ParameterSet
from transfer.recorder import record_in_memory
from transfer.rollouts import Episode
from transfer.sim import Sim

ARM_XML = """
<mujoco model="arm2">
  <compiler angle="radian" autolimits="true"/>
  <option integrator="implicitfast"/>
  <worldbody>
    <body name="base" pos="0 0 1.0">
      <geom name="base_geom" type="box" size="0.04 0.04 0.04" contype="0" conaffinity="0"/>
      <body name="upper">
        <joint name="shoulder" axis="0 1 0" range="-2 2"/>
        <inertial pos="0.1 0 0" mass="0.5" diaginertia="0.0005 0.002 0.002"/>
        <geom name="upper_geom" type="capsule" fromto="0 0 0 0.2 0 0" size="0.02" contype="0" conaffinity="0"/>
        <body name="fore" pos="0.2 0 0">
          <joint name="elbow" axis="0 1 0" range="-2.5 2.5"/>
          <inertial pos="0.1 0 0" mass="0.3" diaginertia="0.0003 0.001 0.001"/>
          <geom name="fore_geom" type="capsule" fromto="0 0 0 0.2 0 0" size="0.015" contype="0" conaffinity="0"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""

ARM_YAML = """
name: arm2
model: arm2.xml
floating_base: false
base_body: base
timestep_s: 0.002
control_decimation: 5
base_height_m: 1.0
nominal_pose: {shoulder: 0.3, elbow: 0.5}
actuators:
  - joints: ".*"
    kind: pd
    kp: 20.0
    kd: 0.5
    torque_limit_nm: 0.0
    armature: 0.002
    damping: 0.05
    max_delay_s: 0.04
"""

ARM_TRUTH = {
    "joint/.*/damping": 0.07,
    "joint/.*/armature": 0.0026,
    "actuator/.*/kp": 17.0,
    "body/fore/mass": 0.36,
    "actuator/.*/delay": 0.012,
}
"""Non-nominal values the arm's logs are recorded under (nominal: 0.05, 0.002, 20, 0.3, 0)."""


def write_arm(root: Path) -> Path:
    """The arm's robot folder under root (and its Hydra robot config); returns robot.yaml."""
    folder = root / "arm2"
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "arm2.xml").write_text(ARM_XML)
    (folder / "robot.yaml").write_text(ARM_YAML)
    configs = root / "configs" / "robot"
    configs.mkdir(parents=True, exist_ok=True)
    (configs / "arm2.yaml").write_text("name: arm2\n")
    return folder / "robot.yaml"


def sensor_noise(qpos: float = 0.0, qvel: float = 0.0) -> dict:
    """The recorder's sensor noise: std of the logged qpos [rad or m] and qvel [rad/s or m/s]."""
    return {"qpos_std": qpos, "qvel_std": qvel}


def record_arm(graph: BodyGraph, values: dict, duration_s: float, noise: dict, seed: int = 0,
               amplitude_rad: float = 0.4) -> Episode:
    """An excitation log of the arm under values, with sensor noise; truth for every address."""
    sim = Sim(graph, 1, nthread=1)
    sim.apply(ParameterSet.from_dict(values))
    exc = ExcitationController(graph, sim.model, amplitude_rad=amplitude_rad, seed=seed)
    return record_in_memory(sim, exc, duration_s, noise, np.random.default_rng(seed), truth=list(values))[0]


def record_littledog(values: dict, duration_s: float, noise: dict, seed: int = 0,
                     amplitude_rad: float = 0.1, hung: bool = False, every_physics_step: bool = False) -> Episode:
    """LittleDog standing (or hung from its trunk, as `controller.base=fixed`) under values."""
    graph = load_robot("littledog")
    if hung:
        graph = fixed_base(graph)
    sim = Sim(graph, 1, nthread=1)
    sim.apply(ParameterSet.from_dict(values))
    exc = ExcitationController(graph, sim.model, amplitude_rad=amplitude_rad, seed=seed,
                               base="fixed" if hung else "standing")
    return record_in_memory(sim, exc, duration_s, noise, np.random.default_rng(seed), truth=list(values),
                            every_physics_step=every_physics_step)[0]
