"""Velocity tracking for legged robots with a floating base (LittleDog, imported quadrupeds).

    task = WalkTask()                                   # configs/task/walk.yaml
    layout = WalkLayout.from_model(graph, model)        # index maps, once
    obs = task.observe(proprio(layout, qpos, qvel), last_action, command)

Every reward and observation of the task is defined here, in one place; its termination
is the one fall rule of every episode (`transfer.episodes.fallen`).

Action: joint set-point offsets, ctrl = prior + action_scale · clip(a, ±clip), where the
prior is the trot generator's set-points (`gait_prior: trot`, `transfer.tasks.gait_prior`),
the trot on the map (`gait_prior: terrain_trot`: terrain-following feet, level footholds,
swings over the ground ahead, read from the same map as the height scan), the crawl on the
map (`gait_prior: terrain_crawl`: one foot in the air at a time, the body over the other
three, `transfer.controllers.terrain_crawl.crawl_gait`), the same crawl on level ground
(`gait_prior: crawl`, blind) or the nominal pose (`gait_prior: none`). With `gait_actions`, two more actions set the
prior's swing height and stride each step (`TrotPrior.gait`), so the policy can step
over obstacles the prior's lift would stub; with `gait_hold` they are read once per
half-cycle, at a pair's lift-off, and held through its swing (`GaitHold`; on the crawl the
swing height once per quarter, through its body shift and swing).

Observation `policy` (the deployable one, proprioception only), per environment:
  base angular velocity in the base frame (3) [rad/s] · gravity direction in the base
  frame (3) · command (vx [m/s], yaw rate [rad/s]) (2) · joint positions − nominal (nu)
  [rad] · joint velocities (nu) [rad/s] · last action (nu) · with the trot prior, the
  gait phase (sin, cos) (2) · with `height_scan`, the terrain around the base
  (`transfer.height_scan`, 187 values), as the DR's perception terms corrupt it
  (`transfer.dr.perception`); the critic gets it noiseless.

Command: (vx [m/s], yaw). With `heading_gain` 0 the yaw entry is a yaw rate [rad/s],
drawn in `command_yaw_rad_s`. With `heading_gain` > 0 it is a target heading [rad] in the
world (0: +x, the direction of the terrain boards), drawn in `command_heading_rad`, and
the yaw rate the policy sees and is rewarded for tracking is
clip(heading_gain · wrap(heading − yaw), command_yaw_rad_s), recomputed every step
(`policy_command`), as in legged_gym's heading commands. A blind policy that only sees
yaw-rate commands drifts off its heading (a few tenths of a radian in 10 s); the heading
feedback keeps it on course, as the trot baseline's heading term does. A deployed
controller needs the base's yaw for it (motion capture or an IMU heading).

Reward per control step (weights in `WalkRewards`):
  + tracking_lin_vel · exp(−|v_xy,cmd − v_xy|² / σ_v²)   base-frame planar velocity
  + tracking_yaw     · exp(−(ω_z,cmd − ω_z)² / σ_ω²)
  + lin_vel_z · v_z² + ang_vel_xy · |ω_xy|² + orientation · |g_xy|²   (penalties, w < 0)
  + base_height · (h − h_nominal)²  + torques · |τ|²  + action_rate · |a − a_prev|²
  + feet_air_time · Σ_feet (t_air − air_time_target_s) at each touchdown (steps, not shuffles)
  + foot_clearance · Σ_feet min(0, c − clearance_target_m)² · tanh(2 |v_foot,xy|)   (w ≤ 0;
    c: the foot's height over the ground under it, v: its horizontal speed; as Isaac Lab's
    swing-foot clearance term: a foot that moves must be lifted, a shuffle costs)
  + termination on a fall
Termination: base below fall height (robot.yaml), tilted past 60°, or a simulation
MuJoCo had to reset (`transfer.episodes.fallen`); time-outs at
`episode_s` are reported separately, as rsl_rl expects.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import mujoco
import numpy as np

from robots.graph import NOMINAL_KEY, BodyGraph
from transfer.spatial import inverse_rotated, quat_to_mat, yaw

GAIT_PRIORS = ("trot", "terrain_trot", "terrain_crawl", "crawl", "none")
"""task.gait_prior: the trot generator, the trot on the map (`transfer.controllers.terrain_trot`), the crawl
on the map (`transfer.controllers.terrain_crawl`), the same crawl on level ground (blind), or none."""
CRAWL_PRIORS = ("terrain_crawl", "crawl")
GAIT_ACTIONS = 2
"""Actions after the joint offsets with `gait_actions`: swing height and stride (`TrotPrior.gait`)."""


@dataclass(frozen=True)
class WalkRewards:
    """Reward weights; see the module docstring for each term."""

    tracking_lin_vel: float = 1.0
    tracking_yaw: float = 0.5
    lin_vel_z: float = -2.0
    ang_vel_xy: float = -0.05
    orientation: float = -2.0
    base_height: float = -20.0
    torques: float = -0.002
    action_rate: float = -0.005
    feet_air_time: float = 0.5
    foot_clearance: float = 0.0  # < 0: swing feet below `clearance_target_m` over their ground are penalized
    termination: float = -5.0


@dataclass(frozen=True)
class WalkTask:
    """Command ranges, action scaling and reward shaping of velocity tracking."""

    command_vx_m_s: tuple[float, float] = (0.0, 0.15)
    command_yaw_rad_s: tuple[float, float] = (-0.3, 0.3)
    resample_s: float = 5.0  # commands are redrawn this often within an episode [s]
    episode_s: float = 10.0  # time-out [s]
    action_scale: float = 0.1  # [rad] per unit action (residuals on the prior)
    action_clip: float = 3.0
    tracking_sigma_m_s: float = 0.08
    yaw_sigma_rad_s: float = 0.25
    air_time_target_s: float = 0.1
    clearance_target_m: float = 0.04  # the swing height over the ground that foot_clearance asks for [m]
    gait_prior: str = "trot"  # trot: residuals on a trot generator (transfer.tasks.gait_prior); GAIT_PRIORS
    heading_gain: float = 0.0  # >0: the yaw command is a heading, tracked at this rate [1/s]
    command_heading_rad: tuple[float, float] = (-0.5, 0.5)  # target headings (heading_gain > 0) [rad]
    height_scan: bool = False  # the policy also sees the terrain around the base (transfer.height_scan)
    gait_actions: bool = False  # two more actions set the trot prior's swing height and stride (gait_prior)
    min_lift: float = 0.0  # the lowest swing the gait actions ask for, as a fraction of the prior's (1: never below it)
    min_stride: float = 0.0  # the shortest stride the gait actions ask for, as a fraction of the prior's (1: never shorter)
    gait_hold: bool = False  # the gait actions are read at each half-cycle's lift-off and held through it (GaitHold; the crawl: the swing per quarter)
    gait_action_scale: float = 1.0  # gait units per unit of the policy's output (1/action_clip: the whole output spans them)
    prior_level_gain: float = 1.0  # the prior's roll/pitch levelling of its foot heights (TrotGait.level_gain); 0: off
    prior_stance_scale: float = 1.0  # the prior's stance height over robot.yaml's (the crawl's: over its own 1.15); the height reward follows it
    prior_period_scale: float = 1.0  # the prior's cycle time over its own (the crawl's 1 s, the trot's 0.3 s; both × sqrt(leg / 15 cm))
    prior_lift_scale: float = 1.0  # the prior's swing height over its own (the crawl's 4 cm, the trot's 2.5 cm; × leg / 15 cm)
    prior_planned_landing: bool = False  # the prior on the map picks footholds where its plan lands a foot (TerrainTrotController.planned_landing)
    prior_hole_check: bool = False  # the prior on the map keeps its feet out of holes, a gap's floor (TerrainTrotController.hole_check)
    prior_speed_scale: float = 1.0  # the prior strides for the commanded speed times this (1: the command's)
    tracking_cycles: float = 0.0  # > 0: the tracking rewards see the base velocity averaged over this many prior cycles (VelocityWindow); 0: the instantaneous
    rewards: WalkRewards = field(default_factory=WalkRewards)

    def __post_init__(self) -> None:
        if self.gait_prior not in GAIT_PRIORS:
            from robots.errors import UserError

            raise UserError(f"task.gait_prior={self.gait_prior!r}: use one of {', '.join(GAIT_PRIORS)}")
        if self.heading_gain < 0:
            from robots.errors import UserError

            raise UserError(f"task.heading_gain={self.heading_gain:g} must be >= 0 (0: yaw-rate commands)")
        if self.gait_actions and self.gait_prior == "none":
            from robots.errors import UserError

            raise UserError("task.gait_actions=true modulates the trot prior: it needs task.gait_prior=trot or terrain_trot")
        if self.tracking_cycles < 0 or (self.tracking_cycles > 0 and self.gait_prior == "none"):
            from robots.errors import UserError

            raise UserError(f"task.tracking_cycles={self.tracking_cycles:g}: the window is in cycles of the gait prior, "
                            "so it needs a task.gait_prior other than none and a value >= 0 (0: the instantaneous velocity)")
        if self.gait_hold and not self.gait_actions:
            from robots.errors import UserError

            raise UserError("task.gait_hold=true holds the gait actions per half-cycle: it needs task.gait_actions=true")
        if not 0.0 <= self.min_lift <= 1.0:
            from robots.errors import UserError

            raise UserError(f"task.min_lift={self.min_lift:g} must be in [0, 1] (a fraction of the prior's swing height)")
        if not 0.0 <= self.min_stride <= 1.0:
            from robots.errors import UserError

            raise UserError(f"task.min_stride={self.min_stride:g} must be in [0, 1] (a fraction of the prior's stride)")
        if self.gait_action_scale <= 0:
            from robots.errors import UserError

            raise UserError(f"task.gait_action_scale={self.gait_action_scale:g} must be > 0 "
                            f"(1: an output of ±1 spans the gait range; 1/action_clip: the whole output does)")
        if self.prior_level_gain < 0:
            from robots.errors import UserError

            raise UserError(f"task.prior_level_gain={self.prior_level_gain:g} must be >= 0 (0: the prior does not level)")
        if self.prior_stance_scale <= 0:
            from robots.errors import UserError

            raise UserError(f"task.prior_stance_scale={self.prior_stance_scale:g} must be > 0 (1: robot.yaml's stance)")
        for key in ("prior_period_scale", "prior_lift_scale", "prior_speed_scale"):
            if getattr(self, key) <= 0:
                from robots.errors import UserError

                raise UserError(f"task.{key}={getattr(self, key):g} must be > 0 (1: the prior's own)")

    def num_actions(self, nu: int) -> int:
        """Actions of the policy for nu actuators: a set-point offset each, and the gait's two."""
        return nu + (GAIT_ACTIONS if self.gait_actions else 0)

    def split_actions(self, actions: np.ndarray, nu: int) -> tuple[np.ndarray, np.ndarray | None]:
        """(joint offsets (n, nu), gait actions (n, 2) or None) of clipped actions."""
        return actions[:, :nu], (actions[:, nu:] if self.gait_actions else None)

    def scaled(self, scale) -> WalkTask:
        """The task for a robot of `transfer.scale.RobotScale` scale (LittleDog: itself): speeds, their
        tracking widths and the air time × sqrt(length) (the same Froude number); the penalties on
        squared speeds, heights and torques divided by the square of their unit's factor."""
        if scale.length == 1.0 and scale.mass == 1.0:
            return self
        v, length, torque = scale.speed, scale.length, scale.mass * scale.length
        w = self.rewards
        rewards = dataclasses.replace(w, lin_vel_z=w.lin_vel_z / v**2, base_height=w.base_height / length**2,
                                      torques=w.torques / torque**2, foot_clearance=w.foot_clearance / length**2)
        return dataclasses.replace(
            self, command_vx_m_s=tuple(v * c for c in self.command_vx_m_s), tracking_sigma_m_s=v * self.tracking_sigma_m_s,
            air_time_target_s=v * self.air_time_target_s, clearance_target_m=length * self.clearance_target_m,
            rewards=rewards)

    def prior(self, graph: BodyGraph, model: mujoco.MjModel):
        """The gait prior of this task for the robot, or None."""
        if self.gait_prior == "none":
            return None
        from robots.errors import UserError
        from robots.legs import LegError
        from transfer.controllers.trot import TrotGait
        from transfer.tasks.gait_prior import TrotPrior

        try:
            if self.gait_prior in CRAWL_PRIORS:
                from robots.legs import Legs
                from transfer.controllers.terrain_crawl import crawl_gait

                crawl = crawl_gait(Legs.from_model(graph, model).leg_length_m)
                gait = dataclasses.replace(crawl, level_gain=self.prior_level_gain,
                                           stance_scale=crawl.stance_scale * self.prior_stance_scale)
            else:
                gait = TrotGait(level_gain=self.prior_level_gain, stance_scale=self.prior_stance_scale)
            if self.prior_period_scale != 1.0 or self.prior_lift_scale != 1.0:
                from robots.legs import Legs

                gait = gait.scaled(Legs.from_model(graph, model).leg_length_m)
                assert gait.period_s is not None and gait.step_height_m is not None
                gait = dataclasses.replace(gait, period_s=gait.period_s * self.prior_period_scale,
                                           step_height_m=gait.step_height_m * self.prior_lift_scale)
            return TrotPrior.build(graph, model, gait, min_lift=self.min_lift, terrain=self.gait_prior != "trot",
                                   hold=self.gait_hold, action_scale=self.gait_action_scale,
                                   crawl=self.gait_prior in CRAWL_PRIORS, blind=self.gait_prior == "crawl",
                                   planned_landing=self.prior_planned_landing, hole_check=self.prior_hole_check,
                                   min_stride=self.min_stride, speed_scale=self.prior_speed_scale)
        except LegError as err:
            raise UserError(f"task.gait_prior=trot: {err}; or train with task.gait_prior=none") from None
        except UserError as err:
            raise UserError(f"task.prior_stance_scale: {err}") from None

    def sample_commands(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """(n, 2) commands: vx and a yaw rate, or a target heading if heading_gain > 0."""
        yaw = self.command_heading_rad if self.heading_gain > 0 else self.command_yaw_rad_s
        return np.stack([rng.uniform(*self.command_vx_m_s, n), rng.uniform(*yaw, n)], axis=1)

    def policy_command(self, command: np.ndarray, base_yaw: np.ndarray) -> np.ndarray:
        """(n, 2) (vx, yaw rate) the policy sees and tracks, from a command and the base's yaw [rad]."""
        if self.heading_gain <= 0:
            return command
        error = np.angle(np.exp(1j * (command[:, 1] - base_yaw)))  # wrapped to (-pi, pi]
        rate = np.clip(self.heading_gain * error, *self.command_yaw_rad_s)
        return np.stack([command[:, 0], rate], axis=1)

    def observe(self, p: Proprio, last_action: np.ndarray, command: np.ndarray,
                phase: np.ndarray | None = None) -> np.ndarray:
        parts = [p.ang_vel, p.gravity, command, p.joint_pos, p.joint_vel, last_action]
        return np.concatenate(parts if phase is None else [*parts, phase], axis=1)

    def reward(self, p: Proprio, layout: WalkLayout, command: np.ndarray, action: np.ndarray,
               last_action: np.ndarray, torque: np.ndarray, touchdown_air: np.ndarray,
               fell: np.ndarray, clearance: np.ndarray | None = None,
               foot_speed: np.ndarray | None = None,
               tracked: np.ndarray | None = None) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """(total, per-term) rewards, (n,) each; touchdown_air (n, feet) [s] is 0 but at touchdown;
        clearance (n, feet) [m] each foot's height over its ground, foot_speed (n, feet) its
        horizontal speed [m/s] (needed when `rewards.foot_clearance` is not 0); tracked (n, 3) the
        forward, lateral and yaw velocity the tracking terms compare with the command (the
        `tracking_cycles` window's mean), None: the instantaneous ones of p."""
        w = self.rewards
        vx, vy, wz = (p.lin_vel[:, 0], p.lin_vel[:, 1], p.ang_vel[:, 2]) if tracked is None else tracked.T
        lin_err = (command[:, 0] - vx) ** 2 + vy**2
        terms = {
            "tracking_lin_vel": w.tracking_lin_vel * np.exp(-lin_err / self.tracking_sigma_m_s**2),
            "tracking_yaw": w.tracking_yaw * np.exp(-((command[:, 1] - wz) ** 2) / self.yaw_sigma_rad_s**2),
            "lin_vel_z": w.lin_vel_z * p.lin_vel[:, 2] ** 2,
            "ang_vel_xy": w.ang_vel_xy * np.sum(p.ang_vel[:, :2] ** 2, axis=1),
            "orientation": w.orientation * np.sum(p.gravity[:, :2] ** 2, axis=1),
            "base_height": w.base_height * (p.height - layout.nominal_height) ** 2,
            "torques": w.torques * np.sum(torque**2, axis=1),
            "action_rate": w.action_rate * np.sum((action - last_action) ** 2, axis=1),
            "feet_air_time": w.feet_air_time * np.sum(
                np.where(touchdown_air > 0, touchdown_air - self.air_time_target_s, 0.0), axis=1)
            * (command[:, 0] > 0.02),
            "termination": w.termination * fell,
        }
        if w.foot_clearance:
            assert clearance is not None and foot_speed is not None
            low = np.minimum(clearance - self.clearance_target_m, 0.0)
            terms["foot_clearance"] = w.foot_clearance * np.sum(low**2 * np.tanh(2.0 * foot_speed), axis=1)
        return sum(terms.values()), terms


@dataclass(frozen=True)
class Proprio:
    """What the base and joints do, (n, ...) each, in the base frame where it applies."""

    lin_vel: np.ndarray  # (n, 3) [m/s]
    ang_vel: np.ndarray  # (n, 3) [rad/s]
    gravity: np.ndarray  # (n, 3) unit gravity direction
    joint_pos: np.ndarray  # (n, nu) relative to nominal [rad]
    joint_vel: np.ndarray  # (n, nu) [rad/s]
    height: np.ndarray  # (n,) base height above the ground under it [m]
    yaw: np.ndarray  # (n,) heading of the base's x axis in the world [rad]


@dataclass(frozen=True)
class WalkLayout:
    """Index maps into qpos/qvel/ctrl, resolved by name once."""

    base_qpos: int  # free joint's qpos address
    base_dof: int
    joint_qpos: np.ndarray  # (nu,) qpos address of each actuator's joint
    joint_dof: np.ndarray
    nominal_ctrl: np.ndarray  # (nu,)
    nominal_joint_pos: np.ndarray
    nominal_height: float
    foot_geoms: np.ndarray  # geom ids of the feet
    foot_radius: np.ndarray

    @staticmethod
    def from_model(graph: BodyGraph, model: mujoco.MjModel) -> WalkLayout:
        free = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE.value]
        if not free:
            from robots.errors import UserError

            raise UserError(f"{graph.name} has no floating base: the walk task needs one (task=hop for the hopper)")
        joints = model.actuator_trnid[:, 0]
        key = model.key(NOMINAL_KEY)
        feet = np.array([model.geom(f).id for f in graph.meta.feet], dtype=int)
        return WalkLayout(
            base_qpos=int(model.jnt_qposadr[free[0]]), base_dof=int(model.jnt_dofadr[free[0]]),
            joint_qpos=model.jnt_qposadr[joints].copy(), joint_dof=model.jnt_dofadr[joints].copy(),
            nominal_ctrl=key.ctrl.copy(), nominal_joint_pos=key.qpos[model.jnt_qposadr[joints]].copy(),
            nominal_height=float(graph.meta.base_height_m), foot_geoms=feet,
            foot_radius=model.geom_size[feet, 0].copy() if len(feet) else np.zeros(0),
        )


def proprio(layout: WalkLayout, qpos: np.ndarray, qvel: np.ndarray, ground_z: np.ndarray | float = 0.0) -> Proprio:
    """The base and joint state from MuJoCo's qpos/qvel; height is above ground_z [m]."""
    quat = qpos[:, layout.base_qpos + 3 : layout.base_qpos + 7]
    mat = quat_to_mat(quat)
    return Proprio(
        lin_vel=inverse_rotated(mat, qvel[:, layout.base_dof : layout.base_dof + 3]),
        ang_vel=qvel[:, layout.base_dof + 3 : layout.base_dof + 6].copy(),  # MuJoCo: body frame
        gravity=-mat[:, 2, :],  # Rᵀ (0, 0, -1): the world's down in the body frame
        joint_pos=qpos[:, layout.joint_qpos] - layout.nominal_joint_pos,
        joint_vel=qvel[:, layout.joint_dof].copy(),
        height=qpos[:, layout.base_qpos + 2] - ground_z,
        yaw=yaw(quat),
    )
