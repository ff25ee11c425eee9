"""One trial of the step-up maneuver (`transfer.adapt.step_climb`) on a one-environment Sim.

    trial = run_trial(StepClimb(), sim, policy)     # what StepClimb.run calls

Runs the schedule of `StepClimb` at the control rate, as a controller through the one
episode loop (`transfer.episodes.run_episode`): the settle phase holds the nominal
pose, then the feet are anchored where they stand and the trunk's desired position is
offset by D (horizontal), which moves toward u · n at the shift rate, n the inward
normal of the current edge. The lifted leg follows a box path in the world: up to the
step's height plus clearance, forward to its landing point past the edge, down onto the
top; it stays anchored there. Features and costs are recorded at every step after the
settle phase; `active` marks the steps where the policy acted (shift and lift).
"""

from __future__ import annotations

import numpy as np

from robots.graph import NOMINAL_KEY
from robots.legs import Legs, actuator_columns
from transfer.adapt.step_climb import EDGE, LEGS, StepClimb, Trial, leg_targets
from transfer.episodes import run_episode


def _lift_path(start: np.ndarray, land: np.ndarray, top_z: float, tau: float) -> np.ndarray:
    """World foot target at phase fraction tau: rise (35 %), forward (35 %), down (30 %)."""
    if tau < 0.35:
        return np.array([start[0], start[1], start[2] + (top_z - start[2]) * tau / 0.35])
    if tau < 0.7:
        f = (tau - 0.35) / 0.35
        return np.array([start[0] + f * (land[0] - start[0]), start[1] + f * (land[1] - start[1]), top_z])
    f = min(1.0, (tau - 0.7) / 0.3)
    return np.array([land[0], land[1], top_z + f * (land[2] - top_z)])


def run_trial(climb: StepClimb, sim, policy) -> Trial:
    """Reset sim and run the maneuver through `transfer.episodes.run_episode`: a Trial."""
    maneuver = _Maneuver(climb, sim, policy)
    run_episode(sim, maneuver, maneuver.steps * sim.dt, after_step=maneuver.after_step)
    return maneuver.trial()


class _Maneuver:
    """The schedule as a controller: one call per control step; `after_step` reads the tilt."""

    def __init__(self, climb: StepClimb, sim, policy):
        model = sim.model
        self.climb, self.sim, self.policy = climb, sim, policy
        self.geo = Legs.from_model(sim.graph, model)
        self.cols = actuator_columns(model, self.geo).reshape(-1)
        self.body = model.body(sim.graph.meta.base_body).id
        self.feet = [model.geom(f"{leg}_foot").id for leg in LEGS]
        self.xpos, self.xmat = sim.batch.bind("xpos"), sim.batch.bind("xmat")
        self.geom_xpos, self.com = sim.batch.bind("geom_xpos"), sim.batch.bind("subtree_com")
        self.nominal = model.key(NOMINAL_KEY).ctrl.copy()
        self.edge = climb.edge_x(model)
        self.top = climb.step_height_m + float(model.geom_size[self.feet[0], 0])
        # one entry per control step: (phase, leg, step within the phase, steps of the phase)
        self.plan = [(phase, leg, k, n) for phase, leg, duration in climb.schedule()
                     for n in [int(round(duration / sim.dt))] for k in range(n)]
        self.steps = len(self.plan)
        self.i = 0
        self.anchors: np.ndarray | None = None
        self.trunk0: np.ndarray | None = None
        self.start: np.ndarray | None = None
        self.land: np.ndarray | None = None
        self.prev: tuple[float, float] | None = None
        self.yaw0, self.offset, self.max_tilt = 0.0, np.zeros(2), 0.0
        self.records: list[tuple[np.ndarray, np.ndarray, float, bool]] = []

    def __call__(self, time_s, qpos, qvel) -> np.ndarray:
        phase, leg, k, n = self.plan[self.i]
        self.i += 1
        if phase == "settle":
            return self.nominal[None]
        climb, dt, feet, gx = self.climb, self.sim.dt, self.feet, self.geom_xpos
        if self.anchors is None:  # the feet are anchored where the settle phase left them
            self.anchors = gx[0, feet].copy()
            self.trunk0 = self.xpos[0, self.body].copy()
            r = self.xmat[0, self.body].reshape(3, 3)
            self.yaw0 = float(np.arctan2(r[1, 0], r[0, 0]))
        assert self.anchors is not None and self.trunk0 is not None
        if k == 0:
            lifted = LEGS.index(leg) if phase == "lift" else None
            self.start = self.anchors[lifted].copy() if lifted is not None else None
            self.land = None if self.start is None else np.array(
                [self.edge + climb.land_past_edge_m, self.start[1], self.top])
            self.prev = None
        a, b, c = (gx[0, feet[LEGS.index(name)], :2] for name in (EDGE[leg] if leg is not None else EDGE["FR"]))
        t = (b - a) / max(np.linalg.norm(b - a), 1e-9)
        normal = np.array([-t[1], t[0]])
        if np.dot(c - a, normal) < 0:
            normal = -normal
        up = self.xmat[0, self.body].reshape(3, 3)[:, 2]
        margin = float(np.dot(self.com[0, self.body, :2] - a, normal))
        tilt = float(np.dot(up[:2], -normal))
        rates = (0.0, 0.0) if self.prev is None else ((margin - self.prev[0]) / dt, (tilt - self.prev[1]) / dt)
        self.prev = (margin, tilt)
        state = np.array([margin, rates[0], tilt, rates[1]])
        phi = np.append(state, 1.0)
        active = phase in ("shift", "lift")
        if active:
            u = float(np.clip(self.policy(phi), -climb.max_shift_m, climb.max_shift_m))
            delta = u * normal - self.offset
            limit = climb.shift_rate_m_s * dt
            norm = np.linalg.norm(delta)
            self.offset = self.offset + (delta if norm <= limit else delta * limit / norm)
        if phase == "lift" and self.start is not None and self.land is not None:
            self.anchors[LEGS.index(leg)] = _lift_path(self.start, self.land, self.top + climb.clearance_m, (k + 1) / n)
        trunk = self.trunk0 + np.array([self.offset[0], self.offset[1], 0.0])
        q = leg_targets(self.sim.model, self.geo, self.anchors, trunk, self.yaw0)
        ctrl = self.nominal.copy()
        ctrl[self.cols] = q.reshape(-1)
        self.records.append((phi, state, climb.cost(state), active))
        return ctrl[None]

    def after_step(self, step: int) -> None:
        if self.plan[step][0] != "settle":  # the base's tilt after each maneuver step
            up_z = self.xmat[0, self.body, 8]
            self.max_tilt = max(self.max_tilt, float(np.degrees(np.arccos(np.clip(up_z, -1.0, 1.0)))))

    def trial(self) -> Trial:
        front = self.geom_xpos[0, [self.feet[0], self.feet[1]]]
        on_top = (np.abs(front[:, 2] - self.top) < 0.015) & (front[:, 0] > self.edge + 0.005)
        success = bool(on_top.all() and self.max_tilt <= self.climb.max_tilt_deg and not self.sim.diverged.any())
        phis, states, costs, act = zip(*self.records)
        return Trial(np.array(phis), np.array(states), np.array(costs), np.array(act), success, self.max_tilt,
                     front[:, 2].copy())
