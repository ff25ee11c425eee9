"""Gaits from the body graph: synthetic 2-, 4- and 6-legged robots, legs found by their feet.

Each robot is written as a robot folder (MJCF + robot.yaml) with legs of different
offsets (lateral and fore-aft parts, a knee axis along -y on the left side), so the
leg reader, the closed-form IK and the phase pattern are tested off LittleDog's layout.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from robots.graph import load_robot
from robots.legs import LegError, Legs, body_length_m, leg_fk, leg_ik
from transfer.controllers.trot import TrotController, TrotGait

LAYOUTS = {
    2: [("L", 0.0, 0.1), ("R", 0.0, -0.1)],
    4: [("FL", 0.2, 0.1), ("FR", 0.2, -0.1), ("HL", -0.2, 0.1), ("HR", -0.2, -0.1)],
    6: [("L1", 0.3, 0.12), ("R1", 0.3, -0.12), ("L2", 0.0, 0.12), ("R2", 0.0, -0.12), ("L3", -0.3, 0.12),
        ("R3", -0.3, -0.12)],
}


def _leg(name: str, x: float, y: float, thigh: float, shin: float) -> str:
    side = 1 if y > 0 else -1
    knee_axis = "0 -1 0" if side > 0 else "0 1 0"  # either sign of an axis is a leg
    return f"""
      <body name="{name}_hip" pos="{x} {y} 0">
        <joint name="{name}_abd" axis="1 0 0" range="-0.8 0.8"/>
        <inertial pos="0 0 0" mass="0.1" diaginertia="1e-4 1e-4 1e-4"/>
        <body name="{name}_thigh" pos="0.01 {side * 0.03} 0">
          <joint name="{name}_flex" axis="0 1 0" range="-2 2"/>
          <inertial pos="0 0 {-thigh / 2}" mass="0.2" diaginertia="3e-4 3e-4 1e-4"/>
          <body name="{name}_shin" pos="0.005 {side * 0.01} {-thigh}">
            <joint name="{name}_knee" axis="{knee_axis}" range="-2.6 2.6"/>
            <inertial pos="0 0 {-shin / 2}" mass="0.1" diaginertia="2e-4 2e-4 1e-4"/>
            <geom name="{name}_foot" type="sphere" size="0.015" pos="0.01 {side * 0.005} {-shin}"/>
          </body>
        </body>
      </body>"""


def write_robot(root: Path, legs: int, thigh: float = 0.12, shin: float = 0.12) -> Path:
    """A robot folder of a legs-legged walker; returns its robot.yaml."""
    layout = LAYOUTS[legs]
    name = f"walker{legs}"
    folder = root / name
    folder.mkdir(parents=True)
    body = "".join(_leg(n, x, y, thigh, shin) for n, x, y in layout)
    (folder / "model.xml").write_text(f"""<mujoco model="{name}">
  <compiler angle="radian" autolimits="true"/>
  <worldbody>
    <body name="base" pos="0 0 0.3">
      <freejoint name="root"/>
      <geom name="base_geom" type="box" size="0.35 0.1 0.04" mass="2"/>{body}
    </body>
  </worldbody>
</mujoco>
""")
    pose = {}  # the left knees turn about -y: the same backward bend is a positive angle
    for n, _, y in layout:
        pose.update({f"{n}_abd": 0.0, f"{n}_flex": 0.6, f"{n}_knee": 1.2 if y > 0 else -1.2})
    feet = ", ".join(f"{n}_foot" for n, _, _ in layout)
    (folder / "robot.yaml").write_text(f"""name: {name}
model: model.xml
floating_base: true
base_body: base
timestep_s: 0.002
control_decimation: 5
base_height_m: 0.2
feet: [{feet}]
nominal_pose: {pose}
actuators:
  - joints: ".*"
    kind: pd
    kp: 20.0
    kd: 0.5
    torque_limit_nm: 5.0
""")
    return folder / "robot.yaml"


@pytest.fixture(params=[2, 4, 6], ids=lambda n: f"{n}legs")
def walker(request, tmp_path):
    graph = load_robot(write_robot(tmp_path, request.param))
    return request.param, graph, graph.compile()


def test_legs_are_read_from_the_feet_and_the_ik_is_exact_in_mujoco(walker):
    n, graph, model = walker
    legs = Legs.from_model(graph, model)
    assert legs.n == n and legs.names == tuple(graph.meta.feet)
    assert (legs.signs[legs.left > 0, 2] == -1).all() and (legs.signs[legs.left < 0, 2] == 1).all()
    assert legs.knee_sign.tolist() == [-1.0] * n  # every nominal knee bends backward
    assert body_length_m(model, "base") == pytest.approx(0.7)  # the base box, 2 × 0.35 m
    rng = np.random.default_rng(0)
    q0 = np.array([[graph.meta.nominal_angle(j) for j in names] for names in legs.joints])
    q = q0 + rng.uniform(-0.3, 0.3, (20, n, 3))
    targets = leg_fk(q, legs)
    np.testing.assert_allclose(leg_ik(targets, legs), q, atol=1e-9)
    data = mujoco.MjData(model)
    feet = [model.geom(f).id for f in legs.names]
    adr = [model.joint(j).qposadr[0] for names in legs.joints for j in names]
    for q_env, p in zip(q, targets, strict=True):
        data.qpos[:] = 0.0
        data.qpos[3] = 1.0
        data.qpos[adr] = q_env.ravel()
        mujoco.mj_kinematics(model, data)
        np.testing.assert_allclose(data.geom_xpos[feet] - data.xpos[1] - legs.hip_pos, p, atol=1e-9)


EXPECTED_PHASE = {2: [0.0, 0.5], 4: [0.0, 0.5, 0.5, 0.0], 6: [0.0, 0.5, 0.5, 0.0, 0.0, 0.5]}


def test_each_foot_lifts_in_its_phase(walker):
    """Set-points through MuJoCo's kinematics: a foot is up only in its half of the cycle."""
    n, graph, model = walker
    trot = TrotController(graph, model, TrotGait(ramp_s=0.0, level_gain=0.0, heading_gain=0.0))
    assert trot.legs.phase.tolist() == EXPECTED_PHASE[n]  # alternating, trot, tripod
    period = trot.gait.period_s
    times = np.linspace(0.0, period, 40, endpoint=False)
    qpos = np.repeat(model.key("nominal").qpos[None], len(times), axis=0)
    ctrl = trot(times, qpos, np.zeros((len(times), model.nv)))
    data = mujoco.MjData(model)
    feet = [model.geom(f).id for f in trot.legs.names]
    heights = []
    for u, q in zip(ctrl, qpos, strict=True):
        data.qpos[:] = q
        for i in range(model.nu):
            data.qpos[model.jnt_qposadr[model.actuator_trnid[i, 0]]] = u[i]
        mujoco.mj_kinematics(model, data)
        heights.append(data.geom_xpos[feet, 2].copy())
    lift = np.array(heights) - np.array(heights).min(axis=0)
    for k in range(n):
        swing = np.mod(times / period + trot.legs.phase[k], 1.0) >= trot.gait.duty
        assert lift[~swing, k].max() < 1e-9, f"leg {k} lifts in stance"
        assert lift[swing, k].max() == pytest.approx(trot.gait.step_height_m, rel=1e-6)


def test_gait_sizes_scale_with_the_leg(tmp_path):
    short = TrotController(*_compiled(write_robot(tmp_path / "a", 4, 0.075, 0.075)))
    long = TrotController(*_compiled(write_robot(tmp_path / "b", 4, 0.3, 0.3)))
    assert short.legs.leg_length_m == pytest.approx(0.15, abs=1e-3)
    assert short.gait.step_length_m == pytest.approx(0.025, rel=1e-2)  # LittleDog's sizes at its leg
    ratio = long.legs.leg_length_m / short.legs.leg_length_m
    assert long.gait.step_length_m / short.gait.step_length_m == pytest.approx(ratio)
    assert long.gait.step_height_m / short.gait.step_height_m == pytest.approx(ratio)
    assert long.gait.period_s / short.gait.period_s == pytest.approx(np.sqrt(ratio))


def _compiled(path: Path):
    graph = load_robot(path)
    return graph, graph.compile()


def test_littledog_gait_is_its_own():
    graph = load_robot("littledog")
    trot = TrotController(graph, graph.compile())
    assert (trot.gait.period_s, trot.gait.step_length_m, trot.gait.step_height_m) == (0.3, 0.025, 0.025)


def test_a_leg_the_gait_cannot_drive_is_one_line(tmp_path):
    path = write_robot(tmp_path, 4)
    xml = path.parent / "model.xml"
    xml.write_text(xml.read_text().replace('<joint name="FL_abd" axis="1 0 0"', '<joint name="FL_abd" axis="0 0 1"'))
    graph = load_robot(path)
    with pytest.raises(LegError, match=r"abduction joint 'FL_abd' turns about .* needs it about ±x") as err:
        TrotController(graph, graph.compile())
    assert "\n" not in str(err.value)
