"""The crawl on the map: one foot in the air at a time, the body inside the other three's triangle."""

from __future__ import annotations

import numpy as np
import pytest

from robots.graph import load_robot
from transfer.controllers.terrain_crawl import TerrainCrawlController, inside_triangle
from transfer.controllers.terrain_trot import FOOTHOLD_MARGIN_M, TerrainTrotController
from transfer.controllers.trot import TrotController, TrotGait

GAIT = TrotGait(period_s=1.0, step_length_m=0.06, step_height_m=0.04)


class FlatMap:
    def ground_height_rows(self, x, y, ids=None):
        return np.zeros_like(np.asarray(x, dtype=float))


class WallMap:
    """Flat ground with a wall 3 cm thick and 6 cm tall from x = start (each row one environment)."""

    def __init__(self, start: float):
        self.start = start

    def ground_height_rows(self, x, y, ids=None):
        x = np.asarray(x, dtype=float)
        return np.where((x >= self.start) & (x < self.start + 0.03), 0.06, 0.0)


@pytest.fixture(scope="module")
def robot():
    graph = load_robot("littledog")
    return graph, graph.compile()


def nominal(model, n):
    return np.repeat(model.key("nominal").qpos[None], n, axis=0), np.zeros((n, model.nv))


def edge_margins(points: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Signed distances of points (..., 2) inside each edge line of a triangle (3, 2), (..., 3): > 0 inside."""
    out = []
    for e in range(3):
        a, b, c = tri[e], tri[(e + 1) % 3], tri[(e + 2) % 3]
        n = np.array([-(b - a)[1], (b - a)[0]]) / np.linalg.norm(b - a)
        n *= np.sign(np.dot(c - a, n))
        out.append((points - a) @ n)
    return np.stack(out, axis=-1)


def area(tri: np.ndarray) -> float:
    (x1, y1), (x2, y2) = tri[1] - tri[0], tri[2] - tri[0]
    return 0.5 * abs(x1 * y2 - x2 * y1)


def test_the_point_in_the_triangle_is_the_nearest_one_with_the_margin():
    rng = np.random.default_rng(0)
    tris = rng.uniform(-0.2, 0.2, (40, 3, 2))
    tris = tris[[area(t) > 0.005 for t in tris]]
    margin = 0.01
    got = inside_triangle(tris, margin)
    grid = np.stack(np.meshgrid(np.linspace(-0.2, 0.2, 401), np.linspace(-0.2, 0.2, 401)), axis=-1).reshape(-1, 2)
    for tri, p in zip(tris, got):
        if edge_margins(np.zeros(2), tri).min() >= margin:
            np.testing.assert_allclose(p, 0.0, atol=1e-12)  # already inside: the body stays
            continue
        feasible = edge_margins(grid, tri).min(axis=-1) >= margin
        if not feasible.any():  # too small for the margin: its incentre
            assert edge_margins(p, tri).min() > 0
            continue
        assert edge_margins(p, tri).min() == pytest.approx(margin, abs=1e-9)
        best = np.min(np.linalg.norm(grid[feasible], axis=1))
        assert np.linalg.norm(p) <= best + 1e-9  # no point of the grid with the margin is nearer


def test_one_foot_swings_at_a_time_in_the_lateral_sequence(robot):
    graph, model = robot
    crawl = TerrainCrawlController(graph, model, GAIT, shift_fraction=0.4)
    names = crawl.legs.names
    t = np.arange(0, 1000) / 1000.0 * crawl.gait.period_s + 10.0
    swing, _ = crawl._swing(t)
    assert swing.sum(axis=1).max() == 1
    order = [names[k] for k in np.flatnonzero(np.diff(swing.astype(int), axis=0) == 1) % len(names)]
    swinging = [names[int(np.flatnonzero(row)[0])] for row in swing[np.flatnonzero(np.diff(swing.any(axis=1).astype(int)) == 1) + 1]]
    assert swinging == ["HL_foot", "FL_foot", "HR_foot", "FR_foot"]
    assert len(order) == 4
    assert np.mean(~swing.any(axis=1)) == pytest.approx(0.4, abs=0.005)  # four feet down for 0.4 of each quarter
    assert crawl.gait.duty == pytest.approx(0.85)


@pytest.mark.parametrize("gain", [1.0, 0.0])
def test_the_body_stays_inside_the_support_triangle_while_a_foot_swings(robot, gain):
    graph, model = robot
    crawl = TerrainCrawlController(graph, model, GAIT, shift_gain=gain)
    crawl.attach(FlatMap())
    qpos, qvel = nominal(model, 1)
    worst = np.inf
    for t in np.arange(2.0, 3.0, 0.01):
        time_s = np.array([t])
        swing, _ = crawl._swing(time_s)
        if not swing.any():
            continue
        targets = crawl.plan(time_s, qpos, qvel)[0]
        feet = crawl.legs.hip_pos[:, :2] + targets[:, :2]  # where the feet are, seen from the body's centre
        worst = min(worst, edge_margins(np.zeros(2), feet[~swing[0]]).min())
    if gain:
        assert worst >= crawl.margin_m - 1e-9
    else:  # without the shift the centre sits on the diagonal of the support
        assert worst < 0.5 * crawl.margin_m


def test_it_walks_the_nominal_robot_on_flat_ground(robot):
    from transfer.episodes import run_episode, summarize
    from transfer.sim import Sim

    graph, model = robot
    sim = Sim(graph, 2, seed=0, nthread=1)
    crawl = TerrainCrawlController(graph, sim.model, GAIT)
    ep = run_episode(sim, crawl, 6.0)
    m = summarize(ep)
    no_slip = GAIT.step_length_m / (crawl.gait.duty * GAIT.period_s)
    assert not m["fell"].any()
    assert np.all(m["distance_m"] > 0.5 * no_slip * (6.0 - GAIT.ramp_s))
    assert ep.up_z.min() > np.cos(np.radians(10.0))  # quasi-static: the trunk stays within 10 degrees


def test_the_shin_check_moves_a_foothold_off_the_far_side_of_a_wall(robot):
    graph, model = robot
    qpos, qvel = nominal(model, 1)
    picks, spots = {}, {}
    for check in (False, True):
        trot = TerrainTrotController(graph, model, TrotGait(), shin_check=check)
        g = trot.gait
        k = 0  # a fore leg: its knee 4 cm behind the foot, 6 cm up
        t0 = (g.duty - trot._phase[k]) * g.period_s % g.period_s + 10 * g.period_s
        before, after = np.array([t0 - 0.002]), np.array([t0 + 0.002])
        targets = TrotController.plan(trot, after, qpos, qvel)
        land_x = qpos[0, 0] + trot.legs.hip_pos[k, 0] + targets[0, k, 0] + g.step_length_m
        wall = WallMap(start=land_x - trot._radius[k] - FOOTHOLD_MARGIN_M - 0.035)  # ends 0.5 cm behind its footprint
        trot.attach(wall)
        trot.plan(before, qpos, qvel)
        trot.plan(after, qpos, qvel)
        picks[check], spots[check] = trot._shift[0, k], land_x + trot._shift[0, k]
    assert picks[False] == 0.0  # level under the foot: the trot takes it
    assert picks[True] > 0.0  # the shin would rest on the wall: the foot lands further on
    knee_dx = abs(trot._shin[k, 0])
    assert spots[True] - knee_dx > wall.start + 0.03 - 1e-9  # the wall now lies behind the knee


def test_the_blind_crawl_ignores_the_map_the_crawl_reads(robot):
    graph, model = robot
    qpos, qvel = nominal(model, 1)
    times = np.arange(0.0, 3.0, 0.01)

    def plans(blind: bool, board) -> np.ndarray:
        crawl = TerrainCrawlController(graph, model, GAIT, blind=blind)
        if board is not None:
            crawl.attach(board)
        return np.stack([crawl.plan(np.array([t]), qpos, qvel) for t in times])

    crawl = TerrainCrawlController(graph, model, GAIT)
    wall = WallMap(start=qpos[0, 0] + crawl.legs.hip_pos[0, 0] + 0.02)  # just ahead of the fore feet
    seeing, flat = plans(False, wall), plans(False, FlatMap())
    assert np.abs(seeing - flat).max() > 0.02  # the crawl on the map lifts over the 6 cm wall
    np.testing.assert_array_equal(plans(True, wall), flat)  # the blind one steps as on level ground
    np.testing.assert_array_equal(plans(True, None), flat)  # and needs no map


def test_the_crawl_scales_with_the_leg():
    from transfer.controllers.terrain_crawl import CRAWL_GAIT, crawl_gait

    g = crawl_gait(0.30)  # legs twice LittleDog's
    assert g.step_length_m == pytest.approx(2 * CRAWL_GAIT.step_length_m)
    assert g.step_height_m == pytest.approx(2 * CRAWL_GAIT.step_height_m)
    assert g.period_s == pytest.approx(np.sqrt(2) * CRAWL_GAIT.period_s)
    assert crawl_gait(0.15) == CRAWL_GAIT


@pytest.mark.parametrize("prior", ["terrain_crawl", "crawl"])
def test_the_env_walks_the_crawl_as_its_prior(prior):
    import torch

    from transfer.env import LocomotionEnv
    from transfer.tasks.walk import WalkTask

    graph = load_robot("littledog")
    task = WalkTask(gait_prior=prior, height_scan=True, gait_actions=True, prior_level_gain=0.0,
                    command_vx_m_s=(0.1, 0.1))
    env = LocomotionEnv(graph, task, 2, seed=0, nthread=1)
    assert env.prior is not None and isinstance(env.prior.trot, TerrainCrawlController)
    assert env.prior.reads_map == (prior == "terrain_crawl") and env.prior.trot.blind == (prior == "crawl")
    x0 = env.sim.qpos[:, 0].copy()
    fell = np.zeros(2, bool)
    for _ in range(400):  # 4 s
        _, _, done, _ = env.step(torch.zeros(2, env.num_actions))
        fell |= done.numpy().astype(bool)
    speed = (env.sim.qpos[:, 0] - x0) / 4.0
    assert not fell.any()
    np.testing.assert_allclose(speed, 0.1, rtol=0.2)  # the stride is set for the commanded speed (CRAWL_WALK_FRACTION)



def test_a_held_crawl_swing_is_read_at_each_quarter_and_its_stride_every_step(robot):
    from transfer.tasks.walk import WalkTask

    graph, model = robot
    prior = WalkTask(gait_prior="terrain_crawl", gait_actions=True, gait_hold=True, prior_level_gain=0.0
                     ).prior(graph, model)
    prior.attach(FlatMap())
    qpos, qvel = nominal(model, 1)
    cmd = np.array([[prior.nominal_speed_m_s, 0.0]])
    quarter, dt = prior.trot.gait.period_s / 4, 0.01
    rng = np.random.default_rng(0)
    held, first = [], {}
    for t in np.arange(0.0, 8 * quarter - 1e-9, dt):
        a = rng.uniform(-1.0, 1.0, (1, 2))  # new actions every step, as an exploring policy's
        lift, stride = prior.gait(a)
        first.setdefault(int(t / quarter + 1e-9), lift[0])
        prior.ctrl(np.array([t]), qpos, cmd, a, qvel)  # the set-points read the hold
        held.append(prior.hold.lift[0])
        _, passed, before = prior.hold(np.array([t]), lift, stride)
        np.testing.assert_array_equal(passed, stride)  # the stride passes through, every step
        assert before is None
    k = (np.arange(len(held)) * dt / quarter + 1e-9).astype(int)
    for q, lift in first.items():  # one swing height per quarter: the one asked at its first step
        np.testing.assert_array_equal(np.array(held)[k == q], lift)
    assert len(set(first.values())) == 8


def test_the_planned_landing_puts_the_feet_where_the_footholds_were_chosen(robot):
    from transfer.episodes import run_episode
    from transfer.sim import Sim

    graph, _ = robot
    gait = TrotGait(period_s=1.0, step_length_m=0.10, step_height_m=0.04, stance_scale=1.15,
                    speed_gain=0.0, placement_gain=0.0)
    misses = {}
    for planned in (False, True):
        sim = Sim(graph, 2, seed=0, nthread=1)
        crawl = TerrainCrawlController(graph, sim.model, gait, planned_landing=planned)
        feet = [sim.model.geom(f).id for f in crawl.legs.names]
        xpos = sim.batch.bind("geom_xpos")
        miss, was = [], [None]

        def touchdowns(k, sim=sim, crawl=crawl, feet=feet, xpos=xpos, miss=miss, was=was):
            swing = crawl._swing(sim.time)[0]
            if was[0] is not None and crawl.footholds is not None:
                for e, leg in zip(*np.nonzero(was[0] & ~swing)):
                    miss.append(xpos[e, feet[leg], 0] - crawl.footholds[e, leg, 0])
            was[0] = swing

        run_episode(sim, crawl, 6.0, after_step=touchdowns)
        misses[planned] = np.abs(np.array(miss[8:]))  # after the ramp's first cycle
    assert len(misses[True]) >= 30
    # the base's speed at a lift-off is the crawl's body shift, not its travel over the swing
    assert misses[True].mean() < 0.01
    assert misses[True].mean() < 0.5 * misses[False].mean()


@pytest.mark.parametrize("prior", ["terrain_crawl", "terrain_trot"])
def test_the_task_hands_its_foothold_options_to_the_prior_on_the_map(robot, prior):
    from transfer.tasks.walk import WalkTask

    graph, model = robot
    for on in (False, True):
        trot = WalkTask(gait_prior=prior, prior_planned_landing=on, prior_hole_check=on).prior(graph, model).trot
        assert isinstance(trot, TerrainTrotController)
        assert trot.planned_landing == on and trot.hole_check == on


@pytest.mark.parametrize("prior", ["terrain_crawl", "trot"])
def test_the_task_scales_the_priors_cycle_and_swing(robot, prior):
    from robots.errors import UserError
    from transfer.tasks.walk import WalkTask

    graph, model = robot
    own = WalkTask(gait_prior=prior).prior(graph, model).trot.gait
    gait = WalkTask(gait_prior=prior, prior_period_scale=0.8, prior_lift_scale=1.5).prior(graph, model).trot.gait
    assert gait.period_s == pytest.approx(0.8 * own.period_s)
    assert gait.step_height_m == pytest.approx(1.5 * own.step_height_m)
    assert gait.step_length_m == own.step_length_m and gait.stance_height_m == own.stance_height_m
    with pytest.raises(UserError, match="prior_period_scale"):
        WalkTask(gait_prior=prior, prior_period_scale=0.0)
