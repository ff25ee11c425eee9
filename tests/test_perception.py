"""Perception DR terms: bounds, seeding, latency and dropout, and the perceptive env and controller."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from policies.controller import PolicyController
from robots.errors import UserError
from robots.graph import load_robot
from transfer.dr import DR, MapOffset, Perception, ScanDropout, ScanLatency, ScanNoise, build_dr
from transfer.env import LocomotionEnv
from transfer.scale import RobotScale
from transfer.tasks.walk import WalkTask
from transfer.terrain import TerrainSpec


def _perception(**terms) -> Perception:
    return Perception.of(DR(terms=terms))


def test_map_offsets_and_latencies_stay_in_their_bounds_and_follow_the_seed():
    p = _perception(o=MapOffset(xy_m=0.02, z_m=0.01, yaw_rad=0.05), lat=ScanLatency(steps=[1, 3]))
    p.reset(np.arange(2000), np.random.default_rng(7), 2000)
    err = p.map_error
    assert np.all(np.abs(err) <= [0.02, 0.02, 0.01, 0.05])
    assert np.all(np.abs(err).max(axis=0) > 0.95 * np.array([0.02, 0.02, 0.01, 0.05]))  # spans the range
    assert set(np.unique(p._state["lag"])) == {1, 2, 3}
    again = _perception(o=MapOffset(xy_m=0.02, z_m=0.01, yaw_rad=0.05), lat=ScanLatency(steps=[1, 3]))
    again.reset(np.arange(2000), np.random.default_rng(7), 2000)
    np.testing.assert_array_equal(again.map_error, err)
    # a reset of some environments redraws theirs only
    before = err.copy()
    p.reset(np.array([5]), np.random.default_rng(8), 2000)
    assert not np.array_equal(p.map_error[5], before[5])
    np.testing.assert_array_equal(np.delete(p.map_error, 5, 0), np.delete(before, 5, 0))


def test_noise_is_uniform_in_its_bound_and_dropout_reads_zero_at_its_rate():
    p = _perception(n=ScanNoise(noise_m=0.03), d=ScanDropout(rate=0.1))
    noise = p.height_noise((400, 187), np.random.default_rng(0))
    assert np.abs(noise).max() <= 0.03 and np.abs(noise).max() > 0.0299
    assert abs(noise.std() - 0.03 / np.sqrt(3)) < 5e-4
    values = np.full((400, 187), 0.5)
    seen = p.perceive(values, np.random.default_rng(1))
    dropped = seen == 0.0
    assert abs(dropped.mean() - 0.1) < 0.005 and np.all(seen[~dropped] == 0.5)


def test_latency_shows_the_scan_of_k_steps_ago_and_a_new_episode_its_first():
    p = _perception(lat=ScanLatency(steps=2))
    p.reset(np.arange(2), np.random.default_rng(0), 2)
    rng = np.random.default_rng(0)
    seen = [p.perceive(np.full((2, 3), float(k)), rng) for k in range(5)]
    assert [s[0, 0] for s in seen] == [0.0, 0.0, 0.0, 1.0, 2.0]
    p.reset(np.array([1]), np.random.default_rng(0), 2)
    after = p.perceive(np.full((2, 3), 9.0), rng)
    assert after[0, 0] == 3.0 and after[1, 0] == 9.0  # env 1 restarted: no stale scan of the last episode


@pytest.mark.parametrize("term,fragment", [
    ({"_target_": "transfer.dr.ScanNoise", "noise_m": -0.01}, "noise_m=-0.01 must be >= 0"),
    ({"_target_": "transfer.dr.ScanLatency", "steps": [3, 1]}, "0 <= low <= high"),
    ({"_target_": "transfer.dr.ScanDropout", "rate": 1.5}, "rate=1.5 must be in [0, 1)"),
    ({"_target_": "transfer.dr.MapOffset", "xy_cm": 2}, "xy_cm"),
])
def test_bad_perception_terms_are_one_line(term, fragment):
    with pytest.raises(UserError, match=None) as err:
        build_dr(OmegaConf.create({"bad": term}))
    assert fragment in str(err.value) and "\n" not in str(err.value)


def test_lengths_scale_with_the_leg_and_the_rest_does_not():
    dr = build_dr(OmegaConf.create({
        "n": {"_target_": "transfer.dr.ScanNoise", "noise_m": 0.02},
        "o": {"_target_": "transfer.dr.MapOffset", "xy_m": 0.02, "z_m": 0.01, "yaw_rad": 0.05},
        "lat": {"_target_": "transfer.dr.ScanLatency", "steps": [0, 2]},
    }), scale=RobotScale(length=3.0, mass=5.0))
    assert dr.terms["n"].noise_m == pytest.approx(0.06)
    assert (dr.terms["o"].xy_m, dr.terms["o"].z_m, dr.terms["o"].yaw_rad) == pytest.approx((0.06, 0.03, 0.05))
    assert dr.terms["lat"].bounds == (0, 2)


def _perceptive_env(dr, boards):
    graph = load_robot("littledog")
    return LocomotionEnv(graph, WalkTask(height_scan=True), len(boards), dr=dr, terrain=boards, seed=3, nthread=1)


def test_the_policy_sees_the_corrupted_scan_the_critic_the_true_one():
    boards = [TerrainSpec("steps", 8.0, seed=0)] * 2
    clean_env = _perceptive_env(None, boards)
    dr = DR(terms={"o": MapOffset(xy_m=0.05, z_m=0.02), "n": ScanNoise(noise_m=0.01)})
    env = _perceptive_env(dr, boards)
    scan = env.scan.size
    obs, clean = env.get_observations(), clean_env.get_observations()
    assert obs["policy"].shape[1] == clean["policy"].shape[1] == clean_env._obs_width() + scan
    # same start state: the critic's scan is the truth in both, the policy's differs under the DR
    torch.testing.assert_close(obs["critic"][:, -scan:], clean["critic"][:, -scan:])
    torch.testing.assert_close(clean["policy"][:, -scan:], clean["critic"][:, -scan:])
    assert (obs["policy"][:, -scan:] - clean["policy"][:, -scan:]).abs().max() > 0.01


def test_a_perceptive_policy_controller_sees_what_the_env_showed():
    boards = [TerrainSpec("rocks", 8.0, seed=2)] * 2
    env = _perceptive_env(None, boards)
    for _ in range(5):
        env.step(torch.zeros(2, env.num_actions))
    seen = {}

    def actor(obs):
        seen["policy"] = obs["policy"].clone()
        return torch.zeros(len(obs["policy"]), env.num_actions)

    actor.eval = lambda: None
    ctrl = PolicyController(env.graph, env.sim.model, actor, env.task)
    ctrl.attach(env.sim)
    ctrl._last = env.action.copy()
    ctrl(env.sim.time, env.sim.qpos, env.sim.qvel)
    scan = env.scan.size
    expected = env.get_observations()["policy"][:, -scan:]
    torch.testing.assert_close(seen["policy"][:, -scan:], expected)
    # not attached: one line saying what it needs
    lost = PolicyController(env.graph, env.sim.model, actor, env.task)
    with pytest.raises(UserError, match="needs the terrain"):
        lost(env.sim.time, env.sim.qpos, env.sim.qvel)


def test_the_perceptive_preset_turns_on_the_scan_and_the_perception_dr_and_yields_to_the_command_line():
    from hydra import compose, initialize_config_dir

    from transfer.apps.common import CONFIG_DIR

    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base=None):
        cfg = compose("train", overrides=["preset=perceptive", "time_budget_s=60"], return_hydra_config=True)
    assert cfg.task.height_scan and cfg.task.gait_actions and cfg.hydra.runtime.choices.dr == "perceptive"
    assert cfg.time_budget_s == 60 and cfg.max_iterations == 100000
    dr = build_dr(cfg.dr)
    assert dr.perception() is not None and dr.terrain() is None and dr.terrain_levels() is not None
    assert cfg.heldout_target == "littledog_b" and cfg.task.episode_s == 15.0
    # the trot on the map as the prior, promoted only on crossing a board
    assert cfg.task.gait_prior == "terrain_trot" and dr.terrain_levels().promote_fraction is None


def test_the_crawl_preset_is_the_perceptive_preset_on_the_crawl_with_smaller_joint_offsets():
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from transfer.apps.common import CONFIG_DIR

    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base=None):
        crawl = compose("train", overrides=["preset=perceptive_crawl", "seed=3"])
        spelled = compose("train", overrides=["preset=perceptive", "task.gait_prior=terrain_crawl",
                                              "task.action_scale=0.03", "seed=3"])
    assert crawl.task.gait_prior == "terrain_crawl" and crawl.task.action_scale == 0.03
    assert OmegaConf.to_container(crawl) == OmegaConf.to_container(spelled)


def test_the_fast_crawl_preset_is_the_crawl_preset_on_the_faster_crawl_with_gait_floors():
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from transfer.apps.common import CONFIG_DIR

    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base=None):
        fast = compose("train", overrides=["preset=perceptive_crawl_fast", "seed=3"])
        spelled = compose("train", overrides=[
            "preset=perceptive_crawl", "task.prior_planned_landing=true", "task.prior_hole_check=true",
            "task.prior_period_scale=0.8", "task.prior_lift_scale=1.5", "task.prior_stance_scale=0.9478",
            "task.min_lift=1.0", "task.min_stride=1.0", "task.prior_speed_scale=1.2", "seed=3"])
    assert fast.task.min_stride == 1.0 and fast.task.prior_speed_scale == 1.2
    assert OmegaConf.to_container(fast) == OmegaConf.to_container(spelled)


def test_a_target_says_how_wrong_each_members_map_is_and_eval_hands_it_to_the_policy():
    from transfer.evaluate import evaluate
    from transfer.targets import Target

    target = Target.from_config({
        "name": "mapped", "robot": "littledog", "duration_s": 0.1, "map_error": [0.0, 0.0, 0.01, 0.0],
        "members": {"shifted": {"terrain": {"kind": "rocks", "height_cm": 6.4, "seed": 1000},
                                "map_error": [0.03, -0.02, 0.0, 0.05]},
                    "lifted": {"terrain": {"kind": "rocks", "height_cm": 6.4, "seed": 1001}}},
    })
    assert [m.map_error for m in target.members] == [(0.03, -0.02, 0.0, 0.05), (0.0, 0.0, 0.01, 0.0)]
    graph, made = load_robot("littledog"), []

    def actor(obs):
        return torch.zeros(len(obs["policy"]), 14)

    actor.eval = lambda: None

    def factory(g, model):
        made.append(PolicyController(g, model, actor, WalkTask(height_scan=True, gait_actions=True)))
        return made[-1]

    rows = evaluate(graph, target, factory, "perceptive", episodes=2, seed=0, nthread=1)
    assert len(rows) == 4
    np.testing.assert_array_equal(made[0].map_error, [[0.03, -0.02, 0.0, 0.05]] * 2 + [[0.0, 0.0, 0.01, 0.0]] * 2)
    with pytest.raises(UserError, match=r"map_error: .*\[dx, dy, dz, dyaw\]"):
        Target.from_config({"name": "bad", "members": {"m": {"map_error": [0.1, 0.2]}}})


def test_a_deployed_perceptive_policy_sees_the_scan_of_its_latency_ago():
    boards = [TerrainSpec("steps", 8.0, seed=2)] * 2
    env = _perceptive_env(None, boards)
    scans = []

    def actor(obs):
        scans.append(obs["policy"][:, -env.scan.size:].clone())
        return torch.zeros(len(obs["policy"]), env.num_actions)

    actor.eval = lambda: None
    delayed = PolicyController(env.graph, env.sim.model, actor, env.task, scan_latency_steps=2)
    delayed.attach(env.sim)
    b = env.layout.base_qpos
    truth = []
    for k in range(5):  # the base slides forward over the step edges: every scan differs
        env.sim.qpos[:, b] = -0.6 + 0.3 * k
        env.sim.batch.forward(np.arange(2))
        truth.append(torch.as_tensor(env.scan.observe(env.sim, env.sim.qpos[:, b : b + 3], np.zeros(2)),
                                     dtype=torch.float32))
        delayed(env.sim.time + 1.0, env.sim.qpos, env.sim.qvel)
    for k in range(5):  # the first two steps see the episode's first scan
        torch.testing.assert_close(scans[k], truth[max(k - 2, 0)])
    assert not torch.allclose(truth[2], truth[4])


def test_robustness_conditions_displace_every_members_map_and_delay_the_scan():
    from transfer.apps.robustness import conditions
    from transfer.targets import Target

    todo = conditions([0, 1, 4], [0, 20])
    assert [(s, v) for s, v, _, _ in todo] == [("both", 0.0), ("map_offset", 1.0), ("map_offset", 4.0),
                                              ("latency", 20.0)]
    assert todo[2][2] == (0.04, 0.0, 0.0, 0.0) and todo[3][3] == pytest.approx(0.02)
    target = Target.from_config({"name": "t", "robot": "littledog", "map_error": [0.0, 0.0, 0.01, 0.0],
                                 "members": {"a": {}, "b": {"map_error": [0.03, 0, 0, 0]}}})
    cond = target.with_perception(map_error=(0.02, 0.0, 0.0, 0.0), scan_latency_s=0.04)
    assert [m.map_error for m in cond.members] == [(0.02, 0.0, 0.0, 0.0)] * 2 and cond.scan_latency_s == 0.04
    with pytest.raises(UserError, match="scan_latency_s"):
        Target.from_config({"name": "t", "scan_latency_s": -1})
