"""Run a controller on a Sim and measure locomotion: speed, distance, falls.

    log = run_episode(sim, controller, duration_s=10.0)
    summary = summarize(log)        # per-env speed_cm_s, distance_m, fell, time_to_fall_s

The base is the robot's base body (robot.yaml `base_body`, else the first body). A fall
is the base dropping below `fall_height_m` above the ground it stands on (default half the
nominal base height; the ground is the mean height of the board under the feet, robot.yaml
`feet`, so that a base passing upright over a barrier or a log narrower than the robot is
not a fall: the ground right under the base would be the obstacle's top), tilting more
than 60° (up-vector z below 0.5), or the simulation
diverging (MuJoCo resets it, so its later samples mean nothing); the first fall ends that
environment's episode (its later samples are ignored). Speed is forward (+x) distance
over the time until the fall, or the whole duration. A diverged episode counts as a
failure (`fell`, `diverged`) and has no speed, distance or drift (NaN): `measured_mean`
averages the others.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from transfer.sim import Sim

log = logging.getLogger(__name__)
Controller = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class EpisodeLog:
    """Samples at the control rate: time (T,), base_pos (T, n, 3), up_z (T, n), energy_j (T, n)."""

    time_s: np.ndarray
    base_pos: np.ndarray
    up_z: np.ndarray
    energy_j: np.ndarray
    fall_height_m: float
    diverged: np.ndarray  # (T, n): MuJoCo reset the simulation in that step (counts as a fall)
    ground_z: np.ndarray | None = None  # (T, n): the ground the base stands on (`support_ground`); None: z = 0


UPRIGHT_MIN_Z = 0.5
"""The base's up-axis must keep a world z-component above this (cos 60°), else it fell."""


def fallen(height: np.ndarray, up_z: np.ndarray, diverged: np.ndarray, fall_height_m: float) -> np.ndarray:
    """The one fall rule (module docstring): base below the fall height, tilted past 60°, or diverged."""
    return (height < fall_height_m) | (up_z < UPRIGHT_MIN_Z) | diverged


def support_ground(sim: Sim, feet_xy: np.ndarray) -> np.ndarray:
    """(..., n) the ground the base stands on: the mean board height under feet at feet_xy
    (..., n, feet, 2) [m], the reference of the fall height."""
    feet_xy = np.asarray(feet_xy, float)
    x, y = np.moveaxis(feet_xy[..., 0], -1, 0), np.moveaxis(feet_xy[..., 1], -1, 0)  # (feet, ..., n)
    return sim.ground_height(x, y).mean(axis=0)


def foot_geoms(sim: Sim) -> list[int]:
    """Geom ids of the robot's feet (robot.yaml `feet`); none: it stands on the ground under its base."""
    return [sim.model.geom(f).id for f in sim.graph.meta.feet]


def feet_xy(feet: list[int], geom_xpos: np.ndarray, base_xy: np.ndarray) -> np.ndarray:
    """(..., n, feet, 2) the xy of geoms feet (`foot_geoms`) from geom_xpos (..., n, ngeom, 3); without
    feet, base_xy (..., n, 2) as the one point the robot stands on."""
    return geom_xpos[..., feet, :2] if feet else np.asarray(base_xy)[..., None, :]


def run_episode(sim: Sim, controller: Controller, duration_s: float,
                before_step: Callable[[int], None] | None = None,
                after_step: Callable[[int], None] | None = None) -> EpisodeLog:
    """Reset sim and step it under controller for duration_s, sampling every control step.

    before_step(k) runs before control step k (a Param jump, say), after_step(k) after it
    (reading what the controller saw, say). A controller with an `attach(sim)` method is
    handed the Sim first (a perceptive policy reads its terrain).
    """
    sim.reset()
    attach = getattr(controller, "attach", None)
    if callable(attach):
        attach(sim)
    base = sim.graph.meta.base_body or sim.graph.bodies[0].name
    body = sim.model.body(base).id
    xpos, xmat = sim.batch.bind("xpos"), sim.batch.bind("xmat")
    force, vel = sim.batch.bind("actuator_force"), sim.batch.bind("actuator_velocity")
    geom_xpos, feet = sim.batch.bind("geom_xpos"), foot_geoms(sim)
    nsteps = int(round(duration_s / sim.dt))
    t = np.zeros(nsteps)
    pos = np.zeros((nsteps, sim.num_envs, 3))
    up = np.zeros((nsteps, sim.num_envs))
    energy = np.zeros((nsteps, sim.num_envs))
    diverged = np.zeros((nsteps, sim.num_envs), bool)
    ground = np.zeros((nsteps, sim.num_envs))
    for k in range(nsteps):
        if before_step is not None:
            before_step(k)
        sim.step(controller(sim.time, sim.qpos, sim.qvel))
        if after_step is not None:
            after_step(k)
        t[k] = sim.time[0]
        diverged[k] = sim.diverged
        pos[k] = xpos[:, body]
        up[k] = xmat[:, body, 8]
        ground[k] = support_ground(sim, feet_xy(feet, geom_xpos, pos[k, :, :2]))
        # mechanical work of the actuators over the control step [J]
        energy[k] = np.abs(force * vel).sum(axis=1) * sim.dt
    return EpisodeLog(t, pos, up, energy, sim.graph.meta.fall_height, diverged, ground)


def measured_mean(values: np.ndarray) -> float:
    """Mean over the episodes that have a value (not diverged); NaN if none has."""
    values = np.asarray(values, float)
    ok = np.isfinite(values)
    return float(values[ok].mean()) if ok.any() else float("nan")


def summarize(ep: EpisodeLog, goal_distance_m: float | None = None) -> dict[str, np.ndarray]:
    """Per-environment metrics; the base's height is over the log's `ground_z` (the ground under the feet).

    With goal_distance_m, an episode ends when the base has made that much forward
    progress (`crossed`); a fall after that does not count.
    """
    height = ep.base_pos[..., 2] - (0.0 if ep.ground_z is None else ep.ground_z)
    fell_at = fallen(height, ep.up_z, ep.diverged, ep.fall_height_m)
    progress = ep.base_pos[..., 0] - ep.base_pos[:1, :, 0]
    goal = np.zeros_like(fell_at) if goal_distance_m is None else progress >= goal_distance_m
    last = len(ep.time_s) - 1
    t_fall = np.where(fell_at.any(axis=0), fell_at.argmax(axis=0), last + 1)
    t_goal = np.where(goal.any(axis=0), goal.argmax(axis=0), last + 1)
    crossed = t_goal < t_fall
    fell = t_fall < t_goal
    first = np.minimum(np.minimum(t_fall, t_goal), last)
    n = np.arange(ep.base_pos.shape[1])
    duration = ep.time_s[first] - ep.time_s[0] + (ep.time_s[1] - ep.time_s[0] if len(ep.time_s) > 1 else 0)
    distance = ep.base_pos[first, n, 0] - ep.base_pos[0, n, 0]
    lateral = ep.base_pos[first, n, 1] - ep.base_pos[0, n, 1]
    energy = np.array([ep.energy_j[: first[i] + 1, i].sum() for i in n])
    # MuJoCo reset a diverged simulation: it is a failure, and its motion is no measurement
    diverged = ep.diverged.any(axis=0)
    crossed, fell = crossed & ~diverged, fell | diverged
    nan = np.where(diverged, np.nan, 1.0)
    return {
        "speed_cm_s": 100.0 * distance / np.maximum(duration, 1e-9) * nan,
        "distance_m": distance * nan,
        "lateral_drift_m": lateral * nan,
        "fell": fell,
        "crossed": crossed,
        "diverged": diverged,
        "time_to_fall_s": np.where(fell, duration, np.nan),
        "energy_j": energy,
    }
