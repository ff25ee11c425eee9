"""A trot for any legged robot of the body graph: feet on half-ellipses, closed-form leg IK, PD only.

    graph = load_robot("littledog")
    model = graph.compile()
    data = mujoco.MjData(model); mujoco.mj_resetDataKeyframe(model, data, model.key("nominal").id)
    trot = TrotController(graph, model, TrotGait())       # sizes scaled to the robot's legs
    data.ctrl[:] = trot(np.array([data.time]), data.qpos[None], data.qvel[None])[0]
    # ... then 5 mj_step calls (100 Hz set-points, PD servos at 500 Hz inside MuJoCo)

Semantics. The legs are those of robot.yaml's feet (`robots.legs`: chains
from the base, hips, lengths and nominal pose read from the graph). Each leg follows a
foot path in its hip frame (origin at the hip abduction joint, axes of the base); the
legs' cycle offsets are `Legs.phase`: four legs trot in diagonal pairs (FL+HR, FR+HL half
a period apart), two alternate, six walk a tripod.
In stance (the first `duty` of a leg's cycle) the foot slides backward on a straight line
from +L/2 to -L/2 at `stance_height_m` below the hip; in swing it returns forward on the
upper half of an ellipse of half-axes L/2 and `step_height_m`. An analytic 3-joint IK
turns foot positions into joint set-points; the actuators are MuJoCo position servos, so
the controller only sends angles (the "ellipses with IK, PD only" of the Stanford paper).
Two small feedback terms keep it classic and readable: foot heights are offset by the
hip's height error from the trunk's roll and pitch (levelling), and the left and right
strides differ in proportion to the yaw error from world +x (heading). The step length
ramps up from zero over `ramp_s`, so the first call from the standing pose is smooth.
Two optional velocity feedbacks (off in LittleDog's open-loop baseline, on in
`controller=trot`): `speed_gain` scales the strides by the forward speed error, and
`placement_gain` shifts every foot path by the velocity error times the stance time
(Raibert's foot placement: too slow puts the feet further back, a sideways drift puts
them sideways), which stops the crab walk of heavier robots.

Vectorized: every argument has a leading env axis and all maths is numpy broadcasting, so
one call serves many environments; the controller holds no state (time comes in).

Sizes scale with the leg (`TrotGait.scaled`): a size left None is LittleDog's (15 cm
legs: 2.5 cm stride and lift, 0.3 s cycle) times leg length / 15 cm, the cycle times the
square root of that ratio (the same Froude number), so LittleDog's numbers are its own
and a 43 cm Go1 leg steps 7.1 cm at 0.51 s. Actuators are matched to the leg joints
through the model's transmissions; actuators on no leg hold their nominal set-point.

Limits: a foot target out of reach gives the nearest stretched leg (clipped cosines, no
NaN); the heading term saturates at a yaw error of 0.3 rad; the trot is blind (no terrain
height, no foot placement), so on rough ground it drifts and can stub its feet.
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass

import mujoco
import numpy as np

from robots.errors import UserError
from robots.graph import NOMINAL_KEY, BodyGraph
from robots.legs import LegError, Legs, actuator_columns, leg_fk, leg_ik

logger = logging.getLogger(__name__)

REFERENCE_LEG_M = 0.15
"""LittleDog's thigh plus shin: the leg length the unscaled sizes are for [m]."""
STANCE_REACH = 0.97
"""The deepest stance, as a fraction of thigh plus shin: a straighter knee leaves the IK no room."""
WALK_FRACTION = 0.65
"""Forward speed of LittleDog's open-loop trot over its no-slip speed (10.7 of 16.7 cm/s, flat ground)."""


@dataclass(frozen=True)
class TrotGait:
    """Trot parameters; lengths in the hip frame."""

    period_s: float | None = None
    """Duration of one full cycle of a leg [s]; None: 0.3 s · sqrt(leg / 15 cm)."""
    step_length_m: float | None = None
    """Fore-aft length L of the foot path [m]; no-slip speed L / (duty · period); None: 2.5 cm · leg / 15 cm.

    LittleDog's default walks at about 0.65 of its no-slip 0.167 m/s (10.7 cm/s on flat
    ground): the stance legs lag their set-points under the body's weight."""
    step_height_m: float | None = None
    """Peak foot lift of the swing half-ellipse [m]; None: 2.5 cm · leg / 15 cm."""
    stance_height_m: float | None = None
    """Hip-to-foot-centre height in stance [m]; None: that of robot.yaml's nominal pose."""
    stance_scale: float = 1.0
    """The stance height times this [-]: above 1 the trunk stands taller (LittleDog 1.09: 13.5 cm hip
    to foot centre, the trunk 1.1 cm higher), within the leg's reach."""
    duty: float = 0.5
    """Fraction of the cycle a foot is in stance (0.5: a pure trot)."""
    ramp_s: float = 0.6
    """The step length ramps linearly from 0 over this time [s]."""
    level_gain: float = 1.0
    """Fraction of the hips' height error from roll/pitch added to the foot heights [-]."""
    heading_gain: float = 3.0
    """Relative stride difference left/right per radian of yaw error [1/rad]."""
    speed_gain: float = 0.0
    """Stride feedback on forward speed [-]: strides scale by 1 + gain · (v* − v) / v*, within [0, 2],
    v* = `WALK_FRACTION` of the no-slip speed. 0: open loop (LittleDog's baseline)."""
    placement_gain: float = 0.0
    """Foot placement on velocity error (Raibert) [-]: every foot path shifts by gain · (v − v_cmd) · stance
    time in the base's heading frame (v_cmd = (v*, 0)), within ±L; forward error speeds or slows the body,
    sideways error stops a crab walk. 0: off (LittleDog's baseline)."""

    def scaled(self, leg_length_m: float) -> TrotGait:
        """The gait with every size left None filled in for a leg of leg_length_m (module docstring)."""
        ratio = leg_length_m / REFERENCE_LEG_M
        return dataclasses.replace(
            self,
            period_s=0.3 * float(np.sqrt(ratio)) if self.period_s is None else self.period_s,
            step_length_m=0.025 * ratio if self.step_length_m is None else self.step_length_m,
            step_height_m=0.025 * ratio if self.step_height_m is None else self.step_height_m,
        )


class TrotController:
    """Joint set-points of a trot, (time, qpos, qvel) -> ctrl, for many envs at once.

    Args:
        graph: the robot (its base body and name).
        model: the compiled model the set-points are for (geometry, actuator order).
        gait: the trot parameters.
        speed_m_s: if given, overrides the step length with the no-slip stride of this
            forward speed, speed · duty · period [m/s].
    """

    def __init__(
        self,
        graph: BodyGraph,
        model: mujoco.MjModel,
        gait: TrotGait = TrotGait(),
        speed_m_s: float | None = None,
    ):
        base = graph.meta.base_body or model.body(1).name
        root = next(
            (j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE),
            None,
        )
        if root is None or model.jnt_bodyid[root] != model.body(base).id:
            raise LegError(f"the trot needs a free joint on the base body {base!r} of {graph.name} "
                           f"(robot.yaml: floating_base: true)")
        self.legs = Legs.from_model(graph, model)
        gait = gait.scaled(self.legs.leg_length_m)
        assert gait.period_s is not None and gait.step_length_m is not None and gait.step_height_m is not None
        self.period_s: float = gait.period_s
        if speed_m_s is not None:
            gait = dataclasses.replace(gait, step_length_m=speed_m_s * gait.duty * self.period_s)
        """The cycle of the resolved gait [s]."""
        if not 0.0 < gait.duty < 1.0 or self.period_s <= 0:
            raise ValueError(f"need 0 < duty < 1 and period_s > 0, got {gait}")
        self.gait = gait
        self.nu = model.nu
        self._quat_adr = int(model.jnt_qposadr[root]) + 3
        self._vel_adr = int(model.jnt_dofadr[root])
        self.walk_speed_m_s = WALK_FRACTION * float(gait.step_length_m or 0.0) / (gait.duty * self.period_s)
        """The speed the stride is for [m/s]: what speed feedback aims at."""
        self._columns = actuator_columns(model, self.legs).reshape(-1)  # (3 n,) leg-major
        self._hold = model.key(NOMINAL_KEY).ctrl.copy()
        self._phase = self.legs.phase
        self._left = self.legs.left  # +1 left side
        # the path is centred on the nominal pose's feet (LittleDog: under the hips)
        q0 = np.array([[graph.meta.nominal_angle(j) for j in names] for names in self.legs.joints])
        self._foot0 = leg_fk(q0, self.legs)
        if gait.stance_height_m is not None:
            self._foot0[:, 2] = -gait.stance_height_m
        reach = STANCE_REACH * (self.legs.thigh_length + self.legs.shin_length)
        top = float(np.min(np.sqrt(np.maximum(reach**2 - np.sum(self._foot0[:, :2] ** 2, axis=1), 0.0))
                           / -self._foot0[:, 2]))  # the deepest stance within reach, over this one
        if not 0.0 < gait.stance_scale <= top:
            raise UserError(f"stance_scale={gait.stance_scale:g}: use one in (0, {top:.2f}] (a stance of "
                            f"{-100 * self._foot0[:, 2].max():.1f} cm at 1, at most {STANCE_REACH:g} of the legs' "
                            f"{100 * reach.min() / STANCE_REACH:.1f} cm)")
        self.stance_rise_m = float(np.mean(-self._foot0[:, 2])) * (gait.stance_scale - 1.0)
        """How much higher the trunk stands than at stance_scale 1 [m]."""
        self._foot0[:, 2] *= gait.stance_scale
        logger.debug("trot %s, legs %s", gait, self.legs)

    def foot_targets(self, time_s: np.ndarray, qpos: np.ndarray, stride_scale: np.ndarray | None = None,
                     lift_scale: np.ndarray | None = None, stride_from_scale: np.ndarray | None = None) -> np.ndarray:
        """Foot-centre targets in the hip frames [m], (nenv, n, 3); stride_scale and lift_scale (nenv,)
        scale L and the swing height. stride_from_scale (nenv,): the scale of the half-cycle before
        (duty 0.5), so that every foot travels from ±L_from/2 to ∓L/2 without a jump when the
        stride changes at a half-cycle (`transfer.tasks.gait_prior.GaitHold`)."""
        g = self.gait
        assert g.step_length_m is not None and g.period_s is not None and g.step_height_m is not None
        w, x, y, z = np.moveaxis(qpos[:, self._quat_adr : self._quat_adr + 4], -1, 0)
        yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
        ramp = np.clip(time_s / g.ramp_s, 0.0, 1.0) if g.ramp_s > 0 else np.ones_like(time_s)
        # positive yaw (turned left) -> longer left strides turn it back right
        stride = (
            g.step_length_m
            * ramp[:, None]
            * (1.0 + g.heading_gain * np.clip(yaw, -0.3, 0.3)[:, None] * self._left)
        )  # (nenv, n)
        base_stride = stride
        if stride_scale is not None:
            stride = stride * np.asarray(stride_scale)[:, None]
        phase = np.mod(time_s[:, None] / g.period_s + self._phase, 1.0)
        stance = phase < g.duty
        s_stance = phase / g.duty
        s_swing = (phase - g.duty) / (1.0 - g.duty)
        if stride_from_scale is None:
            fore = np.where(stance, 0.5 - s_stance, -0.5 * np.cos(np.pi * s_swing)) * stride
        else:  # from +-L_from/2 (where the half-cycle before left the foot) to -+L/2
            start = 0.5 * base_stride * np.asarray(stride_from_scale)[:, None]
            span = start + 0.5 * stride
            fore = np.where(stance, start - s_stance * span, -start + span * 0.5 * (1.0 - np.cos(np.pi * s_swing)))
        lift = np.where(stance, 0.0, g.step_height_m * np.sin(np.pi * s_swing))
        if lift_scale is not None:
            lift = lift * np.asarray(lift_scale)[:, None]
        # hip height error in the world from roll and pitch: third row of R(quat)
        r20, r21 = 2 * (x * z - w * y), 2 * (y * z + w * x)
        r22 = 1 - 2 * (x * x + y * y)
        hips = self.legs.hip_pos
        dz = r20[:, None] * hips[:, 0] + r21[:, None] * hips[:, 1] + (r22[:, None] - 1) * hips[:, 2]
        targets = np.broadcast_to(self._foot0, (len(time_s), *self._foot0.shape)).copy()
        targets[..., 0] += fore
        targets[..., 2] += lift + g.level_gain * dz
        return targets

    def __call__(self, time_s: np.ndarray, qpos: np.ndarray, qvel: np.ndarray,
                 stride_scale: np.ndarray | None = None, lift_scale: np.ndarray | None = None,
                 stride_from_scale: np.ndarray | None = None) -> np.ndarray:
        """(nenv,), (nenv, nq), (nenv, nv) -> (nenv, nu) joint position set-points [rad].

        time_s is the time since the gait started [s] (a scalar broadcasts); qvel is
        read only by speed feedback (`TrotGait.speed_gain`); stride_scale (nenv,) scales
        each environment's stride (0: trot in place), lift_scale (nenv,) its swing height,
        stride_from_scale (nenv,) the stride of the half-cycle before (`foot_targets`).
        """
        qpos = np.asarray(qpos, dtype=float)
        if qpos.ndim != 2:
            raise ValueError(f"qpos must be (nenv, nq), got shape {qpos.shape}")
        time_s = np.broadcast_to(np.asarray(time_s, dtype=float), qpos.shape[:1])
        return self.set_points(self.plan(time_s, qpos, qvel, stride_scale, lift_scale, stride_from_scale))

    def plan(self, time_s: np.ndarray, qpos: np.ndarray, qvel: np.ndarray,
             stride_scale: np.ndarray | None = None, lift_scale: np.ndarray | None = None,
             stride_from_scale: np.ndarray | None = None) -> np.ndarray:
        """Foot-centre targets in the hip frames [m], (nenv, n, 3), with the speed and placement feedback."""
        g = self.gait
        feedback_on = self.walk_speed_m_s > 0 and (g.speed_gain > 0 or g.placement_gain > 0)
        if feedback_on:
            w, x, y, z = np.moveaxis(qpos[:, self._quat_adr : self._quat_adr + 4], -1, 0)
            yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
            vx, vy = qvel[:, self._vel_adr], qvel[:, self._vel_adr + 1]
            v = np.cos(yaw) * vx + np.sin(yaw) * vy  # forward, in the heading frame
            v_side = -np.sin(yaw) * vx + np.cos(yaw) * vy
        if feedback_on and g.speed_gain > 0:
            feedback = np.clip(1.0 + g.speed_gain * (1.0 - v / self.walk_speed_m_s), 0.0, 2.0)
            stride_scale = feedback if stride_scale is None else feedback * np.asarray(stride_scale)
        if stride_from_scale is not None and g.duty != 0.5:
            raise ValueError(f"a stride held per half-cycle needs a pure trot (duty 0.5), got duty {g.duty:g}")
        targets = self.foot_targets(time_s, qpos, stride_scale, lift_scale, stride_from_scale)
        if feedback_on and g.placement_gain > 0:
            assert g.step_length_m is not None and g.period_s is not None
            ramp = np.clip(time_s / g.ramp_s, 0.0, 1.0) if g.ramp_s > 0 else np.ones_like(time_s)
            stance_s, reach = g.duty * g.period_s, g.step_length_m
            shift = g.placement_gain * stance_s * np.stack([v - ramp * self.walk_speed_m_s, v_side], axis=-1)
            targets[..., :2] += np.clip(shift, -reach, reach)[:, None, :]
        return targets

    def set_points(self, targets: np.ndarray) -> np.ndarray:
        """(nenv, nu) joint set-points [rad] that put the feet on targets (nenv, n, 3) of the hip frames."""
        q = leg_ik(targets, self.legs)  # (nenv, n, 3)
        ctrl = np.repeat(self._hold[None], len(targets), axis=0)
        ctrl[:, self._columns] = q.reshape(len(targets), -1)
        return ctrl
