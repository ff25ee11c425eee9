"""Evaluate a controller or policy on every member of a held-out target, per episode.

    rows = evaluate(graph, target, make_controller, method="trot", episodes=20, seed=0)
    # one dict per episode: robot, target, member, method, episode, success, speed_cm_s, ...

All members of one robot variant (the same actuator overrides) run in one Sim, each
environment on its member's model (board and Params compiled in, `Sim(models=...)`), with
a seeded initial-state perturbation per episode. An episode succeeds when the robot does not fall and crosses the board (or
makes `target.success_distance_m` of forward progress) within `target.duration_s`. The return
is the velocity-tracking return of the walking task, ∫ exp(−(vx − v_cmd)²/σ²) dt with
σ = 5 cm/s, until the fall. A policy with gait actions also gives `swing_height_cm` and
`stride_factor`: the swing height and the stride factor (0-2, 1: the prior's) it asked for,
averaged over the episode (null for every other controller).
Rows go to `transfer.report` for intervals and tests.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable

import mujoco
import numpy as np

from robots.graph import BodyGraph
from transfer.episodes import Controller, EpisodeLog, measured_mean, run_episode, summarize
from transfer.sim import Sim
from transfer.targets import Target, perturb_initial_state
from transfer.terrain import compile_world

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
    groups: dict[str, list[int]] = {}
    for k, member in enumerate(target.members):  # members of one robot variant share a Sim
        groups.setdefault(repr(sorted(member.actuators.items())), []).append(k)
    done = 0
    for ks in groups.values():
        start = time.perf_counter()
        variant = target.members[ks[0]].robot_variant(graph)
        models, boards = [], []
        for k in ks:
            member = target.members[k]
            model = member_model(variant, member)
            models += [model] * episodes
            boards += [member.terrain] * episodes
        sim = Sim(variant, len(models), terrain=boards, models=models, nthread=nthread, seed=seed * 1000 + ks[0],
                  reset_hooks=[perturb_initial_state(target.perturbation)])
        controller = make_controller(variant, sim.model)
        errors = [target.members[k].map_error for k in ks]
        if any(e is not None for e in errors) and hasattr(controller, "map_error"):
            # a perceptive policy reads each member's map as the target displaces it
            controller.map_error = np.repeat([e or (0.0, 0.0, 0.0, 0.0) for e in errors], episodes, axis=0)
        if target.scan_latency_s and hasattr(controller, "scan_latency_steps"):
            controller.scan_latency_steps = int(round(target.scan_latency_s / sim.dt))
        ep = run_episode(sim, controller, target.duration_s)
        swing = getattr(controller, "mean_swing_height_m", None)  # a policy with gait actions
        stride = getattr(controller, "mean_stride_factor", None)
        for j, k in enumerate(ks):
            member = target.members[k]
            envs = slice(j * episodes, (j + 1) * episodes)
            sub = EpisodeLog(ep.time_s, ep.base_pos[:, envs], ep.up_z[:, envs], ep.energy_j[:, envs],
                             ep.fall_height_m, ep.diverged[:, envs], None if ep.ground_z is None else ep.ground_z[:, envs])
            goal = member.success_distance(target.success_distance_m)
            m = summarize(sub, goal)
            lift = None if swing is None else swing[envs]
            rows += _rows(graph.name, target, member, method, m, _tracking_return(sub, target.command_speed_cm_s / 100.0, m),
                          lift, None if stride is None else stride[envs])
            done += 1
            log.info("[%d/%d] %s %s: success %d/%d, %.2f cm/s, falls %d%s", done, len(target.members), method,
                     member.name, m["crossed"].sum(), episodes, measured_mean(m["speed_cm_s"]), m["fell"].sum(),
                     "" if lift is None else f", swing {100 * lift.mean():.1f} cm")
        log.info("%s: %d members x %d episodes in %.1f s", method, len(ks), episodes, time.perf_counter() - start)
    order = {m.name: i for i, m in enumerate(target.members)}
    return sorted(rows, key=lambda r: (order[r["member"]], r["episode"]))


def member_model(variant: BodyGraph, member) -> mujoco.MjModel:
    """The member's board and Params compiled into one model (as the real robot would be)."""
    model = compile_world(variant, member.terrain)
    for param, values in member.pset.resolved(model):
        param.write_model(model, values)
    mujoco.mj_setConst(model, mujoco.MjData(model))
    return model


def _rows(robot: str, target: Target, member, method: str, m: dict, ret: np.ndarray,
          swing_m: np.ndarray | None = None, stride: np.ndarray | None = None) -> list[dict]:
    out = []
    for e in range(len(ret)):
        out.append({
            "robot": robot, "target": target.name, "member": member.name, "method": method,
            "episode": e, "board": member.board, "height_cm": member.height_cm,
            "success": bool(m["crossed"][e]), "speed_cm_s": float(m["speed_cm_s"][e]),
            "distance_m": float(m["distance_m"][e]), "fell": bool(m["fell"][e]), "diverged": bool(m["diverged"][e]),
            "time_to_fall_s": None if not m["fell"][e] else float(m["time_to_fall_s"][e]),
            "tracking_error_cm_s": float(abs(m["speed_cm_s"][e] - target.command_speed_cm_s)),
            "return": float(ret[e]), "energy_j": float(m["energy_j"][e]),
            "swing_height_cm": None if swing_m is None else float(100 * swing_m[e]),
            "stride_factor": None if stride is None else float(stride[e]),
        })
    return out


def _tracking_return(ep, v_cmd: float, m: dict) -> np.ndarray:
    dt = float(ep.time_s[1] - ep.time_s[0]) if len(ep.time_s) > 1 else 0.0
    vx = np.diff(ep.base_pos[..., 0], axis=0, prepend=ep.base_pos[:1, :, 0]) / max(dt, 1e-9)
    reward = np.exp(-((vx - v_cmd) ** 2) / TRACKING_SIGMA_M_S**2) * dt
    alive = np.ones_like(reward, bool)
    for e in np.flatnonzero(m["fell"]):
        alive[int(round(m["time_to_fall_s"][e] / max(dt, 1e-9))):, e] = False
    return (reward * alive).sum(axis=0)
