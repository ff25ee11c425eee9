"""The LittleDog trot: diagonal leg pairs, feet on half-ellipses, analytic leg IK, PD only.

    graph = load_robot("littledog")
    model = graph.compile()
    data = mujoco.MjData(model); mujoco.mj_resetDataKeyframe(model, data, model.key("nominal").id)
    trot = TrotController(graph, model, TrotGait(step_length_m=0.025))
    data.ctrl[:] = trot(np.array([data.time]), data.qpos[None], data.qvel[None])[0]
    # ... then 5 mj_step calls (100 Hz set-points, PD servos at 500 Hz inside MuJoCo)

Semantics. Each leg follows a foot path in its hip frame (origin at the hip abduction
joint, axes of the trunk): the diagonal pairs FL+HR and FR+HL are half a period apart.
In stance (the first `duty` of a leg's cycle) the foot slides backward on a straight line
from +L/2 to -L/2 at `stance_height_m` below the hip; in swing it returns forward on the
upper half of an ellipse of half-axes L/2 and `step_height_m`. An analytic 3-joint IK
turns foot positions into joint set-points; the actuators are MuJoCo position servos, so
the controller only sends angles (the "ellipses with IK, PD only" of the Stanford paper).
Two small feedback terms keep it classic and readable: foot heights are offset by the
hip's height error from the trunk's roll and pitch (levelling), and the left and right
strides differ in proportion to the yaw error from world +x (heading). The step length
ramps up from zero over `ramp_s`, so the first call from the standing pose is smooth.

Vectorized: every argument has a leading env axis and all maths is numpy broadcasting, so
one call serves many environments; the controller holds no state (time comes in).

Geometry comes from the compiled model by name: `<leg>_hip` (a child of the base body)
at the abduction joint, `<leg>_thigh` at the flexion joint, `<leg>_shin` at the knee and
the foot geom `<leg>_foot`; the links must be straight along -z at zero angles (checked:
ValueError otherwise). Actuators are matched to joints by name.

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

from robots.graph import BodyGraph

logger = logging.getLogger(__name__)

LEGS = ("FL", "FR", "HL", "HR")
PHASE_OFFSET = {"FL": 0.0, "HR": 0.0, "FR": 0.5, "HL": 0.5}
"""Cycle offset of each leg [cycles]: the diagonal pairs are half a period apart."""
LEG_JOINTS = ("hip_abd", "hip_flex", "knee")


@dataclass(frozen=True)
class TrotGait:
    """Trot parameters; lengths in the hip frame."""

    period_s: float = 0.3
    """Duration of one full cycle of a leg [s]."""
    step_length_m: float = 0.025
    """Fore-aft length L of the foot path [m]; no-slip speed L / (duty · period).

    LittleDog's default walks at about 0.65 of its no-slip 0.167 m/s (10.7 cm/s on flat
    ground): the stance legs lag their set-points under the body's weight."""
    step_height_m: float = 0.025
    """Peak foot lift of the swing half-ellipse [m]."""
    stance_height_m: float | None = None
    """Hip-to-foot-centre height in stance [m]; None: that of robot.yaml's nominal pose."""
    duty: float = 0.5
    """Fraction of the cycle a foot is in stance (0.5: a pure trot)."""
    ramp_s: float = 0.6
    """The step length ramps linearly from 0 over this time [s]."""
    level_gain: float = 1.0
    """Fraction of the hips' height error from roll/pitch added to the foot heights [-]."""
    heading_gain: float = 3.0
    """Relative stride difference left/right per radian of yaw error [1/rad]."""


@dataclass(frozen=True)
class LegGeometry:
    """Kinematics of the legs, stacked over LEGS: arrays of shape (4, 3) or (4,) [m]."""

    hip_pos: np.ndarray
    """Abduction joint in the base frame."""
    thigh_offset: np.ndarray
    """Flexion joint in the hip (abduction) frame."""
    thigh_length: np.ndarray
    shin_length: np.ndarray
    """Knee to foot-geom centre."""

    @classmethod
    def from_model(cls, model: mujoco.MjModel, base_body: str) -> LegGeometry:
        """Read the geometry by body and geom name; ValueError if the legs are not straight."""
        hip, thigh, l1, l2 = [], [], [], []
        base_id = model.body(base_body).id
        for leg in LEGS:
            if model.body_parentid[model.body(f"{leg}_hip").id] != base_id:
                raise ValueError(f"body {leg}_hip must be a child of the base body {base_body!r}")
            knee = model.body(f"{leg}_shin").pos
            foot = model.geom(f"{leg}_foot").pos
            for name, vec in ((f"{leg}_shin", knee), (f"{leg}_foot", foot)):
                if np.abs(vec[:2]).max() > 1e-9 or vec[2] >= 0:
                    raise ValueError(f"{name} must sit straight below its joint (pos={vec})")
            hip.append(model.body(f"{leg}_hip").pos)
            thigh.append(model.body(f"{leg}_thigh").pos)
            l1.append(-knee[2])
            l2.append(-foot[2])
        return cls(np.array(hip), np.array(thigh), np.array(l1), np.array(l2))


def leg_fk(q: np.ndarray, geo: LegGeometry) -> np.ndarray:
    """Foot-centre positions in the hip frames [m], (..., 4, 3), of joint angles (..., 4, 3)."""
    q1, q2, q3 = q[..., 0], q[..., 1], q[..., 2]
    o = geo.thigh_offset
    # rotations about y map (0, 0, -l) to (-l sin q, 0, -l cos q)
    fx = o[:, 0] - geo.thigh_length * np.sin(q2) - geo.shin_length * np.sin(q2 + q3)
    fz = o[:, 2] - geo.thigh_length * np.cos(q2) - geo.shin_length * np.cos(q2 + q3)
    fy = np.broadcast_to(o[:, 1], fx.shape)
    c, s = np.cos(q1), np.sin(q1)
    return np.stack([fx, c * fy - s * fz, s * fy + c * fz], axis=-1)


def leg_ik(p: np.ndarray, geo: LegGeometry) -> np.ndarray:
    """Joint angles (abd, flex, knee) [rad], (..., 4, 3), putting the feet at p (..., 4, 3).

    Knee-behind-hip branch (knee <= 0). Out-of-reach targets give the nearest
    stretched leg (the cosines are clipped), never NaN.
    """
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    o = geo.thigh_offset
    # abduction: the rotated foot must lie in the leg plane, y' = c y + s z = o_y
    r = np.maximum(np.hypot(y, z), 1e-9)
    q1 = np.arctan2(z, y) + np.arccos(np.clip(o[:, 1] / r, -1.0, 1.0))
    c, s = np.cos(q1), np.sin(q1)
    px = x - o[:, 0]
    pz = -s * y + c * z - o[:, 2]
    l1, l2 = geo.thigh_length, geo.shin_length
    cos_knee = (px**2 + pz**2 - l1**2 - l2**2) / (2 * l1 * l2)
    q3 = -np.arccos(np.clip(cos_knee, -1.0, 1.0))
    q2 = np.arctan2(-px, -pz) - np.arctan2(l2 * np.sin(q3), l1 + l2 * np.cos(q3))
    return np.stack([q1, q2, q3], axis=-1)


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
        if speed_m_s is not None:
            gait = dataclasses.replace(gait, step_length_m=speed_m_s * gait.duty * gait.period_s)
        if not 0.0 < gait.duty < 1.0 or gait.period_s <= 0:
            raise ValueError(f"need 0 < duty < 1 and period_s > 0, got {gait}")
        self.gait = gait
        self.nu = model.nu
        base = graph.meta.base_body or model.body(1).name
        self.geometry = LegGeometry.from_model(model, base)
        root = next(
            (j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE),
            None,
        )
        if root is None or model.jnt_bodyid[root] != model.body(base).id:
            raise ValueError(f"the trot needs a free joint on the base body {base!r}")
        self._quat_adr = int(model.jnt_qposadr[root]) + 3
        names = [model.actuator(i).name for i in range(model.nu)]
        wanted = [f"{leg}_{j}" for leg in LEGS for j in LEG_JOINTS]
        missing = sorted(set(wanted) - set(names))
        if missing or len(names) != len(wanted):
            raise ValueError(
                f"the trot drives exactly the actuators {wanted}; model has {names}"
                + (f" (missing {missing})" if missing else "")
            )
        self._columns = np.array([names.index(n) for n in wanted])  # (12,) leg-major
        self._phase = np.array([PHASE_OFFSET[leg] for leg in LEGS])
        self._left = np.array([1.0 if leg.endswith("L") else -1.0 for leg in LEGS])  # +1 left side
        # the path is centred on the nominal pose's feet (LittleDog: under the hips)
        q0 = np.array([[graph.meta.nominal_angle(f"{leg}_{j}") for j in LEG_JOINTS] for leg in LEGS])
        self._foot0 = leg_fk(q0, self.geometry)
        if gait.stance_height_m is not None:
            self._foot0[:, 2] = -gait.stance_height_m
        logger.debug("trot %s, legs %s", gait, self.geometry)

    def foot_targets(self, time_s: np.ndarray, qpos: np.ndarray, stride_scale: np.ndarray | None = None) -> np.ndarray:
        """Foot-centre targets in the hip frames [m], (nenv, 4, 3); stride_scale (nenv,) scales L."""
        g = self.gait
        w, x, y, z = np.moveaxis(qpos[:, self._quat_adr : self._quat_adr + 4], -1, 0)
        yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
        ramp = np.clip(time_s / g.ramp_s, 0.0, 1.0) if g.ramp_s > 0 else np.ones_like(time_s)
        # positive yaw (turned left) -> longer left strides turn it back right
        stride = (
            g.step_length_m
            * ramp[:, None]
            * (1.0 + g.heading_gain * np.clip(yaw, -0.3, 0.3)[:, None] * self._left)
        )  # (nenv, 4)
        if stride_scale is not None:
            stride = stride * np.asarray(stride_scale)[:, None]
        phase = np.mod(time_s[:, None] / g.period_s + self._phase, 1.0)
        stance = phase < g.duty
        s_stance = phase / g.duty
        s_swing = (phase - g.duty) / (1.0 - g.duty)
        fore = np.where(stance, 0.5 - s_stance, -0.5 * np.cos(np.pi * s_swing)) * stride
        lift = np.where(stance, 0.0, g.step_height_m * np.sin(np.pi * s_swing))
        # hip height error in the world from roll and pitch: third row of R(quat)
        r20, r21 = 2 * (x * z - w * y), 2 * (y * z + w * x)
        r22 = 1 - 2 * (x * x + y * y)
        hips = self.geometry.hip_pos
        dz = r20[:, None] * hips[:, 0] + r21[:, None] * hips[:, 1] + (r22[:, None] - 1) * hips[:, 2]
        targets = np.broadcast_to(self._foot0, (len(time_s), 4, 3)).copy()
        targets[..., 0] += fore
        targets[..., 2] += lift + g.level_gain * dz
        return targets

    def __call__(self, time_s: np.ndarray, qpos: np.ndarray, qvel: np.ndarray,
                 stride_scale: np.ndarray | None = None) -> np.ndarray:
        """(nenv,), (nenv, nq), (nenv, nv) -> (nenv, nu) joint position set-points [rad].

        time_s is the time since the gait started [s] (a scalar broadcasts); qvel is
        not used (it completes the controller signature); stride_scale (nenv,) scales
        each environment's stride (0: trot in place).
        """
        qpos = np.asarray(qpos, dtype=float)
        if qpos.ndim != 2:
            raise ValueError(f"qpos must be (nenv, nq), got shape {qpos.shape}")
        time_s = np.broadcast_to(np.asarray(time_s, dtype=float), qpos.shape[:1])
        q = leg_ik(self.foot_targets(time_s, qpos, stride_scale), self.geometry)  # (nenv, 4, 3)
        ctrl = np.empty((qpos.shape[0], self.nu))
        ctrl[:, self._columns] = q.reshape(len(qpos), -1)
        return ctrl
