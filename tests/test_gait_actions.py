"""Gait actions: the policy sets the trot prior's swing height and stride, within the leg's reach."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
import torch

from policies.export import observation_layout
from robots.errors import UserError
from robots.graph import load_robot
from robots.legs import leg_fk, leg_ik
from transfer.env import LocomotionEnv
from transfer.tasks.gait_prior import TrotPrior
from transfer.tasks.walk import WalkTask


@pytest.fixture(scope="module")
def prior():
    graph = load_robot("littledog")
    return TrotPrior.build(graph, graph.compile())


def test_zero_keeps_the_prior_and_the_ends_reach_the_knee_limit_and_a_shuffle(prior):
    lift, stride = prior.gait(np.array([[0.0, 0.0], [1.0, 1.0], [-1.0, -1.0], [5.0, -5.0]]))
    np.testing.assert_allclose(lift, [1.0, prior.max_lift_factor, 0.0, prior.max_lift_factor])
    np.testing.assert_allclose(stride, [1.0, 2.0, 0.0, 0.0])
    # LittleDog's highest swing is 8 cm, and its knee can bend that far
    top = prior.max_lift_factor * prior.trot.gait.step_height_m
    assert top == pytest.approx(0.08, abs=0.002)
    legs = prior.trot.legs
    foot = prior.trot._foot0.copy()
    foot[:, 2] += top
    q = leg_ik(foot[None], legs)[0]
    np.testing.assert_allclose(leg_fk(q, legs), foot, atol=1e-9)
    model = load_robot("littledog").compile()
    knee = model.jnt_range[model.joint(legs.joints[0][2]).id]
    assert knee[0] <= q[0, 2] <= knee[1]


def test_min_lift_is_the_lowest_swing_and_a_bad_value_is_one_line():
    graph = load_robot("littledog")
    model = graph.compile()
    a = np.array([[-1.0, 0.0], [-0.5, 0.0], [0.0, 0.0], [1.0, 0.0]])
    for floor in (0.0, 0.5, 1.0):
        lift, _ = WalkTask(gait_actions=True, min_lift=floor).prior(graph, model).gait(a)
        np.testing.assert_allclose(lift[:3], [floor, 0.5 * (1.0 + floor), 1.0])
        assert lift[3] > 1.0
    with pytest.raises(UserError, match="task.min_lift=1.5 must be in"):
        WalkTask(gait_actions=True, min_lift=1.5)


def test_min_stride_is_the_shortest_stride_and_a_bad_value_is_one_line():
    graph = load_robot("littledog")
    model = graph.compile()
    a = np.array([[0.0, -1.0], [0.0, -0.5], [0.0, 0.0], [0.0, 1.0]])
    for floor in (0.0, 0.5, 1.0):
        _, stride = WalkTask(gait_actions=True, min_stride=floor).prior(graph, model).gait(a)
        np.testing.assert_allclose(stride, [floor, 0.5 * (1.0 + floor), 1.0, 2.0])
    with pytest.raises(UserError, match="task.min_stride=-0.1 must be in"):
        WalkTask(gait_actions=True, min_stride=-0.1)


def test_prior_speed_scale_strides_for_the_scaled_command_and_a_bad_value_is_one_line():
    graph = load_robot("littledog")
    model = graph.compile()
    fast = WalkTask(gait_prior="crawl", prior_speed_scale=1.2).prior(graph, model)
    plain = WalkTask(gait_prior="crawl").prior(graph, model)
    qpos = np.tile(model.qpos0, (3, 1))
    time_s = np.array([0.3, 0.55, 0.8])
    command = np.array([[0.05, 0.0], [0.10, 0.0], [0.12, 0.0]])
    np.testing.assert_allclose(fast.ctrl(time_s, qpos, command),
                               plain.ctrl(time_s, qpos, command * [[1.2, 1.0]]), atol=1e-12)
    assert not np.allclose(fast.ctrl(time_s, qpos, command), plain.ctrl(time_s, qpos, command))
    with pytest.raises(UserError, match="task.prior_speed_scale=0 must be > 0"):
        WalkTask(prior_speed_scale=0.0)


def test_gait_action_scale_stretches_the_output_and_a_bad_value_is_one_line():
    graph = load_robot("littledog")
    model = graph.compile()
    unit = WalkTask(gait_actions=True).prior(graph, model)
    third = WalkTask(gait_actions=True, gait_action_scale=1 / 3).prior(graph, model)
    out = np.array([[-3.0, -3.0], [-1.5, 0.6], [1.5, 1.5], [3.0, 3.0]])
    lift, stride = third.gait(out)
    lift_unit, _ = unit.gait(out / 3)
    np.testing.assert_allclose(lift, lift_unit)
    np.testing.assert_allclose(stride, [0.0, 1.2, 1.5, 2.0])
    assert lift[0] == pytest.approx(0.0) and lift[3] == pytest.approx(unit.max_lift_factor)
    # at scale 1 an output of 1.5 is clipped to the top; at 1/3 it is half way there
    assert unit.gait(out[2:3])[0][0] == pytest.approx(unit.max_lift_factor)
    assert 1.0 < lift[2] < unit.max_lift_factor
    with pytest.raises(UserError, match="task.gait_action_scale=0 must be > 0"):
        WalkTask(gait_actions=True, gait_action_scale=0.0)


def test_the_swing_foot_rises_by_the_lift_factor(prior):
    qpos = np.repeat(load_robot("littledog").compile().key("nominal").qpos[None], 3, axis=0)
    t = np.full(3, 10.0 + 0.75 * prior.trot.period_s)  # the ramp done; mid-swing for half the legs
    cmd = np.tile([0.1, 0.0], (3, 1))
    heights = [prior.trot.foot_targets(t, qpos, None, lift)[..., 2] for lift in (None, np.full(3, 2.0), np.zeros(3))]
    base, double, none = heights
    swing = np.abs(base - none) > 1e-6
    assert swing.any() and not swing.all()
    np.testing.assert_allclose((double - none)[swing], 2 * (base - none)[swing])
    assert np.allclose(prior.ctrl(t, qpos, cmd, np.zeros((3, 2))), prior.ctrl(t, qpos, cmd))


def test_the_env_takes_two_more_actions_and_its_observation_matches_the_export_layout():
    graph = load_robot("littledog")
    env = LocomotionEnv(graph, WalkTask(gait_actions=True, height_scan=True), 2, seed=0, nthread=1)
    nu = env.sim.model.nu
    assert env.num_actions == nu + 2
    obs, *_ = env.step(torch.zeros(2, env.num_actions))
    layout = observation_layout(nu, env.num_actions, phase=True, scan_points=env.scan.size)
    assert layout[-1]["stop"] == obs["policy"].shape[1] == env._obs_width() + env.scan.size
    with pytest.raises(UserError, match="gait_prior=trot"):
        WalkTask(gait_actions=True, gait_prior="none")



def test_eval_rows_carry_the_swing_height_the_gait_actions_asked_for():
    from policies.controller import PolicyController
    from transfer.evaluate import evaluate
    from transfer.targets import Target

    graph = load_robot("littledog")
    target = Target.from_config({"name": "flat", "robot": "littledog", "duration_s": 0.2,
                                 "members": {"flat": {}, "also_flat": {}}})
    nu = graph.compile().nu

    def actor(lift_action):
        def act(obs):
            a = torch.zeros(len(obs["policy"]), nu + 2)
            a[:, nu] = lift_action
            a[:, nu + 1] = lift_action / 2  # the stride action: a factor 1 + a of the prior's stride
            return a
        act.eval = lambda: None
        return act

    for action, floor in ((1.0, 0.0), (-1.0, 1.0), (-0.5, 0.0)):
        task = WalkTask(gait_actions=True, min_lift=floor)

        def factory(g, model, task=task, action=action):
            return PolicyController(g, model, actor(action), task)

        rows = evaluate(graph, target, factory, "policy", episodes=2, seed=0, nthread=1)
        prior = task.prior(graph, graph.compile())
        expected = 100 * prior.gait(np.array([[action, 0.0]]))[0][0] * prior.trot.gait.step_height_m
        assert len(rows) == 4
        assert [r["swing_height_cm"] for r in rows] == pytest.approx([expected] * 4)
        assert [r["stride_factor"] for r in rows] == pytest.approx([1.0 + action / 2] * 4)
    assert expected == pytest.approx(1.25, abs=0.01)  # half LittleDog's 2.5 cm swing at -0.5, no floor


def test_foot_clearance_costs_a_moving_foot_below_its_target_only():
    from transfer.tasks.walk import WalkLayout, WalkRewards, proprio

    graph = load_robot("littledog")
    model = graph.compile()
    layout = WalkLayout.from_model(graph, model)
    task = WalkTask(rewards=WalkRewards(foot_clearance=-100.0), clearance_target_m=0.04)
    n, feet = 3, 4
    zeros = np.zeros((n, feet))
    clearance = np.array([[0.005] * feet, [0.05] * feet, [0.005] * feet])  # shuffling, lifted, shuffling
    speed = np.array([[0.3] * feet, [0.3] * feet, [0.0] * feet])            # moving, moving, standing
    nominal = model.key("nominal")
    pp = proprio(layout, np.repeat(nominal.qpos[None], n, 0), np.zeros((n, len(nominal.qvel))), np.zeros(n))
    args = (pp, layout, np.zeros((n, 2)), np.zeros((n, 14)), np.zeros((n, 14)), np.zeros((n, 12)), zeros,
            np.zeros(n, bool))
    _, terms = task.reward(*args, clearance, speed)
    expected = -100.0 * feet * (0.005 - 0.04) ** 2 * np.tanh(0.6)
    np.testing.assert_allclose(terms["foot_clearance"], [expected, 0.0, 0.0])
    _, off = WalkTask().reward(*args)  # the default weight 0 adds no term and needs no feet
    assert "foot_clearance" not in off


def test_the_env_measures_each_feet_clearance_and_horizontal_speed():
    graph = load_robot("littledog")
    from transfer.tasks.walk import WalkRewards

    env = LocomotionEnv(graph, WalkTask(rewards=WalkRewards(foot_clearance=-100.0)), 2, seed=0, nthread=1)
    env.step(torch.zeros(2, env.num_actions))
    xy0 = env._geom_xpos[:, env.layout.foot_geoms, :2].copy()
    env.step(torch.zeros(2, env.num_actions))
    xy1 = env._geom_xpos[:, env.layout.foot_geoms, :2]
    np.testing.assert_allclose(env._foot_speed, np.linalg.norm(xy1 - xy0, axis=2) / env.dt, atol=1e-9)
    z = env._geom_xpos[:, env.layout.foot_geoms, 2]
    np.testing.assert_allclose(env._clearance, z - env.layout.foot_radius[None], atol=1e-9)  # flat ground at 0
    assert "foot_clearance" in env._episode_sums


def test_the_priors_levelling_follows_task_prior_level_gain():
    graph = load_robot("littledog")
    model = graph.compile()
    qpos = np.repeat(model.key("nominal").qpos[None], 2, axis=0)
    pitch = 0.2  # the second trunk pitched nose down about its y axis
    qpos[1, 3:7] = [np.cos(pitch / 2), 0.0, np.sin(pitch / 2), 0.0]
    t = np.full(2, 1.0)
    for gain in (1.0, 0.0):
        trot = WalkTask(prior_level_gain=gain).prior(graph, model).trot
        z = trot.foot_targets(t, qpos)[..., 2]
        shift = z[1] - z[0]  # what the pitch changes in each foot's height target
        if gain:  # levelling: the fore legs (hips lowered by the pitch) reach further down, the hind ones less
            fore = trot.legs.hip_pos[:, 0] > 0
            assert (shift[fore] < -0.01).all() and (shift[~fore] > 0.01).all()
        else:
            np.testing.assert_allclose(shift, 0.0, atol=1e-12)
    with pytest.raises(UserError, match="task.prior_level_gain=-1 must be >= 0"):
        WalkTask(prior_level_gain=-1.0)


def test_a_taller_prior_stance_raises_the_standing_trunk_and_the_height_reward_follows():
    graph = load_robot("littledog")
    heights, targets = [], []
    for scale in (1.0, 1.09):
        env = LocomotionEnv(graph, WalkTask(prior_stance_scale=scale), 2, seed=0, nthread=1)
        prior = env.prior
        assert prior.stance_rise_m == pytest.approx(0.09 * 0.1238 if scale > 1 else 0.0, abs=2e-4)
        targets.append(env.layout.nominal_height)
        sim, n = env.sim, env.num_envs
        sim.reset()
        for _ in range(int(round(1.0 / sim.dt))):  # stand on the prior: no stride, no swing
            sim.step(prior.trot(sim.time, sim.qpos, sim.qvel, stride_scale=np.zeros(n), lift_scale=np.zeros(n)))
        heights.append(float(sim.qpos[:, env.layout.base_qpos + 2].mean()))
    rise = 0.09 * 0.1238
    assert targets[1] - targets[0] == pytest.approx(rise, abs=2e-4)
    assert heights[1] - heights[0] == pytest.approx(rise, abs=0.003)  # the trunk stands that much higher


def test_a_stance_beyond_the_legs_reach_is_one_line():
    graph = load_robot("littledog")
    model = graph.compile()
    with pytest.raises(UserError, match=r"task.prior_stance_scale: stance_scale=1.3: use one in \(0, 1.16\]"):
        WalkTask(prior_stance_scale=1.3).prior(graph, model)
    with pytest.raises(UserError, match="task.prior_stance_scale=0 must be > 0"):
        WalkTask(prior_stance_scale=0.0)


def test_held_gait_actions_change_only_at_a_half_cycle_and_a_new_episode_starts_over():
    from transfer.tasks.gait_prior import GaitHold

    hold = GaitHold(period_s=0.3)
    lift, stride, before = hold(np.zeros(2), np.array([2.0, 0.5]), np.array([1.5, 1.0]))
    np.testing.assert_allclose([lift, stride, before], [[2.0, 0.5], [1.5, 1.0], [1.5, 1.0]])
    # within the first half-cycle new actions are ignored
    lift, stride, _ = hold(np.full(2, 0.14), np.array([0.0, 3.0]), np.array([0.2, 2.0]))
    np.testing.assert_allclose([lift, stride], [[2.0, 0.5], [1.5, 1.0]])
    # at the boundary (one env there, one not yet) the new half-cycle reads them, keeping the stride before
    lift, stride, before = hold(np.array([0.15, 0.149]), np.array([0.0, 3.0]), np.array([0.2, 2.0]))
    np.testing.assert_allclose([lift, stride, before], [[0.0, 0.5], [0.2, 1.0], [1.5, 1.0]])
    # env 0's time runs back: a new episode, whose stride before is its first
    lift, stride, before = hold(np.array([0.0, 0.16]), np.array([1.0, 1.0]), np.array([0.7, 0.9]))
    np.testing.assert_allclose([lift, stride, before], [[1.0, 1.0], [0.7, 0.9], [0.7, 1.0]])


class FlatMap:
    """A constructed map with no relief (each row one environment)."""

    def ground_height_rows(self, x, y, ids=None):
        return np.zeros(np.shape(x))


@pytest.mark.parametrize("terrain", [False, True])
def test_a_held_stride_moves_the_feet_without_a_jump_and_the_swing_lands_where_it_was_asked(terrain):
    graph = load_robot("littledog")
    model = graph.compile()
    prior = WalkTask(gait_actions=True, gait_hold=True,
                     gait_prior="terrain_trot" if terrain else "trot").prior(graph, model)
    prior.attach(FlatMap())
    qpos, qvel = model.key("nominal").qpos[None].copy(), np.zeros((1, model.nv))
    cmd = np.array([[prior.nominal_speed_m_s, 0.0]])  # a command scale of 1
    half, dt = 0.5 * prior.trot.period_s, 0.002
    strides = {0: 0.0, 1: 1.0, 2: -0.5, 3: 0.0}  # stride actions per half-cycle, set again every step
    fore = []
    for t in np.arange(0.0, 4 * half - 1e-9, dt):
        a = np.array([[0.0, strides[int(t / half + 1e-9)]]])
        prior.ctrl(np.array([t]), qpos, cmd, a, qvel)
        h = prior.hold
        fore.append(prior.trot.plan(np.array([t]), qpos, qvel, h.stride, h.lift, h.stride_before)[0, :, 0])
    fore = np.array(fore)  # (T, legs) the fore targets the set-points were made of
    L = prior.trot.gait.step_length_m
    # no jump anywhere: a step moves a foot at most as fast as the longest swing does
    assert np.abs(np.diff(fore, axis=0)).max() < 2.0 * L * np.pi / 2 * dt / half
    # at each half-cycle's end the feet stand at -+ half of that half-cycle's stride
    for k, factor in strides.items():
        end = int(round((k + 1) * half / dt)) - 1
        np.testing.assert_allclose(np.abs(fore[end]), 0.5 * L * (1.0 + factor), atol=0.03 * L)
    if terrain:  # the footholds are sought where the held swing lands: the mean of its two strides
        span = prior.trot._swing_span(np.array([2.0]), np.array([1.0]))
        np.testing.assert_allclose(span, [[1.5 * L]])
        assert prior.trot._swing_span(np.array([2.0]), None) == L  # a per-step stride: the trot's own


def test_training_logs_the_swing_height_and_stride_the_gait_actions_asked_for():
    graph = load_robot("littledog")
    env = LocomotionEnv(graph, WalkTask(gait_actions=True, episode_s=0.2), 2, seed=0, nthread=1)
    action = torch.zeros(2, env.num_actions)
    action[:, -2:] = torch.tensor([[0.5, -0.5], [-0.5, 0.5]])
    logs = []
    for _ in range(int(round(0.2 / env.dt))):
        _, _, _, extras = env.step(action)
        logs.append(extras["log"])
    ended = [log for log in logs if "/gait/swing_height_cm" in log]
    assert len(ended) == 1  # both episodes time out at the same step
    expected = env.prior.asked(action[:, -2:].numpy())
    assert ended[0]["/gait/swing_height_cm"] == pytest.approx(100 * expected[:, 0].mean())
    assert ended[0]["/gait/stride_factor"] == pytest.approx(expected[:, 1].mean())


def test_the_exploration_std_splits_the_joint_offsets_from_the_gait_actions():
    import torch
    from rsl_rl.modules.distribution import GaussianDistribution

    from policies.exploration import exploration_std

    actor = SimpleNamespace(distribution=GaussianDistribution(14, init_std=0.5))
    with torch.no_grad():
        actor.distribution.std_param[:] = torch.tensor([0.2] * 6 + [0.4] * 6 + [0.9, 1e-9])
    got = exploration_std(actor, gait_actions=2)
    assert got == pytest.approx({"joint_std": 0.3, "swing_std": 0.9, "stride_std": 1e-6})  # clamped as it samples
    logstd = SimpleNamespace(distribution=GaussianDistribution(3, init_std=0.5, std_type="log"))
    assert exploration_std(logstd) == pytest.approx({"joint_std": 0.5})
    assert exploration_std(SimpleNamespace()) == {}  # no std of its own (a student)
