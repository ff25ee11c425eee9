"""sysid's input side: logs and Params checked into a problem, exact window replays, errors.

No fitting here (tests/test_sysid.py does that): these run in a few seconds.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest
from test_sysid_support import ARM_TRUTH, record_arm, record_littledog, sensor_noise, write_arm

from robots.errors import UserError
from robots.graph import load_robot
from sysid import data
from sysid.backend import EXTRA, mujoco_sysid
from sysid.methods.replay import Replay
from sysid.methods.trajectory import check_informative
from sysid.params import fit_param
from sysid.problem import build_problem
from transfer.rollouts import Episode


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    return load_robot(write_arm(tmp_path_factory.mktemp("robots")))


@pytest.fixture(scope="module")
def arm_log(arm) -> Episode:
    return record_arm(arm, ARM_TRUTH, 2.0, sensor_noise())


def one_line(err: pytest.ExceptionInfo) -> str:
    text = str(err.value)
    assert "\n" not in text
    return text


def test_exact_model_replays_noiseless_log_to_rounding_with_delay(arm, arm_log):
    """Windows started from logged states (history rebuilt) reproduce the log exactly."""
    problem = build_problem(arm, [arm_log], list(ARM_TRUTH), window_s=0.3)
    replay = Replay(problem)
    r_true = replay.residual(replay.parameters(ARM_TRUTH, []))
    assert np.abs(r_true).max() < 1e-8  # in noise units (1e-3 rad): 1e-11 rad
    wrong = dict(ARM_TRUTH, **{"actuator/.*/delay": 0.014})
    assert np.abs(replay.residual(replay.parameters(wrong, []))).max() > 1.0


def test_jacobian_leaves_the_parameters_where_they_were(arm, arm_log):
    """mujoco.sysid's residual moves its ParameterDict to each column; the Jacobian puts it back."""
    problem = build_problem(arm, [arm_log], list(ARM_TRUTH), window_s=0.3)
    replay = Replay(problem)
    free = [a for a in ARM_TRUTH if "delay" not in a]
    pdict = replay.parameters(ARM_TRUTH, free)
    x = pdict.as_vector().copy()
    before = replay.residual(pdict)
    jac = replay.jacobian(pdict)
    assert jac.shape == (len(before), len(free)) and np.abs(jac).max() > 0
    assert np.array_equal(pdict.as_vector(), x)
    assert np.array_equal(replay.residual(pdict), before)


def test_delay_of_a_whole_number_of_steps_replays_exactly_on_littledog():
    """0.012 s = 6 steps at 2 ms: float rounding mixes 6 and 7 steps; the replay matches it."""
    ep = record_littledog({"actuator/.*/delay": 0.012}, 2.0, sensor_noise())
    problem = build_problem(load_robot("littledog"), [ep], ["actuator/.*/delay"], window_s=0.3)
    replay = Replay(problem)
    exact = replay.residual(replay.parameters({"actuator/.*/delay": 0.012}, []))
    assert np.abs(exact).max() < 1e-6


def test_history_rows_and_windows(arm, arm_log):
    model = arm.compile()
    skip = data.history_rows(model, 5)
    assert skip == 5  # 21 samples of 2 ms over rows of 10 ms
    windows = data.cut([arm_log], rows=30, skip=skip, max_windows=3)
    assert len(windows) == 3 and windows[0].start == skip
    assert all(b.start - a.start >= 30 for a, b in zip(windows, windows[1:]))
    ctrl = data.physics_ctrl(arm_log, windows[0], 5)
    assert ctrl.shape == (30 * 5 + 1, model.nu) and np.all(ctrl[:5] == arm_log.signals["ctrl"][skip])


def test_log_of_another_robot_is_a_one_line_error(arm_log):
    with pytest.raises(UserError) as err:
        build_problem(load_robot("littledog"), [arm_log], ["actuator/.*/kp"])
    assert one_line(err) == "logs[0] is a log of robot 'arm2', not 'littledog'; run with robot=arm2"


def test_param_that_names_nothing_is_a_one_line_error(arm, arm_log):
    with pytest.raises(UserError) as err:
        build_problem(arm, [arm_log], ["joint/.*_knee/damping"])
    assert "no joint matches '.*_knee'" in one_line(err) and "shoulder" in str(err.value)
    with pytest.raises(UserError) as err:
        build_problem(arm, [arm_log], ["body/fore/com"])
    assert "not a scalar sysid can fit" in one_line(err) and "method=regressor" in str(err.value)
    with pytest.raises(UserError) as err:
        build_problem(arm, [arm_log], ["joint/.*/damping", "joint/elbow/damping"])
    assert "both name joint 'elbow' damping" in one_line(err)


def test_missing_and_misshapen_signals_are_one_line_errors(arm, arm_log):
    no_force = dataclasses.replace(arm_log, signals={k: v for k, v in arm_log.signals.items() if k != "actuator_force"})
    with pytest.raises(UserError) as err:
        build_problem(arm, [no_force], ["joint/.*/armature"], needs=["actuator_force"])
    assert one_line(err).startswith("logs[0] has no 'actuator_force' signal; it has: ctrl, qpos, qvel, time")
    bad = dict(arm_log.signals, qpos=arm_log.signals["qpos"][:, :1])
    meta = dataclasses.replace(arm_log.meta, joint_names=())
    with pytest.raises(UserError) as err:
        build_problem(arm, [Episode(meta, bad)], ["joint/.*/armature"])
    assert "signal 'qpos' has 1 columns but the model has 2" in one_line(err)
    gappy = dict(arm_log.signals, time=arm_log.signals["time"] * np.linspace(1, 1.1, arm_log.steps))
    with pytest.raises(UserError) as err:
        build_problem(arm, [Episode(arm_log.meta, gappy)], ["joint/.*/armature"])
    assert "time stamps are not every 10 ms" in one_line(err)
    short = Episode(arm_log.meta, {k: v[:8] for k, v in arm_log.signals.items()})
    with pytest.raises(UserError) as err:
        build_problem(arm, [short], ["joint/.*/armature"])
    assert "the logs are too short" in one_line(err)


def test_params_the_logs_cannot_inform_are_one_line_errors(arm, arm_log):
    problem = build_problem(arm, [arm_log], ["geom/fore_geom/friction"], window_s=0.3)
    with pytest.raises(UserError) as err:
        check_informative(problem, {"geom/fore_geom/friction": 1.0}, np.random.default_rng(0), 1)
    assert "cannot be informed by these logs" in one_line(err) and "never touch anything" in str(err.value)
    hung = record_littledog({}, 1.0, sensor_noise(), hung=True)
    assert "root" not in hung.meta.joint_names
    with pytest.raises(UserError) as err:
        build_problem(load_robot("littledog"), [hung], ["body/trunk/mass"])
    assert "body 'trunk' is welded to the world in these logs" in one_line(err)


def test_prior_ranges_and_the_friction_floor():
    model = load_robot("littledog").compile()
    damping = fit_param("joint/.*/damping", model)
    assert (damping.shared, damping.lower, damping.upper, damping.start) == ("value", 0.0025, 0.04, 0.01)
    delay = fit_param("actuator/.*/delay", model)
    assert delay.lower == 0.0 and delay.upper == pytest.approx(0.04)  # the 21-sample history
    foot = fit_param("geom/.*_foot/friction", model)
    assert foot.lower == 1.0  # the ground's: MuJoCo uses the larger friction of the pair
    every = fit_param("geom/.*/friction", model)
    assert every.lower == 0.25
    with pytest.raises(UserError) as err:
        fit_param("joint/.*/damping", model, bounds=[0.02, 0.03])
    assert "exclude the nominal 0.01" in one_line(err)


def test_missing_sysid_extra_names_the_install(monkeypatch):
    import mujoco.sysid as mjs

    assert mujoco_sysid() is mjs
    monkeypatch.delattr(mjs, "optimize")
    with pytest.raises(UserError) as err:
        mujoco_sysid()
    assert EXTRA in one_line(err) and "pip install 'mujoco[sysid]'" in EXTRA


def test_logs_without_the_free_joint_are_of_the_hung_robot(littledog):
    hung = record_littledog({}, 1.0, sensor_noise(), hung=True)
    model, _ = data.model_for(littledog, [hung])
    assert model.nq == 12 and not np.any(model.jnt_type == mujoco.mjtJoint.mjJNT_FREE)
    standing = record_littledog({}, 1.0, sensor_noise())
    assert data.model_for(littledog, [standing])[0].nq == 19
    with pytest.raises(UserError, match="some logs are of the robot on the ground and some of it hung"):
        data.model_for(littledog, [hung, standing])


def test_log_columns_are_mapped_by_name(arm, arm_log):
    """A log whose joints and actuators come in another order is put in model order."""
    flip = {k: (v[:, ::-1] if k in ("qpos", "qvel", "ctrl", "actuator_force") else v) for k, v in arm_log.signals.items()}
    meta = dataclasses.replace(arm_log.meta, joint_names=arm_log.meta.joint_names[::-1],
                               actuator_names=arm_log.meta.actuator_names[::-1])
    checked = data.checked(Episode(meta, flip), arm, arm.compile(), 0)
    assert np.array_equal(checked.signals["qpos"], arm_log.signals["qpos"])
    assert np.array_equal(checked.signals["ctrl"], arm_log.signals["ctrl"])
    meta = dataclasses.replace(arm_log.meta, joint_names=("shoulder", "wrist"))
    with pytest.raises(UserError) as err:
        data.checked(Episode(meta, arm_log.signals), arm, arm.compile(), 0)
    assert "joint 'wrist' is not in the model" in one_line(err)
