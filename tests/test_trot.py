"""LittleDog and its trot: it stands, it walks forward, the leg IK is exact, calls batch."""

import mujoco
import numpy as np
import pytest

from robots.graph import load_robot
from robots.legs import leg_fk, leg_ik
from transfer.controllers.trot import TrotController, TrotGait

PHASE_III_SPEED_M_S = 0.072  # DARPA Learning Locomotion Phase III metric (SEEDS.md)


@pytest.fixture(scope="module")
def robot():
    graph = load_robot("littledog")
    return graph, graph.compile()


def _reset(model):
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("nominal").id)
    return data


def _roll_pitch_yaw(quat):
    w, x, y, z = quat
    return (
        np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)),
        np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0)),
        np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)),
    )


def _joint_qpos(model, names):
    return np.array([model.joint(n).qposadr[0] for n in names])


def test_model_has_littledog_figures(robot):
    graph, model = robot
    assert sum(b.mass for b in graph.bodies) == pytest.approx(3.0, abs=0.3)
    assert model.nu == 12 and model.actuator("FL_knee").forcerange[1] == pytest.approx(1.02)
    assert model.actuator("HR_hip_abd").forcerange[1] == pytest.approx(1.47)


def test_stands_in_nominal_pose(robot):
    graph, model = robot
    data = _reset(model)
    joints = [model.joint(model.actuator_trnid[i, 0]).name for i in range(model.nu)]
    data.ctrl[:] = [graph.meta.nominal_angle(j) for j in joints]
    np.testing.assert_allclose(data.qpos[_joint_qpos(model, joints)], data.ctrl)
    for _ in range(int(2.0 / model.opt.timestep)):
        mujoco.mj_step(model, data)
    roll, pitch, _ = _roll_pitch_yaw(data.qpos[3:7])
    assert data.qpos[2] == pytest.approx(graph.meta.base_height_m, abs=0.01)
    assert abs(roll) < 0.02 and abs(pitch) < 0.02
    assert np.abs(data.qvel).max() < 1e-3  # at rest, not creeping


def test_trot_walks_forward_without_falling(robot):
    graph, model = robot
    data = _reset(model)
    trot = TrotController(graph, model)
    decimation = graph.meta.control_decimation
    start, height0 = data.qpos[:3].copy(), data.qpos[2]
    worst_tilt, lowest = 0.0, np.inf
    while data.time < 5.0 - 1e-9:
        data.ctrl[:] = trot(np.array([data.time]), data.qpos[None], data.qvel[None])[0]
        for _ in range(decimation):
            mujoco.mj_step(model, data)
        roll, pitch, yaw = _roll_pitch_yaw(data.qpos[3:7])
        worst_tilt, lowest = max(worst_tilt, abs(roll), abs(pitch)), min(lowest, data.qpos[2])
    speed = (data.qpos[0] - start[0]) / data.time
    assert speed > PHASE_III_SPEED_M_S, f"{speed:.3f} m/s"
    assert lowest > 0.5 * height0 and worst_tilt < 0.6
    assert abs(data.qpos[1] - start[1]) < 0.05 and abs(yaw) < 0.2  # heading kept


def test_ik_reaches_the_foot_target_in_mujoco(robot):
    graph, model = robot
    trot = TrotController(graph, model)
    geo = trot.legs
    rng = np.random.default_rng(0)
    nominal = leg_fk(np.array([[0.0, 0.6, -1.2]] * 4), geo)
    targets = nominal + rng.uniform([-0.04, -0.02, -0.01], [0.04, 0.02, 0.04], (20, 4, 3))  # within reach
    q = leg_ik(targets, geo)
    np.testing.assert_allclose(leg_fk(q, geo), targets, atol=1e-9)
    # the truth: MuJoCo's kinematics of the IK angles, with the trunk at the origin
    data = mujoco.MjData(model)
    adr = _joint_qpos(model, [j for names in geo.joints for j in names])
    feet = [model.geom(f).id for f in geo.names]
    for q_env, target in zip(q, targets, strict=True):
        data.qpos[:] = 0.0
        data.qpos[3] = 1.0
        data.qpos[adr] = q_env.ravel()
        mujoco.mj_kinematics(model, data)
        np.testing.assert_allclose(data.geom_xpos[feet] - geo.hip_pos, target, atol=1e-3)


def test_controller_is_vectorized(robot):
    graph, model = robot
    trot = TrotController(graph, model)
    data = _reset(model)
    qpos = np.stack([data.qpos, data.qpos])
    qpos[1, 3:7] = [np.cos(0.05), np.sin(0.05), 0.0, 0.0]  # rolled by 0.1 rad
    qvel = np.zeros((2, model.nv))
    time_s = np.array([0.2, 1.3])
    both = trot(time_s, qpos, qvel)
    assert both.shape == (2, model.nu)
    assert not np.allclose(both[0], both[1])
    for i in range(2):
        np.testing.assert_array_equal(both[i], trot(time_s[i : i + 1], qpos[i : i + 1], qvel[i : i + 1])[0])
    with pytest.raises(ValueError, match=r"qpos must be \(nenv, nq\)"):
        trot(time_s[0], qpos[0], qvel[0])


def test_first_set_points_are_the_standing_pose(robot):
    graph, model = robot
    data = _reset(model)
    ctrl = TrotController(graph, model)(np.zeros(1), data.qpos[None], data.qvel[None])[0]
    joints = [model.joint(model.actuator_trnid[i, 0]).name for i in range(model.nu)]
    np.testing.assert_allclose(ctrl, [graph.meta.nominal_angle(j) for j in joints], atol=1e-9)


def test_foot_placement_shifts_the_feet_by_the_velocity_error(robot):
    """Raibert placement: at rest after the ramp the feet go back by v* · stance time; a sideways drift moves them sideways."""
    graph, model = robot
    gait = TrotGait(placement_gain=1.0)
    trot, open_loop = TrotController(graph, model, gait), TrotController(graph, model, TrotGait())
    data = _reset(model)
    qpos = np.repeat(data.qpos[None], 2, axis=0)
    qvel = np.zeros((2, model.nv))
    qvel[1, 1] = 0.05  # drifting left at 5 cm/s
    time_s = np.full(2, 2 * trot.gait.ramp_s)
    joints = [model.joint(model.actuator_trnid[i, 0]).name for i in range(model.nu)]
    order = [[joints.index(j) for j in names] for names in trot.legs.joints]

    def feet(ctrl):
        return leg_fk(ctrl[:, order], trot.legs)

    shift = feet(trot(time_s, qpos, qvel)) - feet(open_loop(time_s, qpos, qvel))
    stance_s = trot.gait.duty * trot.period_s
    np.testing.assert_allclose(shift[..., 0], -trot.walk_speed_m_s * stance_s, atol=1e-9)
    np.testing.assert_allclose(shift[0, :, 1], 0.0, atol=1e-9)
    np.testing.assert_allclose(shift[1, :, 1], 0.05 * stance_s, atol=1e-9)
