"""Evaluate a controller or policy on every member of a held-out target, per episode.

    rows = evaluate(graph, target, make_controller, method="trot", episodes=20, seed=0)
    # one dict per episode: robot, target, member, method, episode, success, speed_cm_s, ...

Each member runs as one Sim of `episodes` environments on the member's board, with the
member's Params and actuator overrides, and a seeded initial-state perturbation per
episode. An episode succeeds when the robot does not fall and crosses the board (or
makes `target.success_distance_m` of forward progress) within `target.duration_s`. The return
is the velocity-tracking return of the walking task, ∫ exp(−(vx − v_cmd)²/σ²) dt with
σ = 5 cm/s, until the fall. Rows go to `transfer.report` for intervals and tests.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable

import mujoco
import numpy as np

from robots.graph import BodyGraph
from transfer.episodes import Controller, run_episode, summarize
from transfer.sim import Sim
from transfer.targets import Target, perturb_initial_state

log = logging.getLogger(__name__)

ControllerFactory = Callable[[BodyGraph, mujoco.MjModel], Controller]
TRACKING_SIGMA_M_S = 0.05


def evaluate(
    graph: BodyGraph,
    target: Target,
    make_controller: ControllerFactory,
    method: str,
    episodes: int,
    seed: int,
    nthread: int | None = None,
) -> list[dict]:
    """Per-episode rows of method on every member of target (see module docstring)."""
    target.check_robot(graph.name)
    rows: list[dict] = []
    for k, member in enumerate(target.members):
        start = time.perf_counter()
        variant = member.robot_variant(graph)
        sim = Sim(variant, episodes, terrain=member.terrain, nthread=nthread, seed=seed * 1000 + k,
                  reset_hooks=[perturb_initial_state(target.perturbation)])
        if member.values:
            sim.apply(member.pset)
        controller = make_controller(variant, sim.model)
        ep = run_episode(sim, controller, target.duration_s)
        goal = member.success_distance(target.success_distance_m)
        m = summarize(ep, sim.ground_height(ep.base_pos[..., 0], ep.base_pos[..., 1]), goal)
        ret = _tracking_return(ep, target.command_speed_cm_s / 100.0, m)
        success = m["crossed"]
        for e in range(episodes):
            rows.append({
                "robot": graph.name, "target": target.name, "member": member.name, "method": method,
                "episode": e, "board": member.board, "height_cm": member.height_cm,
                "success": bool(success[e]), "speed_cm_s": float(m["speed_cm_s"][e]),
                "distance_m": float(m["distance_m"][e]), "fell": bool(m["fell"][e]),
                "time_to_fall_s": None if not m["fell"][e] else float(m["time_to_fall_s"][e]),
                "tracking_error_cm_s": float(abs(m["speed_cm_s"][e] - target.command_speed_cm_s)),
                "return": float(ret[e]), "energy_j": float(m["energy_j"][e]),
            })
        log.info("[%d/%d] %s %s: success %d/%d, %.2f cm/s, falls %d (%.1f s)", k + 1, len(target.members),
                 method, member.name, success.sum(), episodes, m["speed_cm_s"].mean(), m["fell"].sum(),
                 time.perf_counter() - start)
    return rows


def _tracking_return(ep, v_cmd: float, m: dict) -> np.ndarray:
    dt = float(ep.time_s[1] - ep.time_s[0]) if len(ep.time_s) > 1 else 0.0
    vx = np.diff(ep.base_pos[..., 0], axis=0, prepend=ep.base_pos[:1, :, 0]) / max(dt, 1e-9)
    reward = np.exp(-((vx - v_cmd) ** 2) / TRACKING_SIGMA_M_S**2) * dt
    alive = np.ones_like(reward, bool)
    for e in np.flatnonzero(m["fell"]):
        alive[int(round(m["time_to_fall_s"][e] / max(dt, 1e-9))):, e] = False
    return (reward * alive).sum(axis=0)
