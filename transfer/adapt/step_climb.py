"""The LittleDog step-up maneuver: shift the centre of gravity, then lift a front leg onto a step.

    climb = StepClimb(step_height_m=0.06)
    model = climb.world(graph)                    # flat floor and a box step ahead of the robot
    sim = Sim(graph, 1, models=[model]); sim.apply(target_params)
    trial = climb.run(sim, policy=lambda phi: theta @ phi)   # one trial: features, costs, success

A static (statically stable) step-up, one front leg at a time, as in the LittleDog
static walk: before a front leg lifts, the trunk shifts so that the centre of mass lies
inside the triangle of the three other feet, then the leg swings up onto the step; then
the same for the other front leg. Feet are anchored in the world (their positions at the
start of each phase) and the trunk's desired pose is shifted; an analytic leg IK
(`transfer.controllers.trot.leg_ik`) turns both into joint set-points of the PD servos.

The learned part is the shift: a scalar u (the desired trunk offset [m] along the
horizontal normal n of the triangle edge the centre of mass would cross, pointing into
the triangle), commanded every control step during the shift and lift phases by a
policy of the features φ(s) = [margin, margin rate, tilt, tilt rate, 1]: the centre of
mass's signed distance to that edge [m] and its rate [m/s], the trunk's tilt about the
edge [rad] (positive: the lifted corner drops) and its rate [rad/s], and a constant. The
desired offset moves toward u at `shift_rate_m_s` and is clipped to ±`max_shift_m`.

Cost per step (what the signed derivative descends, `cost_gradient`):
C(s) = w_margin (margin − margin_target_m)² + w_rate margin_rate² + w_tilt tilt² + w_tilt_rate tilt_rate².

Success: at the end both front feet rest on the step's top (foot centre within 1.5 cm
of its height, past the edge) and the trunk never tilted past `max_tilt_deg`. Phases:
settle, shift (FL), lift (FL), shift (FR), lift (FR), hold.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from robots.legs import Legs, leg_ik
from transfer.terrain import flat_floor

FEATURES = ("margin_m", "margin_rate_m_s", "tilt_rad", "tilt_rate_rad_s", "constant")
# lifted leg -> (the two feet of the edge it would tip over, the foot inside the triangle)
EDGE = {"FL": ("FR", "HL", "HR"), "FR": ("FL", "HR", "HL")}
LEGS = ("FL", "FR", "HL", "HR")
"""LittleDog's legs, in the order of its robot.yaml feet (`<leg>_foot`)."""
Policy = Callable[[np.ndarray], float]
"""φ (5,) -> u, the desired trunk shift [m] along the triangle's inward normal."""


@dataclass(frozen=True)
class Trial:
    """One trial: features φ (T, 5), states s (T, 4), costs (T,), the active mask, and the outcome."""

    features: np.ndarray
    states: np.ndarray
    costs: np.ndarray
    active: np.ndarray  # steps where the policy acted (shift and lift phases)
    success: bool
    max_tilt_deg: float
    front_feet_z_m: np.ndarray  # (2,) final FL, FR foot-centre heights


@dataclass(frozen=True)
class StepClimb:
    """Geometry, timing and cost of the maneuver (see module docstring)."""

    step_height_m: float = 0.06
    step_gap_m: float = 0.03  # from the front feet's centres to the step's edge
    land_past_edge_m: float = 0.04
    clearance_m: float = 0.02
    settle_s: float = 0.3
    shift_s: float = 0.6
    lift_s: float = 0.6
    hold_s: float = 0.5
    max_shift_m: float = 0.06
    shift_rate_m_s: float = 0.15
    margin_target_m: float = 0.03
    w_margin: float = 1.0
    w_rate: float = 0.1
    w_tilt: float = 0.1
    w_tilt_rate: float = 0.01
    max_tilt_deg: float = 20.0

    def world(self, graph) -> mujoco.MjModel:
        """graph's robot on a flat floor with a box step ahead of its front feet."""
        model = graph.compile()
        front_x = float(Legs.from_model(graph, model).hip_pos[:2, 0].max())
        edge = front_x + self.step_gap_m

        def ground(spec: mujoco.MjSpec, name: str) -> float:
            flat_floor(spec, name)
            spec.worldbody.add_geom(name="step", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.3, 0.5, self.step_height_m / 2],
                                    pos=[edge + 0.3, 0.0, self.step_height_m / 2], condim=3)
            return 0.0

        return graph.compile(ground)

    def edge_x(self, model: mujoco.MjModel) -> float:
        g = model.geom("step")
        return float(g.pos[0] - g.size[0])

    def cost(self, s: np.ndarray) -> float:
        m, mr, tilt, tr = s
        return float(self.w_margin * (m - self.margin_target_m) ** 2 + self.w_rate * mr**2
                     + self.w_tilt * tilt**2 + self.w_tilt_rate * tr**2)

    def cost_gradient(self, s: np.ndarray) -> np.ndarray:
        """∇_s C(s), (..., 4)."""
        m, mr, tilt, tr = np.moveaxis(np.asarray(s), -1, 0)
        return np.stack([2 * self.w_margin * (m - self.margin_target_m), 2 * self.w_rate * mr,
                         2 * self.w_tilt * tilt, 2 * self.w_tilt_rate * tr], axis=-1)

    def schedule(self) -> list[tuple[str, str | None, float]]:
        return [("settle", None, self.settle_s), ("shift", "FL", self.shift_s), ("lift", "FL", self.lift_s),
                ("shift", "FR", self.shift_s), ("lift", "FR", self.lift_s), ("hold", None, self.hold_s)]

    def run(self, sim, policy: Policy) -> Trial:
        """One trial on sim (one environment, already holding the target's Params)."""
        from transfer.adapt.step_runner import run_trial

        return run_trial(self, sim, policy)


def leg_targets(model: mujoco.MjModel, geo: Legs, anchors: np.ndarray, trunk_pos: np.ndarray,
                yaw: float) -> np.ndarray:
    """Joint set-points (4, 3) putting the feet at world anchors (4, 3) for a level trunk at trunk_pos."""
    c, s = np.cos(yaw), np.sin(yaw)
    rot_t = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])  # world -> trunk (yaw only)
    local = (anchors - trunk_pos) @ rot_t.T - geo.hip_pos
    return leg_ik(local, geo)

