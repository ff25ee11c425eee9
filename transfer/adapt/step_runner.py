"""One trial of the step-up maneuver (`transfer.adapt.step_climb`) on a one-environment Sim.

    trial = run_trial(StepClimb(), sim, policy)     # what StepClimb.run calls

Runs the schedule of `StepClimb` at the control rate: the settle phase holds the nominal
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
    model = sim.model
    base = sim.graph.meta.base_body
    geo = Legs.from_model(sim.graph, model)
    cols = actuator_columns(model, geo).reshape(-1)
    body = model.body(base).id
    feet = [model.geom(f"{leg}_foot").id for leg in LEGS]
    radius = float(model.geom_size[feet[0], 0])
    xpos, xmat = sim.batch.bind("xpos"), sim.batch.bind("xmat")
    geom_xpos, com = sim.batch.bind("geom_xpos"), sim.batch.bind("subtree_com")
    dt = sim.dt
    sim.reset()
    nominal = model.key(NOMINAL_KEY).ctrl.copy()
    edge = climb.edge_x(model)
    top = climb.step_height_m + radius
    anchors = trunk0 = None
    yaw0 = 0.0
    offset = np.zeros(2)
    records: list[tuple[np.ndarray, np.ndarray, float, bool]] = []
    max_tilt = 0.0
    for phase, leg, duration in climb.schedule():
        steps = int(round(duration / dt))
        if phase == "settle":
            for _ in range(steps):
                sim.step(nominal[None])
            anchors = geom_xpos[0, feet].copy()
            trunk0 = xpos[0, body].copy()
            r = xmat[0, body].reshape(3, 3)
            yaw0 = float(np.arctan2(r[1, 0], r[0, 0]))
            continue
        assert anchors is not None and trunk0 is not None
        edge_legs = EDGE[leg] if leg is not None else EDGE["FR"]
        lifted = LEGS.index(leg) if phase == "lift" else None
        start = anchors[lifted].copy() if lifted is not None else None
        land = None if start is None else np.array([edge + climb.land_past_edge_m, start[1], top])
        prev = None
        for k in range(steps):
            a, b, c = (geom_xpos[0, feet[LEGS.index(n)], :2] for n in edge_legs)
            t = (b - a) / max(np.linalg.norm(b - a), 1e-9)
            n = np.array([-t[1], t[0]])
            if np.dot(c - a, n) < 0:
                n = -n
            up = xmat[0, body].reshape(3, 3)[:, 2]
            margin = float(np.dot(com[0, body, :2] - a, n))
            tilt = float(np.dot(up[:2], -n))
            rates = (0.0, 0.0) if prev is None else ((margin - prev[0]) / dt, (tilt - prev[1]) / dt)
            prev = (margin, tilt)
            state = np.array([margin, rates[0], tilt, rates[1]])
            phi = np.append(state, 1.0)
            active = phase in ("shift", "lift")
            if active:
                u = float(np.clip(policy(phi), -climb.max_shift_m, climb.max_shift_m))
                delta = u * n - offset
                limit = climb.shift_rate_m_s * dt
                norm = np.linalg.norm(delta)
                offset = offset + (delta if norm <= limit else delta * limit / norm)
            if lifted is not None and start is not None and land is not None:
                anchors[lifted] = _lift_path(start, land, top + climb.clearance_m, (k + 1) / steps)
            trunk = trunk0 + np.array([offset[0], offset[1], 0.0])
            q = leg_targets(model, geo, anchors, trunk, yaw0)
            ctrl = nominal.copy()
            ctrl[cols] = q.reshape(-1)
            sim.step(ctrl[None])
            max_tilt = max(max_tilt, float(np.degrees(np.arccos(np.clip(up[2], -1.0, 1.0)))))
            records.append((phi, state, climb.cost(state), active))
    front = geom_xpos[0, [feet[0], feet[1]]]
    on_top = (np.abs(front[:, 2] - top) < 0.015) & (front[:, 0] > edge + 0.005)
    success = bool(on_top.all() and max_tilt <= climb.max_tilt_deg and not sim.diverged.any())
    phis, states, costs, act = zip(*records)
    return Trial(np.array(phis), np.array(states), np.array(costs), np.array(act), success, max_tilt,
                 front[:, 2].copy())
