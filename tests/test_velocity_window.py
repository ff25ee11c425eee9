"""The tracking rewards' velocity averaged over the gait cycle (task.tracking_cycles)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from robots.errors import UserError
from robots.graph import load_robot
from transfer.env import LocomotionEnv
from transfer.tasks.velocity_window import VelocityWindow
from transfer.tasks.walk import WalkTask


def test_the_window_is_the_mean_of_the_last_steps_and_restarts_with_an_episode():
    rng = np.random.default_rng(0)
    window = VelocityWindow(3, steps=5, width=2)
    history: list[list[np.ndarray]] = [[], [], []]
    for t in range(23):
        if t == 11:
            window.reset(np.array([1]))
            history[1] = []
        v = rng.normal(size=(3, 2))
        for i in range(3):
            history[i].append(v[i])
        mean = window.push(v)
        for i in range(3):
            np.testing.assert_allclose(mean[i], np.mean(history[i][-5:], axis=0), atol=1e-12)


def test_one_cycle_removes_the_gait_oscillation():
    steps = 40
    window = VelocityWindow(1, steps=steps, width=1)
    t = np.arange(200)
    v = 0.1 + 0.08 * np.sin(2 * np.pi * t / steps) + 0.03 * np.cos(4 * np.pi * t / steps)  # a cycle and its harmonic
    means = np.array([window.push(np.array([[x]]))[0, 0] for x in v])
    np.testing.assert_allclose(means[steps - 1:], 0.1, atol=1e-12)


def crawl_env(tracking_cycles: float, n: int = 2) -> LocomotionEnv:
    task = WalkTask(gait_prior="terrain_crawl", height_scan=True, gait_actions=True, prior_level_gain=0.0,
                    command_vx_m_s=(0.1, 0.1), command_yaw_rad_s=(0.0, 0.0), tracking_cycles=tracking_cycles)
    return LocomotionEnv(load_robot("littledog"), task, n, seed=0, nthread=1)


def test_the_tracking_reward_compares_the_command_with_the_cycle_mean():
    env = crawl_env(1.0)
    assert env._velocity_window is not None
    steps = env._velocity_window.steps
    assert steps == round(env.prior.trot.period_s / env.dt)
    task = env.task
    for _ in range(steps + 30):
        env.step(torch.zeros(2, env.num_actions))
    window = env._velocity_window
    mean = window.sum / np.minimum(window.count, window.steps)[:, None]
    # the term the env paid on its last step is the kernel of the window's mean, not of the last velocity
    expected = task.rewards.tracking_lin_vel * np.exp(
        -((0.1 - mean[:, 0]) ** 2 + mean[:, 1] ** 2) / task.tracking_sigma_m_s**2)
    np.testing.assert_allclose(env.last_terms["tracking_lin_vel"], expected, rtol=1e-12)


def test_with_the_window_the_crawl_earns_more_for_its_own_swing_than_for_a_shuffle():
    earned = {}
    for lift in (-0.5, 0.0):  # half the prior's 4 cm swing, the prior's own
        env = crawl_env(1.0)
        action = torch.zeros(2, env.num_actions)
        action[:, -2] = lift
        total = 0.0
        for _ in range(int(6.0 / env.dt)):
            env.step(action)
            total += float(env.last_terms["tracking_lin_vel"].mean())
        earned[lift] = total
    assert earned[0.0] > earned[-0.5]


def test_the_window_needs_a_prior():
    with pytest.raises(UserError, match="task.tracking_cycles=1: the window is in cycles of the gait prior"):
        WalkTask(gait_prior="none", tracking_cycles=1.0)
    with pytest.raises(UserError, match="tracking_cycles=-1"):
        WalkTask(tracking_cycles=-1.0)
