"""The height scan reads the terrain as MuJoCo collides with it, on a grid that turns with the base."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from robots.graph import load_robot
from robots.legs import Legs
from transfer.height_scan import ANYMAL_LEG_M, HeightScan, ScanGrid
from transfer.sim import Sim
from transfer.terrain import KINDS, TerrainSpec


def _scan(graph) -> HeightScan:
    leg = Legs.from_model(graph, graph.compile()).leg_length_m
    return HeightScan(ScanGrid.for_leg(leg), leg, graph.meta.base_height_m)


def _ray_heights(sim: Sim, env: int, pts: np.ndarray) -> np.ndarray:
    """MuJoCo's own contact height: a ray straight down onto the terrain geom at each point."""
    model, data = sim.data(env)
    geom = model.geom("terrain").id
    out = np.empty(len(pts))
    for i, (x, y) in enumerate(pts):
        if model.geom_type[geom] == mujoco.mjtGeom.mjGEOM_PLANE:
            out[i] = 0.0
            continue
        dist = mujoco.mj_rayHfield(model, data, geom, np.array([x, y, 2.0]), np.array([0.0, 0.0, -1.0]))
        assert dist >= 0, (x, y)
        out[i] = 2.0 - dist
    return out


@pytest.mark.parametrize("kind", KINDS)
def test_the_scan_matches_a_ray_cast_onto_every_board_class(kind):
    graph = load_robot("littledog")
    # two boards of one class: the stacked, vectorized lookup of every environment's board
    boards = [TerrainSpec(kind, 10.5, seed=3), TerrainSpec(kind, 6.4, seed=1000)]
    sim = Sim(graph, num_envs=2, nthread=1, terrain=boards)
    scan = _scan(graph)
    rng = np.random.default_rng(0)
    seen = []
    for _ in range(6):  # random poses over the board's course
        base_xy = rng.uniform([-0.5, -0.7], [1.7, 0.7], size=(2, 2))  # the grid on the 4 x 2 m board
        yaw = rng.uniform(-np.pi, np.pi, size=2)
        heights = scan.heights(sim, base_xy, yaw)
        pts = scan.points(base_xy, yaw)
        for env in range(2):
            np.testing.assert_allclose(heights[env], _ray_heights(sim, env, pts[env]), rtol=0, atol=1e-6)
        seen.append(heights)
    assert kind == "flat" or np.ptp(seen) > 0.005, "the boards were scanned, not a floor"


def test_the_grid_turns_with_the_base_and_sees_a_step_ahead_only():
    graph = load_robot("littledog")
    scan = _scan(graph)
    pts = scan.points(np.array([[0.3, -0.2]]), np.array([np.pi / 2]))[0]
    ahead = np.argmax(scan.grid.offsets[:, 0] + 1e-9 * scan.grid.offsets[:, 1] == scan.grid.offsets[:, 0].max())
    far = scan.grid.offsets[:, 0].max()
    # the first axis is the heading: at yaw 90 degrees it points along +y
    np.testing.assert_allclose(pts[:, 0] - 0.3, -scan.grid.offsets[:, 1], atol=1e-12)
    np.testing.assert_allclose(pts[:, 1] + 0.2, scan.grid.offsets[:, 0], atol=1e-12)
    assert pts[ahead, 1] == pytest.approx(-0.2 + far)
    # a board whose steps rise along +x: facing +x the front of the scan is higher ground
    # (negative values), facing -x the front looks down the steps
    sim = Sim(graph, num_envs=2, nthread=1, terrain=[TerrainSpec("slope", 12.0, seed=0)] * 2)
    base = np.array([[0.5, 0.0, graph.meta.base_height_m + 0.05]] * 2)
    values = scan.observe(sim, base, np.array([0.0, np.pi])).reshape(2, scan.grid.nx, scan.grid.ny)
    front, back = values[:, -1].mean(axis=1), values[:, 0].mean(axis=1)
    assert front[0] < back[0] and front[1] > back[1]


def test_the_grid_is_the_anchors_grid_scaled_by_the_leg():
    anymal = ScanGrid.for_leg(ANYMAL_LEG_M)
    assert (anymal.nx, anymal.ny, anymal.size) == (17, 11, 187)
    assert anymal.spacing_m == pytest.approx(0.1)
    half = ScanGrid.for_leg(ANYMAL_LEG_M / 2)
    assert half.spacing_m == pytest.approx(0.05)
    np.testing.assert_allclose(np.abs(half.offsets).max(axis=0), [0.4, 0.25])
    dog = _scan(load_robot("littledog")).grid
    assert dog.spacing_m == pytest.approx(0.1 * 0.15 / ANYMAL_LEG_M)


def test_a_map_error_displaces_what_the_scan_reads():
    graph = load_robot("littledog")
    scan = _scan(graph)
    sim = Sim(graph, num_envs=2, nthread=1, terrain=[TerrainSpec("rocks", 10.5, seed=4)] * 2)
    base_xy, yaw = np.array([[0.2, 0.1], [0.2, 0.1]]), np.array([0.3, 0.3])
    error = np.array([[0.03, -0.02, 0.01, 0.0], [0.0, 0.0, 0.0, 0.0]])
    shifted = scan.heights(sim, base_xy, yaw, error)
    # the map shows the terrain 3 cm back and 2 cm to the left of the truth, 1 cm higher
    truth = scan.heights(sim, base_xy - error[:, :2], yaw)
    np.testing.assert_allclose(shifted[0], truth[0] + 0.01, atol=1e-12)
    np.testing.assert_allclose(shifted[1], scan.heights(sim, base_xy, yaw)[1], atol=1e-12)


@pytest.mark.parametrize("resolutions", [(0.02, 0.02), (0.02, 0.03)])  # one grid: one indexed read; two: per board
def test_rows_of_some_environments_read_those_environments_boards(resolutions):
    graph = load_robot("littledog")
    boards = [TerrainSpec("steps", 8.0, seed=s, resolution_m=r) for s, r in zip((1, 2), resolutions)]
    sim = Sim(graph, num_envs=3, nthread=1, terrain=[boards[0], boards[1], TerrainSpec("flat", 0.0, seed=0)])
    rng = np.random.default_rng(1)
    x, y = rng.uniform(-1.5, 1.5, (3, 40)), rng.uniform(-0.8, 0.8, (3, 40))
    every = sim.ground_height_rows(x, y)
    assert np.ptp(every[0]) > 0.01 and not np.allclose(every[0], every[1]) and np.all(every[2] == 0.0)
    ids = np.array([2, 0])
    np.testing.assert_array_equal(sim.ground_height_rows(x[ids], y[ids], ids), every[ids])
