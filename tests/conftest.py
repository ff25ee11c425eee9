"""Shared fixtures: the shipped robots, and small inline robots written to tmp dirs.

`biped` is a floating-base 2-leg robot small enough to compile in milliseconds. It has
every actuator flavour Params distinguish: pd servos with a torque limit (knees), pd
servos without one (hips), and DC motors (`*_knee_x`). The `*_knee_x` joints exist to
check that regexes are full matches: `.*_knee` must not reach them.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from robots.graph import BodyGraph, load_robot

BIPED_XML = """
<mujoco model="biped">
  <compiler angle="radian" autolimits="true"/>
  <option integrator="implicitfast"/>
  <default>
    <default class="robot">
      <geom contype="0" conaffinity="1"/>
    </default>
  </default>
  <worldbody>
    <body name="pelvis" pos="0 0 0.3" childclass="robot">
      <inertial pos="0 0 0" mass="2.0" diaginertia="0.01 0.02 0.02"/>
      <geom name="pelvis_geom" type="box" size="0.1 0.08 0.03"/>
      <body name="L_thigh" pos="0 0.06 0">
        <inertial pos="0 0 -0.06" mass="0.3" diaginertia="4e-4 4e-4 1e-5"/>
        <joint name="L_hip" axis="0 1 0" range="-1 1"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.12" size="0.015"/>
        <body name="L_shin" pos="0 0 -0.12">
          <inertial pos="0 0 -0.06" mass="0.2" diaginertia="3e-4 3e-4 1e-5"/>
          <joint name="L_knee" axis="0 1 0" range="-2 0"/>
          <joint name="L_knee_x" axis="1 0 0" range="-0.3 0.3"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.12" size="0.012"/>
          <geom name="L_foot" type="sphere" pos="0 0 -0.12" size="0.02"/>
        </body>
      </body>
      <body name="R_thigh" pos="0 -0.06 0">
        <inertial pos="0 0 -0.06" mass="0.3" diaginertia="4e-4 4e-4 1e-5"/>
        <joint name="R_hip" axis="0 1 0" range="-1 1"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.12" size="0.015"/>
        <body name="R_shin" pos="0 0 -0.12">
          <inertial pos="0 0 -0.06" mass="0.2" diaginertia="3e-4 3e-4 1e-5"/>
          <joint name="R_knee" axis="0 1 0" range="-2 0"/>
          <joint name="R_knee_x" axis="1 0 0" range="-0.3 0.3"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.12" size="0.012"/>
          <geom name="R_foot" type="sphere" pos="0 0 -0.12" size="0.02"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""

# The first actuator entry whose regex fully matches a joint wins: `.*_knee` must not
# take the `*_knee_x` joints, which get the DC motors of the last entry.
BIPED_YAML = """
name: biped
model: biped.xml
floating_base: true
base_body: pelvis
timestep_s: 0.002
control_decimation: 4
base_height_m: 0.26
feet: [L_foot, R_foot]
nominal_pose: {".*_hip": 0.3, ".*_knee": -0.6}
actuators:
  - joints: ".*_knee"
    kind: pd
    kp: 20.0
    kd: 0.5
    torque_limit_nm: 3.0
    armature: 0.001
    damping: 0.02
  - joints: ".*_hip"
    kind: pd
    kp: 30.0
    kd: 0.6
    torque_limit_nm: 0.0        # unlimited
  - joints: ".*_knee_x"
    kind: dcmotor
    kp: 5.0
    kd: 0.1
    torque_limit_nm: 2.0        # stall torque K·Vmax/R
    velocity_limit_rad_s: 20.0
"""

def write_robot(root: Path, xml: str, yaml_text: str, model_name: str = "model.xml") -> Path:
    """A robot folder at root with model_name and robot.yaml; returns robot.yaml's path."""
    root.mkdir(parents=True, exist_ok=True)
    (root / model_name).write_text(xml)
    (root / "robot.yaml").write_text(yaml_text)
    return root / "robot.yaml"


@pytest.fixture(scope="session")
def biped_yaml(tmp_path_factory) -> Path:
    return write_robot(tmp_path_factory.mktemp("biped"), BIPED_XML, BIPED_YAML, "biped.xml")


@pytest.fixture(scope="session")
def biped(biped_yaml) -> BodyGraph:
    return load_robot(biped_yaml)


@pytest.fixture(scope="session")
def littledog() -> BodyGraph:
    return load_robot("littledog")


@pytest.fixture(scope="session")
def hopper() -> BodyGraph:
    return load_robot("hopper")


@pytest.fixture(params=["littledog", "hopper", "biped"])
def any_robot(request) -> BodyGraph:
    """Each shipped robot and the inline biped."""
    return request.getfixturevalue(request.param)


@pytest.fixture
def make_robot(tmp_path):
    """make_robot(folder, xml, yaml_text, model_name): a robot folder under tmp_path."""
    return lambda folder, *args: write_robot(tmp_path / folder, *args)


@pytest.fixture
def broken_robot(tmp_path) -> Path:
    """robot.yaml of a robot whose MJCF is malformed (mismatched closing tag)."""
    xml = '<mujoco><worldbody><body name="a"><geom size=".1"/></body></worldbdy></mujoco>\n'
    return write_robot(tmp_path / "broken", xml, "name: broken\nmodel: bad.xml\n", "bad.xml")


@pytest.fixture(autouse=True, scope="session")
def _absl_writes_to_the_real_stderr():
    """absl's handler keeps the stderr it was made with; when a Hydra app in-process clears
    the root handlers while a test's capsys holds sys.stderr, absl closes that stream,
    which is then pytest's capture file, failing every later test of the worker."""
    import sys

    try:
        from absl import logging as absl_logging
    except ImportError:
        yield
        return
    handler = absl_logging.get_absl_handler().python_handler
    stream, handler.stream = handler.stream, sys.__stderr__
    yield
    handler.stream = stream


@pytest.fixture(autouse=True)
def _restore_logging():
    """Hydra apps run in-process attach handlers to closed streams: take them off after."""
    import logging

    root = logging.getLogger()
    handlers, level = list(root.handlers), root.level
    yield
    for h in list(root.handlers):
        if h not in handlers:
            root.removeHandler(h)
    root.setLevel(level)
