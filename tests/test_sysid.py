"""Physics-truth tests of the sysid methods: simulate under known non-nominal values with
sensor noise, start from the nominal ones, recover the truth within its interval."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from test_sysid_support import ARM_TRUTH, record_arm, record_littledog, sensor_noise, write_arm

from robots.errors import UserError
from robots.graph import load_robot
from sysid.methods.delay import estimate_delay
from sysid.methods.regressor import fit_regressor
from sysid.methods.trajectory import fit_trajectory
from sysid.problem import Noise, build_problem

NOISE = sensor_noise(qpos=1e-3, qvel=2e-2)
DT = 0.002  # physics step of both robots [s]


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    return load_robot(write_arm(tmp_path_factory.mktemp("robots")))


def check_recovered(estimate, must_identify, tol=0.05):
    for address, p in estimate.params.items():
        assert p.truth is not None, address
        assert p.ci[0] <= p.truth <= p.ci[1], (address, p.value, p.ci, p.truth)
        if p.identifiable:
            if address.endswith("/delay"):
                assert abs(p.value - p.truth) <= DT + 1e-12, (address, p.value, p.truth)
            else:
                assert abs(p.value - p.truth) <= tol * abs(p.truth), (address, p.value, p.truth)
    flagged = [a for a in must_identify if not estimate.params[a].identifiable]
    assert not flagged, [(a, estimate.params[a].note) for a in flagged]


@pytest.mark.slow
def test_trajectory_matching_recovers_arm_params_from_the_nominal_guess(arm):
    """damping, armature, kp, a link mass and a 12 ms delay, from 6 s with noise."""
    ep = record_arm(arm, ARM_TRUTH, 6.0, NOISE)
    problem = build_problem(arm, [ep], list(ARM_TRUTH), window_s=0.5)
    est = fit_trajectory(problem, np.random.default_rng(0), nthread=2)
    check_recovered(est, ["joint/.*/armature", "actuator/.*/kp", "body/fore/mass", "actuator/.*/delay"])
    assert est.params["actuator/.*/delay"].value == pytest.approx(0.012)
    assert est.report["rms_end"] < 1.2  # replays the logs to the noise
    assert est.report["rms_start"] > 5 * est.report["rms_end"]


@pytest.mark.slow
def test_littledog_standing_trunk_mass_kp_and_delay():
    """The floating base on its feet: contacts, the free joint, trunk mass."""
    truth = {"body/trunk/mass": 2.4, "actuator/.*/kp": 10.8, "actuator/.*/delay": 0.01}
    ep = record_littledog(truth, 4.0, NOISE, amplitude_rad=0.05)  # s2r rollout's default: feet stay down
    problem = build_problem(load_robot("littledog"), [ep], list(truth), window_s=0.4, max_windows=8)
    est = fit_trajectory(problem, np.random.default_rng(0), nthread=2)
    check_recovered(est, list(truth))


def test_confounded_params_are_flagged_not_printed_as_precise(arm):
    """Joint damping and servo kd act alike (both -d v, both implicit): only their sum shows."""
    ep = record_arm(arm, {"joint/.*/damping": 0.07}, 3.0, NOISE)
    params = ["joint/.*/damping", "actuator/.*/kd"]
    problem = build_problem(arm, [ep], params, window_s=0.5, max_windows=4)
    est = fit_trajectory(problem, np.random.default_rng(0), nthread=2, rounds=2)
    for address in params:
        p = est.params[address]
        assert not p.identifiable and "confounded with" in p.note, (address, p.note)


def test_delay_method_alone(arm):
    ep = record_arm(arm, {"actuator/.*/delay": 0.017}, 3.0, NOISE)  # acts as 9 steps
    problem = build_problem(arm, [ep], ["actuator/.*/delay"], window_s=0.5)
    est = estimate_delay(problem, np.random.default_rng(0), nthread=2)
    p = est.params["actuator/.*/delay"]
    assert p.identifiable and p.value == pytest.approx(0.018) and p.ci[0] <= 0.017 <= p.ci[1]
    assert abs(p.value - p.truth) <= DT


def test_regressor_on_the_hung_robot_base_parameters_and_consistency():
    graph = load_robot("littledog")
    truth = {"joint/.*/damping": 0.018, "joint/.*/armature": 0.0007, "body/.*_shin/mass": 0.06}
    ep = record_littledog(truth, 2.0, sensor_noise(1e-4, 2e-3), amplitude_rad=0.3, hung=True, every_physics_step=True)
    problem = build_problem(graph, [ep], list(truth), needs=["actuator_force"], noise=Noise(1e-4, 2e-3))
    est = fit_regressor(problem, np.random.default_rng(0), max_samples=500)
    for address in ("joint/.*/damping", "joint/.*/armature"):
        p = est.params[address]
        assert p.identifiable and abs(p.value - p.truth) <= 0.02 * p.truth, (address, p.value)
    shin = est.params["body/.*_shin/mass"]
    assert not shin.identifiable and "cannot separate it" in shin.note
    report = est.report["regressor"]
    assert 0 < report["rank"] < report["unknowns"]
    assert report["base_parameters"] and {"expression", "estimate", "ci"} <= set(report["base_parameters"][0])
    assert set(report["consistency"]["bodies"]) >= {"FL_hip", "FL_thigh", "FL_shin"}
    with pytest.raises(UserError, match="the regressor fits body masses and joint"):
        fit_regressor(build_problem(graph, [ep], ["actuator/.*/kp"], needs=["actuator_force"]),
                      np.random.default_rng(0))
    standing = record_littledog({}, 1.0, sensor_noise())
    with pytest.raises(UserError, match="needs logs of the robot hung from its base"):
        fit_regressor(build_problem(graph, [standing], ["joint/.*/damping"]), np.random.default_rng(0))


def test_consistency_check_flags_an_impossible_body():
    from robots.pinocchio_bridge import to_pinocchio
    from sysid.backend import pinocchio
    from sysid.methods.regressor import DYN, _consistency
    from transfer.excitation import fixed_base

    robot = to_pinocchio(fixed_base(load_robot("littledog")).world_spec())
    pi = robot.model.inertias[1].toDynamicParameters()
    names = [f"FL_hip.{p}" for p in DYN] + ["FL_hip_abd.damping"]
    good = _consistency(np.concatenate([pi, [0.01]]), names, robot, pinocchio())
    assert good["consistent"]
    squashed = pi.copy()
    squashed[4] = -1e-3  # Ixx < 0: no mass distribution has it
    bad = _consistency(np.concatenate([squashed, [-0.01]]), names, robot, pinocchio())
    assert not bad["consistent"] and not bad["bodies"]["FL_hip"]["consistent"]
    assert bad["joints"]["FL_hip_abd"]["damping"] < 0


def test_trajectory_starts_where_asked(arm):
    ep = record_arm(arm, {"actuator/.*/kp": 17.0}, 2.0, NOISE)
    problem = build_problem(arm, [ep], ["actuator/.*/kp"], window_s=0.5)
    est = fit_trajectory(problem, np.random.default_rng(0), nthread=1, rounds=2, start={"actuator/.*/kp": 16.0})
    assert est.report["rounds"][0]["numbers"]["actuator/.*/kp"] == pytest.approx(17.0, rel=0.01)
    assert dataclasses.asdict(est.params["actuator/.*/kp"])["truth"] == 17.0


def test_damped_state_steps_run_from_gauss_newton_to_short_steps():
    """On a linear window the first candidate is the exact minimizer; more damping, shorter steps."""
    from sysid.methods.shooting import _damped_steps

    rng = np.random.default_rng(0)
    sens, r, prior = rng.normal(size=(40, 6)) * 3.0, rng.normal(size=40) * 5.0, rng.normal(size=6)

    def cost(dd):
        return float(np.sum((r + sens @ dd) ** 2) + np.sum((prior + dd) ** 2))

    steps = _damped_steps(sens, r, prior)
    exact = -np.linalg.lstsq(np.vstack([sens, np.eye(6)]), np.concatenate([r, prior]), rcond=None)[0]
    np.testing.assert_allclose(steps[0], exact, atol=1e-9)
    norms = [np.linalg.norm(s) for s in steps[:-1]]
    assert all(a > b for a, b in zip(norms, norms[1:]))  # the damping path shortens the step
    assert all(cost(s) < cost(np.zeros(6)) for s in steps)  # and every candidate is a descent step
    np.testing.assert_allclose(steps[-1], steps[0] / 2)


def test_the_truth_is_found_under_another_name_for_the_same_element():
    """A log records body/trunk/mass; fitting body/@base/mass (LittleDog's base) reads that truth."""
    ep = record_littledog({"body/trunk/mass": 2.3}, 1.0, sensor_noise())
    problem = build_problem(load_robot("littledog"), [ep], ["body/@base/mass"])
    assert problem.truth("body/@base/mass") == pytest.approx(2.3)
