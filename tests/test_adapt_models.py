"""Adaptation: the privileged vector, the teacher and student models, the estimator's checks."""

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from policies.adapt_models import StudentModel, TeacherModel
from robots.graph import load_robot
from transfer.adapt import estimates
from transfer.dr import build_dr
from transfer.env import LocomotionEnv
from transfer.parameter_set import ParameterSet
from transfer.privileged import PrivilegedParams
from transfer.sim import Sim
from transfer.tasks.walk import WalkTask

DR = {
    "trunk_mass": {"_target_": "transfer.dr.ParamTerm", "param": "body/trunk/mass", "low": 0.8, "high": 1.2},
    "kp": {"_target_": "transfer.dr.ParamTerm", "param": "actuator/.*/kp", "low": 0.8, "high": 1.2,
           "per_element": False},
    "friction": {"_target_": "transfer.dr.ParamTerm", "param": "geom/.*/friction", "low": 0.5, "high": 1.25,
                 "mode": "absolute", "per_element": False},
    "link_mass": {"_target_": "transfer.dr.InertiaTerm", "body": ".*_shin", "low": 0.9, "high": 1.1},
}
HISTORY = 6
MLP = {"hidden_dims": [16], "activation": "elu", "obs_normalization": True, "latent_dim": 4, "encoder_dims": [8]}
SMALL_CONV = {"history_len": HISTORY, "embed_dims": [8], "conv": [[8, 3, 1]]}


@pytest.fixture(scope="module")
def env():
    return LocomotionEnv(load_robot("littledog"), WalkTask(episode_s=0.5), 6, dr=build_dr(DR), seed=0,
                         nthread=1, history_len=HISTORY)


@pytest.fixture(scope="module")
def models(env):
    torch.manual_seed(0)
    obs = env.get_observations()
    groups = {"actor": ["policy", "privileged"], "student": ["policy", "history"]}
    teacher = TeacherModel(obs, groups, "actor", env.num_actions, **MLP,
                           distribution_cfg={"class_name": "GaussianDistribution", "init_std": 0.5})
    student = StudentModel(obs, groups, "student", env.num_actions, **MLP, **SMALL_CONV)
    teacher.update_normalization(obs)
    student.adopt(teacher)
    return teacher, student


def test_privileged_vector_is_one_number_per_kind_and_matches_a_parameter_set(env):
    priv = env.privileged
    assert priv.labels == ["trunk_mass", "kp", "friction", "link_mass"]  # the InertiaTerm counts once
    u = env.get_observations()["privileged"].numpy()
    assert u.shape == (6, 4) and np.all(np.abs(u) <= 1 + 1e-6) and np.ptp(u[:, 0]) > 0.05
    sim = Sim(load_robot("littledog"), 2, nthread=1)
    pset = ParameterSet.from_dict({"body/trunk/mass": "*1.4", "actuator/.*/kp": "*0.8", "geom/.*/friction": 0.35})
    sim.apply(pset)
    want = priv.of_parameter_set(sim.model, pset)
    assert np.allclose(priv.observe(sim), want[None])
    assert np.allclose(want[:3], [2.0, -1.0, -1.4])  # beyond the DR: |u| > 1 (extrapolation)
    assert np.allclose(priv.to_draws(want)[:3], [1.4, 0.8, 0.35])
    assert PrivilegedParams.from_json(priv.to_json()).labels == priv.labels


def test_the_student_sees_no_privileged_input(env, models):
    teacher, student = models
    obs = env.get_observations()
    assert "privileged" not in student.obs_groups and "critic" not in student.obs_groups
    assert student.obs_groups == ["policy"] and student.context_group == "history"
    scrambled = obs.clone()
    scrambled["privileged"] = torch.randn_like(obs["privileged"]) * 10
    scrambled["critic"] = torch.randn_like(obs["critic"]) * 10
    with torch.no_grad():
        assert torch.equal(student(obs), student(scrambled))
        assert not torch.equal(teacher(obs), teacher(scrambled))  # the teacher does read it
        only = TensorDict({k: obs[k] for k in ("policy", "history")}, batch_size=[6])
        assert torch.equal(student(only), student(obs))  # runs without privileged groups at all
        assert not torch.equal(student(obs), student(TensorDict({**only.to_dict(), "history": only["history"] * 2},
                                                                batch_size=[6])))


def test_the_student_adopts_the_teachers_head_frozen_and_trains_only_its_adaptation_module(env, models):
    teacher, student = models
    for name in ("mlp", "encoder", "obs_normalizer"):
        for a, b in zip(getattr(teacher, name).state_dict().values(), getattr(student, name).state_dict().values()):
            assert torch.equal(a, b)
    obs = env.get_observations()
    z_hat, mu, log_std = student.adapt(obs)
    (z_hat.square().sum() + mu.square().sum() + log_std.sum()).backward()
    grads = {n for n, p in student.named_parameters() if p.grad is not None}
    assert grads and all(n.split(".")[0] in ("embed", "temporal", "latent_head", "param_head") for n in grads)
    assert not any(p.requires_grad for p in student.mlp.parameters())


def test_calibration_counts_truth_inside_the_95_interval_and_settling_finds_the_step():
    rng = np.random.default_rng(0)
    n, p = 2000, 3
    truth = rng.normal(size=(n, p))
    mean = truth + rng.normal(size=(n, p))  # errors of std 1 ...
    trace = estimates.EstimateTrace(np.array([1.0]), mean[None], np.ones((1, n, p)), np.zeros((1, n, 2)),
                                    np.ones((1, n), bool))
    cal = estimates.calibration(trace, truth, 1.0, ["a", "b", "c"])
    assert abs(cal["coverage"] - 0.95) < 0.02  # ... and a predicted std of 1: calibrated
    t = np.arange(0, 4, 0.01)
    x = np.where(t < 2.0, 0.0, 1.0 - np.exp(-(t - 2.0) / 0.2))[:, None]  # first-order response, tau 0.2 s
    lat = estimates.settling(np.repeat(x, 3, axis=1), t, 2.0, tolerance=0.2)
    assert lat["followed"] == 3 and abs(lat["settle_s_median"] - 0.2 * np.log(5)) < 0.03


def test_intervals_that_reach_the_training_support_are_open_beyond_it():
    # an estimate pinned at the top of the training range (u = 1) cannot tell 1 from 2
    mean, std = np.array([[0.9, 0.0, -0.9]]), np.array([[0.1, 0.1, 0.1]])
    lo, hi = estimates.intervals(mean, std, support=1.0)
    assert hi[0, 0] == np.inf and np.isfinite(lo[0, 0]) and lo[0, 0] < 0.9
    assert np.isfinite(lo[0, 1]) and np.isfinite(hi[0, 1])  # an interior estimate stays closed
    assert lo[0, 2] == -np.inf and np.isfinite(hi[0, 2])
    truth = np.array([2.0, 0.5, -2.0])  # beyond the support, inside, beyond
    trace = estimates.EstimateTrace(np.array([1.0]), mean[None], std[None], np.zeros((1, 1, 2)), np.ones((1, 1), bool))
    cal = estimates.calibration(trace, truth, 1.0, ["a", "b", "c"], support=1.0)
    assert cal["per_param"]["a"]["coverage"] == 1.0 and cal["per_param"]["c"]["coverage"] == 1.0
    assert cal["per_param"]["b"]["coverage"] == 0.0  # 0.5 is 5 sigma from an interior estimate
    assert cal["coverage_gaussian"] == 0.0 and abs(cal["open_intervals"] - 2 / 3) < 1e-12


def test_an_open_interval_opens_those_of_params_whose_errors_correlate_with_it():
    # errors of a and b go together (a heavier trunk read as stiffer servos), c's against a's, d's alone
    rng = np.random.default_rng(1)
    n = 4000
    common, own = rng.normal(size=(n, 1)), rng.normal(size=(n, 4))
    err = np.hstack([common, common, -common, np.zeros((n, 1))]) * 0.8 + own * 0.6
    truth = np.zeros((n, 4))
    trace = estimates.EstimateTrace(np.array([1.0]), err[None], np.ones((1, n, 4)), np.zeros((1, n, 2)),
                                    np.ones((1, n), bool))
    corr = estimates.error_correlation(trace, truth, 1.0)
    assert corr[0, 1] > 0.5 and corr[0, 2] < -0.5 and abs(corr[0, 3]) < 0.1
    signs = estimates.coupling_signs(corr)
    assert signs[0, 1] == 1 and signs[0, 2] == -1 and signs[0, 3] == 0 and signs[0, 0] == 0
    # a at the top edge (truth may lie beyond): b's truth may lie above its estimate, c's below, d's anywhere
    mean, std = np.array([[0.9, -0.5, 0.5, 0.0]]), np.full((1, 4), 0.1)
    lo, hi = estimates.intervals(mean, std, 1.0, signs)
    assert hi[0, 0] == np.inf and hi[0, 1] == np.inf and np.isfinite(lo[0, 1])
    assert lo[0, 2] == -np.inf and np.isfinite(hi[0, 2])
    assert np.isfinite(lo[0, 3]) and np.isfinite(hi[0, 3])
    # nothing at an edge: coupling changes nothing
    lo2, hi2 = estimates.intervals(mean * 0.1, std, 1.0, signs)
    assert np.all(np.isfinite(lo2)) and np.all(np.isfinite(hi2))


def test_with_a_height_scan_the_history_keeps_proprioception_and_the_deployed_student_sees_the_envs():
    from policies.controller import PolicyController
    from transfer.terrain import TerrainSpec

    boards = [TerrainSpec("steps", 6.0, seed=1)] * 3
    task = WalkTask(episode_s=0.5, height_scan=True)
    env = LocomotionEnv(load_robot("littledog"), task, 3, dr=build_dr(DR), terrain=boards, seed=0, nthread=1,
                        history_len=HISTORY)
    for _ in range(3):
        env.step(torch.zeros(3, env.num_actions))
    obs = env.get_observations()
    proprio = env._obs_width()
    assert obs["history"].shape[1] == HISTORY * proprio < HISTORY * obs["policy"].shape[1]
    torch.testing.assert_close(obs["history"][:, -proprio:], obs["policy"][:, :proprio])
    groups = {"actor": ["policy", "privileged"], "student": ["policy", "history"]}
    teacher = TeacherModel(obs, groups, "actor", env.num_actions, **MLP,
                           distribution_cfg={"class_name": "GaussianDistribution", "init_std": 0.5})
    teacher.update_normalization(obs)
    student = StudentModel(obs, groups, "student", env.num_actions, **MLP, **SMALL_CONV)
    student.adopt(teacher)
    z_hat, _, _ = student.adapt(obs)
    assert z_hat.shape == (3, MLP["latent_dim"]) and torch.isfinite(z_hat).all()
    # the history entries are normalized as the policy observation's leading entries are
    norm = student.obs_normalizer
    step = obs["history"][:, -proprio:]
    full = norm(obs["policy"])[:, :proprio]
    torch.testing.assert_close((step - norm._mean[:, :proprio]) / (norm._std[:, :proprio] + norm.eps), full)
    # deployed, the student is fed the same history the env built (one episode from its start)
    env2 = LocomotionEnv(load_robot("littledog"), task, 3, dr=None, terrain=boards, seed=0, nthread=1,
                         history_len=HISTORY)
    class Still(torch.nn.Module):
        def forward(self, o):
            return torch.zeros(len(o["policy"]), env2.num_actions)

    ctrl = PolicyController(env2.graph, env2.sim.model, Still(), task, command=env2.command.copy(),
                            history_len=HISTORY)
    ctrl.attach(env2.sim)
    ctrl(env2.sim.time, env2.sim.qpos, env2.sim.qvel)
    torch.testing.assert_close(ctrl.last_obs["history"], env2.get_observations()["history"])
