"""The trot on a known map: terrain-following feet, level footholds, swings over the ground ahead."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from robots.errors import UserError
from robots.graph import load_robot
from transfer.controllers.terrain_trot import FOOTHOLD_LEVEL_M, FOOTHOLD_MARGIN_M, TerrainTrotController
from transfer.controllers.trot import TrotController, TrotGait
from transfer.env import LocomotionEnv
from transfer.tasks.walk import WalkTask

STEP_X_M, STEP_M = 0.12, 0.04


class StepMap:
    """A constructed map: flat ground, a 4 cm step up at x = STEP_X_M (each row one environment)."""

    def __init__(self, step_x: float = STEP_X_M):
        self.step_x = step_x
        self.calls = 0

    def ground_height_rows(self, x, y, ids=None):
        self.calls += 1
        return np.where(np.asarray(x) >= self.step_x, STEP_M, 0.0)


@pytest.fixture(scope="module")
def robot():
    graph = load_robot("littledog")
    model = graph.compile()
    return graph, model


def nominal(model, n):
    return np.repeat(model.key("nominal").qpos[None], n, axis=0), np.zeros((n, model.nv))


def test_on_flat_ground_it_is_the_trot(robot):
    graph, model = robot
    qpos, qvel = nominal(model, 3)
    gait = TrotGait(speed_gain=1.0, placement_gain=1.0)
    trot, terrain = TrotController(graph, model, gait), TerrainTrotController(graph, model, gait)
    terrain.attach(StepMap(step_x=1e3))
    for t in (0.05, 0.4, 1.23, 2.0):
        time_s = np.full(3, t)
        np.testing.assert_allclose(terrain(time_s, qpos, qvel), trot(time_s, qpos, qvel), atol=1e-12)


def test_without_a_map_it_says_how_to_give_one(robot):
    graph, model = robot
    qpos, qvel = nominal(model, 1)
    with pytest.raises(UserError, match="needs the map"):
        TerrainTrotController(graph, model)(np.zeros(1), qpos, qvel)


def test_a_swing_foot_rises_over_the_step_ahead_and_a_stance_foot_stays(robot):
    graph, model = robot
    trot = TerrainTrotController(graph, model)
    front = [i for i, p in enumerate(trot.legs.hip_pos) if p[0] > 0]
    qpos, qvel = nominal(model, 1)
    # the step starts just ahead of the front feet, within a swing's stride
    foot_x = qpos[0, 0] + trot.legs.hip_pos[front, 0].mean() + trot._foot0[front, 0].mean()
    trot.attach(StepMap(step_x=foot_x + 0.015))
    g = trot.gait
    swing_t = (g.duty + 0.3 * (1.0 - g.duty) - trot._phase) * g.period_s  # each leg 30 % into its swing
    for k in front:
        t = np.array([np.mod(swing_t[k], g.period_s) + 10 * g.period_s])
        targets = TrotController.plan(trot, t, qpos, qvel)
        offsets = trot.terrain_offsets(t, qpos, targets)[0]
        phase = np.mod(t[0] / g.period_s + trot._phase, 1.0)
        swinging = phase >= g.duty
        assert swinging[k]
        # over the step (4 cm above the ground under all feet) plus the clearance, at 30 % of the swing
        assert offsets[k] == pytest.approx(STEP_M + trot.clearance_m * np.sin(np.pi * 0.3), abs=1e-9)
        assert np.allclose(offsets[~swinging], 0.0)  # the stance feet stand on the flat part


def test_a_foothold_on_an_edge_moves_to_level_ground(robot):
    graph, model = robot
    trot = TerrainTrotController(graph, model)
    qpos, qvel = nominal(model, 1)
    g = trot.gait
    k = 0
    # just before leg k lifts off, then just after: it picks its foothold at lift-off
    t0 = (g.duty - trot._phase[k]) * g.period_s % g.period_s + 10 * g.period_s
    before, after = np.array([t0 - 0.002]), np.array([t0 + 0.002])
    targets = TrotController.plan(trot, after, qpos, qvel)
    land_x = qpos[0, 0] + trot.legs.hip_pos[k, 0] + targets[0, k, 0] + g.step_length_m
    for step_x, moves in ((land_x + 1e3, False), (land_x, True)):
        trot.attach(StepMap(step_x=step_x))
        trot.plan(before, qpos, qvel)
        trot.plan(after, qpos, qvel)
        shift = trot._shift[0, k]
        assert (shift != 0.0) == moves
        r = trot._radius[k] + FOOTHOLD_MARGIN_M
        spot = land_x + shift
        ground = np.where(np.array([spot - r, spot + r]) >= step_x, STEP_M, 0.0)
        assert np.ptp(ground) < FOOTHOLD_LEVEL_M  # the whole footprint on one side of the edge
        trot.reset(np.array([0]))
        assert trot._shift[0, k] == 0.0


def test_a_map_error_moves_the_ground_it_reads(robot):
    graph, model = robot
    trot = TerrainTrotController(graph, model)
    qpos, qvel = nominal(model, 1)
    targets = TrotController.plan(trot, np.array([1.0]), qpos, qvel)
    foot_x = qpos[0, 0] + trot.legs.hip_pos[:, 0] + targets[0, :, 0]
    edge = float(foot_x.max()) - 0.03  # under the front feet only
    trot.attach(StepMap(step_x=edge))
    raised = trot.terrain_offsets(np.array([1.0]), qpos, targets)[0]
    trot.map_error = np.array([[0.1, 0.0, 0.02, 0.0]])  # the map 10 cm ahead: the edge is no longer under a foot
    moved = trot.terrain_offsets(np.array([1.0]), qpos, targets)[0]
    assert np.ptp(raised) > 0.03 and np.allclose(moved, 0.0)


def test_the_env_walks_it_as_the_prior_and_resets_its_footholds():
    from transfer.terrain import TerrainSpec

    graph = load_robot("littledog")
    task = WalkTask(gait_prior="terrain_trot", height_scan=True)
    env = LocomotionEnv(graph, task, 2, seed=0, nthread=1, terrain=[TerrainSpec(kind="steps", height_cm=4.0, seed=3)] * 2)
    assert env.prior is not None and env.prior.reads_map
    for _ in range(40):
        env.step(torch.zeros(2, env.num_actions))
    trot = env.prior.trot
    assert isinstance(trot, TerrainTrotController) and trot._sim is env.sim
    assert trot._shift is not None
    trot._shift[:] = 0.01
    env._reset_envs(np.array([1]))
    assert np.all(trot._shift[1] == 0.0) and np.all(trot._shift[0] == 0.01)
    with pytest.raises(UserError, match="terrain_trot"):
        WalkTask(gait_prior="terrain")


def test_the_scripted_configs_trot_does_not_level(robot):
    from pathlib import Path

    from hydra import compose, initialize_config_dir
    from hydra.utils import instantiate

    graph, model = robot
    configs = Path(__file__).resolve().parents[1] / "configs"
    with initialize_config_dir(config_dir=str(configs), version_base=None):
        cfg = compose("eval", overrides=["controller=terrain_trot"]).controller
    trot = instantiate(cfg, graph=graph, model=model)
    assert isinstance(trot, TerrainTrotController)
    qpos, _ = nominal(model, 2)
    qpos[1, 3:7] = [np.cos(0.1), 0.0, np.sin(0.1), 0.0]  # the second trunk pitched 0.2 rad
    z = trot.foot_targets(np.ones(2), qpos)[..., 2]
    np.testing.assert_allclose(z[1], z[0], atol=1e-12)


class GapMap:
    """Flat ground with a gap whose level floor lies `depth` below, from x = start for width (far_rim False:
    a drop that goes on, a step down)."""

    def __init__(self, start: float, width: float, depth: float = 0.064, far_rim: bool = True):
        self.start, self.width, self.depth, self.far_rim = start, width, depth, far_rim

    def ground_height_rows(self, x, y, ids=None):
        x = np.asarray(x, dtype=float)
        inside = (x >= self.start) & ((x < self.start + self.width) | (not self.far_rim))
        return np.where(inside, -self.depth, 0.0)


def test_a_foothold_in_a_gap_moves_onto_its_rim_and_one_down_a_step_stays(robot):
    graph, model = robot
    qpos, qvel = nominal(model, 1)
    ground, shift = {}, {}
    for check in (False, True):
        for far_rim in (True, False):
            trot = TerrainTrotController(graph, model, hole_check=check)
            g, k, leg = trot.gait, 0, trot.legs.leg_length_m
            t0 = (g.duty - trot._phase[k]) * g.period_s % g.period_s + 10 * g.period_s
            before, after = np.array([t0 - 0.002]), np.array([t0 + 0.002])
            targets = TrotController.plan(trot, after, qpos, qvel)
            land_x = qpos[0, 0] + trot.legs.hip_pos[k, 0] + targets[0, k, 0] + g.step_length_m
            # only the farthest shift back (0.3 leg lengths) keeps the footprint on the near rim
            start = land_x - 0.3 * leg + trot._radius[k] + FOOTHOLD_MARGIN_M + 0.002
            board = GapMap(start, width=1.0 * leg, far_rim=far_rim)
            trot.attach(board)
            trot.plan(before, qpos, qvel)
            trot.plan(after, qpos, qvel)
            shift[check, far_rim] = trot._shift[0, k]
            ground[check, far_rim] = board.ground_height_rows(np.array([land_x + shift[check, far_rim]]), None)[0]
    assert ground[False, True] == -0.064  # the gap's level floor is a foothold to the trot
    assert ground[True, True] == 0.0  # with the check the foot lands on the near rim
    assert shift[True, True] == pytest.approx(-0.3 * trot.legs.leg_length_m)
    assert shift[True, False] == shift[False, False]  # down a step with no far rim: the same foothold
