"""The one fall rule measures the base's height over the ground under the feet, not under the base."""

from __future__ import annotations

import numpy as np

from robots.graph import load_robot
from transfer.episodes import EpisodeLog, run_episode, summarize
from transfer.sim import Sim
from transfer.tasks.walk import WalkLayout
from transfer.terrain import TerrainSpec, generate, grid

BARRIER = TerrainSpec(kind="barrier", height_cm=8.0, seed=3)


def _barrier_x() -> float:
    x, _ = grid(BARRIER)
    heights = generate(BARRIER)
    return float(x[heights > 0.05].mean())


def _over_the_barrier(sim, ids, rng) -> None:
    sim.qpos[ids, 0] = _barrier_x()  # the base straddles the bar, the feet on the floor before and after it


def test_a_robot_standing_astride_a_barrier_has_not_fallen():
    graph = load_robot("littledog")
    sim = Sim(graph, 1, terrain=[BARRIER], nthread=1, reset_hooks=[_over_the_barrier])
    ctrl = WalkLayout.from_model(graph, sim.model).nominal_ctrl
    ep = run_episode(sim, lambda t, q, v: ctrl, 0.5)
    under_base = sim.ground_height(ep.base_pos[..., 0], ep.base_pos[..., 1])
    # the bar is under the base, its top closer to the base than the fall height ...
    assert np.all(under_base > 0.07)
    assert np.all(ep.base_pos[..., 2] - under_base < graph.meta.fall_height)
    # ... but the feet stand on the floor, and the robot is upright: no fall
    np.testing.assert_allclose(ep.ground_z, 0.0, atol=1e-9)
    m = summarize(ep)
    assert not m["fell"][0]


def test_a_base_low_over_the_ground_under_its_feet_is_a_fall():
    t = np.arange(4) * 0.02
    base = np.zeros((4, 2, 3))
    base[:, 0, 2] = 0.12                                 # environment 0: 12 cm over the floor at 0
    base[:, 1, 2] = [0.16, 0.16, 0.12, 0.12]             # environment 1 sinks to 4 cm over its floor at 8 cm
    ground = np.stack([np.zeros(4), np.full(4, 0.08)], axis=1)
    ep = EpisodeLog(t, base, np.ones((4, 2)), np.zeros((4, 2)), 0.067, np.zeros((4, 2), bool), ground)
    m = summarize(ep)
    assert m["fell"].tolist() == [False, True]
    np.testing.assert_allclose(m["time_to_fall_s"][1], 0.06)


def test_training_ends_no_episode_of_a_robot_standing_astride_a_barrier():
    import torch

    from transfer.env import LocomotionEnv
    from transfer.tasks.walk import WalkTask

    graph = load_robot("littledog")
    env = LocomotionEnv(graph, WalkTask(gait_prior="none", command_vx_m_s=(0.0, 0.0)), num_envs=2,
                        terrain=[BARRIER, BARRIER], nthread=1, reset_hooks=(_over_the_barrier,))
    base_z = env.sim.qpos[:, 2].copy()
    under_base = env.sim.ground_height(env.sim.qpos[None, :, 0], env.sim.qpos[None, :, 1])[0]
    assert np.all(base_z - under_base < graph.meta.fall_height)  # the rule under the base would end them
    for _ in range(10):
        _, _, dones, _ = env.step(torch.zeros(2, env.num_actions))
        assert not dones.any()
