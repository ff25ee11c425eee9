"""MuJoCo and Pinocchio agree on M(q) and the bias forces; wrong conventions are caught."""

import dataclasses
import pathlib
import re

import mujoco
import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")

from robots.dynamics_check import check_dynamics, check_limits, compare_dynamics, random_state  # noqa: E402
from robots.pinocchio_bridge import PinocchioRobot, to_pinocchio  # noqa: E402

# A floating base with a 2-link leg (armature, ref, an off-centre tilted hinge, a slide
# in the same body as a hinge) and a ball-jointed arm, standing over a floor.
FLOATING_LEG = """
<mujoco>
  <worldbody>
    <geom name="floor" type="plane" size="5 5 .1"/>
    <body name="base" pos="0 0 .5">
      <freejoint name="root"/>
      <geom type="box" size=".2 .1 .05" mass="3"/>
      <body name="thigh" pos=".1 0 0" euler="20 10 5">
        <joint name="hip" axis="0 1 1" pos="0 0 .03" armature=".01" range="-60 60" ref="15"/>
        <geom type="capsule" fromto="0 0 0 .02 0 -.2" size=".02"/>
        <body name="shank" pos="0 0 -.2">
          <joint name="knee" axis="0 1 0" armature=".02" range="-120 0"/>
          <joint name="foot_slide" type="slide" axis="0 0 1" range="-.02 .02" ref=".01"/>
          <geom type="capsule" fromto="0 0 0 0 .01 -.2" size=".015"/>
        </body>
      </body>
      <body name="arm" pos="-.1 0 .05">
        <joint name="shoulder" type="ball" armature=".005"/>
        <geom type="box" size=".1 .02 .02" pos=".1 0 0"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="hip" joint="hip" ctrlrange="-1 1" forcerange="-20 20"/>
    <motor name="knee" joint="knee" ctrlrange="-1 1" forcerange="-20 20"/>
  </actuator>
</mujoco>
"""

# A fixed-base arm: a heavy base welded to the world, hinge, slide, unnamed hinge.
FIXED_ARM = """
<mujoco>
  <option gravity="0 0 -9.81"/>
  <worldbody>
    <body name="pedestal">
      <geom type="cylinder" size=".1 .05" mass="5"/>
      <body name="link1" pos="0 0 .1">
        <joint name="yaw" axis="0 0 1" range="-3 3" armature=".1"/>
        <geom type="capsule" fromto="0 0 0 .3 0 0" size=".03"/>
        <body name="link2" pos=".3 0 0">
          <joint name="extend" type="slide" axis="1 0 0" range="0 .2" armature=".5"/>
          <geom type="box" size=".1 .02 .02" pos=".1 0 0"/>
          <body name="link3" pos=".2 0 0" quat="1 0 1 0">
            <joint axis="0 1 0"/>
            <geom type="sphere" size=".04" pos="0 0 .1"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def _urdf_tree() -> str:
    """Two 2-joint legs declared out of alphabetical order. MuJoCo keeps the declaration
    order (z_hip, z_knee, a_hip, a_knee); Pinocchio's URDF parser visits a_* first."""

    def link(name: str) -> str:
        return (
            f'<link name="{name}"><inertial><origin xyz="0.05 0.01 -0.02" rpy="0.1 0 0"/>'
            '<mass value="0.7"/><inertia ixx="0.01" ixy="0.001" ixz="0" iyy="0.02" iyz="0" '
            'izz="0.015"/></inertial></link>'
        )

    def joint(name: str, parent: str, child: str, xyz: str) -> str:
        return (
            f'<joint name="{name}" type="revolute"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{xyz}" rpy="0.2 0 0.1"/><axis xyz="0 1 0"/>'
            '<limit lower="-1.5" upper="1.5" effort="10" velocity="10"/></joint>'
        )

    links = "".join(link(n) for n in ("base", "z_thigh", "z_shank", "a_thigh", "a_shank"))
    joints = (
        joint("z_hip", "base", "z_thigh", "0 0.1 0")
        + joint("z_knee", "z_thigh", "z_shank", "0 0 -0.2")
        + joint("a_hip", "base", "a_thigh", "0 -0.1 0")
        + joint("a_knee", "a_thigh", "a_shank", "0 0 -0.2")
    )
    return f'<robot name="tree">{links}{joints}</robot>'


def _floating_urdf() -> tuple[mujoco.MjModel, PinocchioRobot]:
    urdf = _urdf_tree()
    spec = mujoco.MjSpec.from_string(urdf)
    spec.body("base").add_freejoint(name="root_joint")  # Pinocchio's name for its free flyer
    model = spec.compile()
    return model, PinocchioRobot.from_models(model, pin.buildModelFromXML(urdf, pin.JointModelFreeFlyer()))


@pytest.mark.parametrize("xml", [FLOATING_LEG, FIXED_ARM], ids=["floating_leg", "fixed_arm"])
def test_engines_agree(xml):
    report = check_dynamics(mujoco.MjSpec.from_string(xml), nstates=20, rng=np.random.default_rng(0))
    assert report.ok(tol=1e-9), report.summary_lines()
    assert report.mass_matrix_rel_error < 1e-9 and report.bias_rel_error < 1e-9
    assert all(line.startswith("ok") for line in report.summary_lines())


def test_fixed_base_counts_the_welded_pedestal():
    report = check_dynamics(mujoco.MjSpec.from_string(FIXED_ARM), nstates=1, rng=np.random.default_rng(0))
    assert report.total_mass_mujoco > 5.0
    assert report.mass_rel_error < 1e-12


def test_to_pinocchio_leaves_spec_alone_and_keeps_armature():
    spec = mujoco.MjSpec.from_string(FLOATING_LEG)
    before = spec.to_xml()
    robot = to_pinocchio(spec)
    assert spec.to_xml() == before
    assert robot.floating
    model = spec.compile()
    np.testing.assert_array_equal(robot.model.armature, model.dof_armature[robot.v_index])
    assert not to_pinocchio(mujoco.MjSpec.from_string(FIXED_ARM)).floating
    assert to_pinocchio(mujoco.MjSpec.from_string(FIXED_ARM)).model.existJointName("mj_joint2")


def test_hinge_coordinates_and_limits_match_despite_ref():
    spec = mujoco.MjSpec.from_string(FLOATING_LEG)
    model, robot = spec.compile(), to_pinocchio(spec)
    hip = robot.model.getJointId("hip")
    q_idx = robot.model.joints[hip].idx_q
    assert robot.q_index[q_idx] == model.joint("hip").qposadr[0]
    np.testing.assert_allclose(
        [robot.model.lowerPositionLimit[q_idx], robot.model.upperPositionLimit[q_idx]],
        model.joint("hip").range,
    )


def test_reordered_joints_from_pinocchio_urdf_parser_agree():
    model, robot = _floating_urdf()
    assert [model.joint(j).name for j in range(model.njnt)][1:] == ["z_hip", "z_knee", "a_hip", "a_knee"]
    assert list(robot.model.names)[2:] == ["a_hip", "a_knee", "z_hip", "z_knee"]
    assert not np.array_equal(robot.v_index, np.arange(model.nv))
    report = compare_dynamics(model, robot, nstates=20, rng=np.random.default_rng(1))
    assert report.ok(tol=1e-9), report.summary_lines()


def test_inverse_dynamics_round_trip():
    spec = mujoco.MjSpec.from_string(FLOATING_LEG)
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONSTRAINT  # no floor, no limits
    model, robot = spec.compile(), to_pinocchio(spec)
    data, rng = mujoco.MjData(model), np.random.default_rng(2)
    for _ in range(5):
        data.qpos[:], data.qvel[:] = random_state(model, rng)
        data.qacc[:] = rng.standard_normal(model.nv)
        mujoco.mj_inverse(model, data)
        q, v = robot.q_from_mujoco(data.qpos), robot.v_from_mujoco(data.qpos, data.qvel)
        a = robot.a_from_mujoco(data.qpos, data.qvel, data.qacc)
        tau = pin.rnea(robot.model, robot.model.createData(), q, v, a)
        np.testing.assert_allclose(robot.tau_to_mujoco(data.qpos, tau), data.qfrc_inverse, atol=1e-10)


def test_skipping_the_velocity_transform_is_caught():
    model, robot = _floating_urdf()
    report = compare_dynamics(
        model, dataclasses.replace(robot, free_joints=()), 20, rng=np.random.default_rng(3)
    )
    assert report.mass_matrix_rel_error > 1e-2
    assert not report.ok()
    assert report.summary_lines()[1].startswith("FAIL")


def test_wrong_quaternion_order_shows_in_gravity_only():
    spec = mujoco.MjSpec.from_string(FLOATING_LEG)
    model, robot = spec.compile(), to_pinocchio(spec)
    wxyz_kept = robot.q_index.copy()
    wxyz_kept[3:7] = np.arange(3, 7)  # free joint quaternion left in MuJoCo's order
    report = compare_dynamics(
        model, dataclasses.replace(robot, q_index=wxyz_kept), 20, rng=np.random.default_rng(4)
    )
    assert report.mass_matrix_rel_error < 1e-9
    assert report.bias_rel_error > 1e-2


def test_non_linear_effects_miss_the_drift_term():
    """rnea(q, v, 0) is not qfrc_bias once the base spins: a must be dT/dt qvel."""
    spec = mujoco.MjSpec.from_string(FLOATING_LEG)
    model, robot = spec.compile(), to_pinocchio(spec)
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = random_state(model, np.random.default_rng(5))
    mujoco.mj_forward(model, data)
    q, v = robot.q_from_mujoco(data.qpos), robot.v_from_mujoco(data.qpos, data.qvel)
    nle = robot.tau_to_mujoco(data.qpos, pin.nonLinearEffects(robot.model, robot.model.createData(), q, v))
    assert np.max(np.abs(nle - data.qfrc_bias)) > 1e-2 * np.max(np.abs(data.qfrc_bias))


def test_from_models_names_missing_joints():
    model = mujoco.MjSpec.from_string(_urdf_tree()).compile()
    with pytest.raises(ValueError, match=r"only in Pinocchio \['root_joint'\]"):
        PinocchioRobot.from_models(model, pin.buildModelFromXML(_urdf_tree(), pin.JointModelFreeFlyer()))


LIMITS = """
<mujoco>
  <compiler angle="radian"/>
  <worldbody>
    <body name="link">
      <joint name="elbow" axis="0 1 0" range="-1 1" actuatorfrcrange="-5 5"/>
      <geom type="sphere" size=".1"/>
      <body name="tip" pos=".2 0 0">
        <joint name="wrist" type="slide" axis="1 0 0" range="0 .1"/>
        <geom type="sphere" size=".05"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="elbow_motor" joint="elbow" ctrlrange="-1 1"/>
    <motor name="wrist_motor" joint="wrist"/>
    <motor name="good" joint="wrist" ctrlrange="-1 1" forcerange="-2 2"/>
  </actuator>
</mujoco>
"""


def test_check_limits_flags_pose_and_unlimited_actuator():
    model = mujoco.MjSpec.from_string(LIMITS).compile()
    problems = check_limits(model, np.array([1.5, 0.05]))
    assert problems == [
        "joint 'elbow': nominal qpos 1.5 rad outside its range [-1, 1]",
        "actuator 'wrist_motor': no force limit (set forcerange or actuatorfrcrange on joint 'wrist')",
        "actuator 'wrist_motor': no ctrl limit (set ctrlrange)",
    ]
    assert not any("elbow_motor" in p or "'good'" in p for p in problems)
    assert check_limits(model, None)[0].startswith("actuator 'wrist_motor'")  # qpos0 is in range
    with pytest.raises(ValueError, match=r"expected \(nq,\) = \(2,\)"):
        check_limits(model, np.zeros(3))


SOLO12 = (
    pathlib.Path(mujoco.__file__).parent.parent
    / "cmeel.prefix/share/example-robot-data/robots"
    / "solo_description/robots/solo12.urdf"
)


def test_solo12_urdf_agrees():
    if not SOLO12.exists():
        pytest.skip(f"example-robot-data not installed ({SOLO12} missing)")
    # Mesh geoms point at package:// paths MuJoCo cannot resolve; the inertials suffice.
    urdf = re.sub(r"<(visual|collision)>.*?</\1>", "", SOLO12.read_text(), flags=re.S)
    spec = mujoco.MjSpec.from_string(urdf)
    spec.body("base_link").add_freejoint(name="root_joint")
    report = check_dynamics(spec, nstates=20, rng=np.random.default_rng(6))
    assert report.ok(tol=1e-6), report.summary_lines()
    assert report.total_mass_mujoco == pytest.approx(2.50000279)
    # Pinocchio's own URDF parser, independent of to_pinocchio, agrees as well.
    model = spec.compile()
    robot = PinocchioRobot.from_models(model, pin.buildModelFromUrdf(str(SOLO12), pin.JointModelFreeFlyer()))
    assert compare_dynamics(model, robot, nstates=20, rng=np.random.default_rng(7)).ok(tol=1e-6)


@pytest.mark.parametrize("xml", [FLOATING_LEG, FIXED_ARM], ids=["floating_leg", "fixed_arm"])
def test_body_frames_match_mujoco_poses(xml):
    spec = mujoco.MjSpec.from_string(xml)
    model, robot = spec.compile(), to_pinocchio(spec)
    data, pin_data = mujoco.MjData(model), robot.model.createData()
    data.qpos[:], _ = random_state(model, np.random.default_rng(8))
    mujoco.mj_kinematics(model, data)
    pin.framesForwardKinematics(robot.model, pin_data, robot.q_from_mujoco(data.qpos))
    for b in range(1, model.nbody):
        pose = pin_data.oMf[robot.model.getFrameId(model.body(b).name)]
        np.testing.assert_allclose(pose.translation, data.xpos[b], atol=1e-12)
        np.testing.assert_allclose(pose.rotation, data.xmat[b].reshape(3, 3), atol=1e-12)
