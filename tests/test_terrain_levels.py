"""The per-environment terrain curriculum: rows, promotion and demotion, boards moved in the Sim, crossing."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from robots.errors import UserError
from robots.graph import load_robot
from transfer.dr import DR, LevelState, TerrainLevels, build_dr
from transfer.env import LocomotionEnv
from transfer.sim import Sim
from transfer.tasks.walk import WalkTask
from transfer.terrain import TerrainSpec, generate, height_at

TERM = TerrainLevels(classes=["steps", "gap"], heights_cm=(2.0, 11.0), levels=4, boards_per_level=3,
                     size_m=(2.5, 2.0), max_start_level=1)


def test_rows_rise_per_class_and_boards_are_training_seeds():
    boards = TERM.boards()
    assert len(boards) == 2 * 4 * 3
    np.testing.assert_allclose(TERM.level_heights_cm, [2.0, 5.0, 8.0, 11.0])
    for c, kind in enumerate(TERM.classes):
        for level, h in enumerate(TERM.level_heights_cm):
            for v in range(3):
                b = boards[int(TERM.board_index(c, level, v))]
                assert (b.kind, b.height_cm, b.size_m) == (kind, pytest.approx(h), (2.5, 2.0))
                assert 0 <= b.seed <= 99
    assert TERM.boards() == boards  # drawn once from the config: the same pool in every run


def test_promotion_demotion_and_the_top_row_on_a_constructed_case():
    state = LevelState(TERM, num_envs=6, rng=np.random.default_rng(0))
    state.level[:] = [2, 2, 2, 0, 3, 3]
    half_board = 0.5 * 2.5
    walked = np.array([half_board + 0.01, 0.2, 0.6, 0.0, half_board + 0.5, 0.1])
    commanded = np.array([1.0, 1.0, 1.0, 1.0, 1.0, 0.1])  # env 5: asked for little, walked all of it
    ids = np.arange(6)
    state.update(ids, walked, commanded, np.random.default_rng(1))
    # 0: past half the board -> up; 1: under half the commanded 1 m -> down; 2: in between -> stays;
    # 3: demoted at row 0 -> stays at 0; 5: walked what it was asked -> stays
    assert list(state.level[[0, 1, 2, 3, 5]]) == [3, 1, 2, 0, 3]
    assert 0 <= state.level[4] < TERM.levels  # solved the top row: sent to a random row
    report = state.report()
    steps, gap = report["success"]["steps"], report["success"]["gap"]  # classes dealt round-robin
    assert steps == {"8": [2, 0.5], "11": [1, 1.0]}  # envs 0 (up) and 2 at 8 cm, env 4 (up) at 11 cm
    assert gap == {"8": [1, 0.0], "2": [1, 0.0], "11": [1, 0.0]}  # envs 1, 3, 5
    assert sum(sum(v[0] for v in rows.values()) for rows in report["success"].values()) == 6
    assert state.report()["success"] == {"steps": {}, "gap": {}}  # the window restarts


def test_a_high_row_is_promoted_only_past_half_its_board():
    state = LevelState(TERM, num_envs=2, rng=np.random.default_rng(0))
    state.level[:] = [1, 1]
    state.update(np.arange(2), np.array([1.24, 1.26]), np.array([0.0, 0.0]), np.random.default_rng(0))
    assert list(state.level) == [1, 2]


def test_with_promote_fraction_null_only_a_crossing_is_promoted():
    term = dataclasses.replace(TERM, promote_fraction=None)
    cross = term.boards()[0].cross_distance_m
    assert term.promote_m == cross == pytest.approx(2.5 - 0.5 - 0.1)  # start 0.5 m in, 10 cm before the far edge
    state = LevelState(term, num_envs=3, rng=np.random.default_rng(0))
    state.level[:] = 1
    walked = np.array([0.5 * 2.5 + 0.1, cross - 0.01, cross])  # past half the board, short of crossing, crossed
    state.update(np.arange(3), walked, np.zeros(3), np.random.default_rng(0))
    assert list(state.level) == [1, 1, 2]
    assert "on crossing the board" in term.describe(None, "trunk")["summary"]


def test_bad_levels_are_one_line_errors():
    with pytest.raises(UserError, match="has no difficulty"):
        TerrainLevels(classes=["flat"])
    with pytest.raises(UserError, match="unknown|valid"):
        TerrainLevels(classes=["stepz"])
    with pytest.raises(UserError, match="promote_fraction"):
        TerrainLevels(classes=["steps"], promote_fraction=0.0)
    with pytest.raises(UserError, match="max_start_level"):
        TerrainLevels(classes=["steps"], levels=3, max_start_level=3)
    with pytest.raises(UserError, match="second terrain entry"):
        build_dr({"a": {"_target_": "transfer.dr.TerrainTerm", "classes": ["steps"], "heights_cm": [1, 2],
                        "seeds": [0, 1]},
                  "b": {"_target_": "transfer.dr.TerrainLevels", "classes": ["steps"]}})


def test_set_boards_moves_an_environment_to_another_board():
    graph = load_robot("littledog")
    a, b = TerrainSpec("steps", 4.0, seed=1, size_m=(2.5, 2.0)), TerrainSpec("gap", 9.0, seed=2, size_m=(2.5, 2.0))
    sim = Sim(graph, num_envs=2, nthread=1, terrain=[a, a])
    sim.add_boards([b])
    sim.set_boards(np.array([1]), [b])
    sim.reset()
    x = np.linspace(-1.0, 1.2, 40)
    y = np.full_like(x, 0.1)
    got = sim.ground_height_rows(np.stack([x, x]), np.stack([y, y]))
    np.testing.assert_allclose(got[0], height_at(generate(a), a, x, y), atol=1e-6)
    np.testing.assert_allclose(got[1], height_at(generate(b), b, x, y), atol=1e-6)
    model, _ = sim.data(1)  # the physics runs on the new board
    hf = model.hfield_data.reshape(model.hfield_nrow[0], model.hfield_ncol[0])
    assert np.ptp(hf) > 0 and not np.allclose(hf, sim.data(0)[0].hfield_data.reshape(hf.shape))
    assert sim.terrains == [a, b]


def _levels_env(num_envs: int = 4) -> LocomotionEnv:
    dr = DR({"terrain_levels": TerrainLevels(classes=["steps", "rocks"], levels=3, boards_per_level=1,
                                             max_start_level=0)})
    return LocomotionEnv(load_robot("littledog"), WalkTask(episode_s=20.0), num_envs, dr=dr, seed=0, nthread=1)


def test_an_episode_that_crosses_its_board_ends_as_a_time_out_and_is_promoted():
    env = _levels_env()
    assert list(env.levels.level) == [0, 0, 0, 0]
    b = env.layout.base_qpos
    env.sim.qpos[0, b] += env._cross_m + 0.01  # env 0 is past the far edge's line
    env.sim.batch.forward(np.arange(env.num_envs))
    _, _, dones, extras = env.step(torch.zeros(env.num_envs, env.num_actions))
    assert dones[0] == 1 and extras["time_outs"][0]
    assert env.levels.level[0] == 1 and env.sim.terrains[0].height_cm > env.sim.terrains[1].height_cm
    assert not dones[1:].any()


def test_a_resumed_curriculum_puts_every_environment_back_on_its_row_and_a_misfit_state_is_refused():
    env = _levels_env()
    env.levels.level[:] = [2, 1, 0, 2]
    state = env.levels.state_dict()
    fresh = _levels_env()
    assert list(fresh.levels.level) == [0, 0, 0, 0]
    fresh.restore_levels(state)
    assert list(fresh.levels.level) == [2, 1, 0, 2]
    pool = fresh._pool
    assert fresh.sim.terrains == [pool[i] for i in fresh.levels.board_ids()]
    assert fresh.sim.terrains[0].height_cm > fresh.sim.terrains[1].height_cm > fresh.sim.terrains[2].height_cm
    assert np.all(fresh._ep_len == 0)  # new episodes on the restored boards
    with pytest.raises(ValueError, match="level needs 4 values in \\[0, 3\\)"):
        fresh.restore_levels({**state, "level": [0, 1, 2, 3]})
    with pytest.raises(ValueError, match="cls needs 4 values"):
        fresh.restore_levels({**state, "cls": [0, 1]})
    assert list(fresh.levels.level) == [2, 1, 0, 2]  # a refused state changes nothing


def test_a_resumed_training_reads_the_curriculum_file_and_starts_anew_on_one_that_does_not_fit(tmp_path, caplog):
    from policies.training import LEVELS_FILE, _restore_levels
    from transfer.files import write_json

    env = _levels_env()
    env.levels.level[:] = [1, 2, 1, 0]
    write_json(tmp_path / LEVELS_FILE, env.levels.state_dict())
    resumed = _levels_env()
    _restore_levels(resumed, tmp_path)
    assert list(resumed.levels.level) == [1, 2, 1, 0]
    bigger = _levels_env(num_envs=6)  # a resume with another num_envs
    with caplog.at_level("WARNING"):
        _restore_levels(bigger, tmp_path)
    assert list(bigger.levels.level) == [0] * 6 and "starts anew" in caplog.text
