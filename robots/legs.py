"""Legs read from the body graph: chains from the base to each foot, their kinematics and gait phases.

    legs = Legs.from_model(graph, model)    # one leg per robot.yaml foot, in that order
    p = leg_fk(q, legs)                     # (..., n, 3) feet in the hip frames, of joint angles (..., n, 3)
    q = leg_ik(p, legs)                     # and back (closed form)
    legs.phase                              # (n,) trot/tripod cycle offsets from where the hips are
    body_length_m(model, "base")            # fore-aft extent of the base's geoms: speeds in body lengths/s

A leg is the chain of joints from the base body to the body carrying a foot geom of
robot.yaml's `feet`: three hinges, abduction about the hip's x axis, then flexion and
knee about y (either sign of each axis), every body in the chain aligned with the base
(identity orientation at zero angles), joints at their body's origin. That is the
layout of LittleDog, Solo, the Unitree robots, ANYmal and most 3-DoF-leg walkers; any
other leg gets one line saying which joint breaks it. Offsets between the joints may
point anywhere: lateral parts add up to the leg's sideways offset, fore-aft and
vertical parts make each link a length and a rest angle, so the closed-form IK of a
planar two-link leg after the abduction holds exactly.

The hip frame of a leg is the base frame moved to its abduction joint. Angles are in
the model's joint convention (an axis along -y flips the sign). The knee branch of the
IK is the one of robot.yaml's nominal pose, per leg.

Phases come from where the hips sit: the legs of each side sorted front to back, the
k-th pair one row; a leg's offset is half a cycle when its row index plus its side
(0 left, 1 right) is odd. Two legs walk in alternation, four trot (diagonal pairs), six
walk an alternating tripod.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from robots.errors import UserError
from robots.graph import BodyGraph

_HINGE = mujoco.mjtJoint.mjJNT_HINGE.value
_AXES = ("x", "y", "y")
_ROLES = ("abduction", "flexion", "knee")


class LegError(UserError, ValueError):
    """A robot whose legs the gait cannot drive; one line naming what to change."""


@dataclass(frozen=True)
class Legs:
    """Kinematics of n legs, stacked: arrays (n, 3) or (n,) [m, rad]."""

    names: tuple[str, ...]
    """Each leg's foot geom."""
    joints: tuple[tuple[str, str, str], ...]
    """Each leg's (abduction, flexion, knee) joint names."""
    hip_pos: np.ndarray
    """Abduction joint in the base frame."""
    thigh_offset: np.ndarray
    """Flexion joint in the hip (abduction) frame."""
    knee_offset: np.ndarray
    """Knee joint in the thigh (flexion) frame."""
    foot_offset: np.ndarray
    """Foot geom centre in the shank (knee) frame."""
    signs: np.ndarray
    """+1 or -1 per joint: the sign of its axis."""
    knee_sign: np.ndarray
    """-1: the knee bends backward (the planar knee angle is negative), +1 forward."""

    @property
    def n(self) -> int:
        return len(self.names)

    @property
    def lateral(self) -> np.ndarray:
        """Sideways offset of the foot from the abduction axis, in the abducted leg plane [m]."""
        return self.thigh_offset[:, 1] + self.knee_offset[:, 1] + self.foot_offset[:, 1]

    @property
    def thigh_length(self) -> np.ndarray:
        return np.hypot(self.knee_offset[:, 0], self.knee_offset[:, 2])

    @property
    def shin_length(self) -> np.ndarray:
        """Knee to foot-geom centre [m]."""
        return np.hypot(self.foot_offset[:, 0], self.foot_offset[:, 2])

    @property
    def thigh_rest(self) -> np.ndarray:
        """Angle of the thigh link from straight down at zero flexion [rad]."""
        return np.arctan2(-self.knee_offset[:, 0], -self.knee_offset[:, 2])

    @property
    def shin_rest(self) -> np.ndarray:
        return np.arctan2(-self.foot_offset[:, 0], -self.foot_offset[:, 2])

    @property
    def leg_length_m(self) -> float:
        """Thigh plus shin length, the mean over the legs [m]: what gaits and boards scale with."""
        return float(np.mean(self.thigh_length + self.shin_length))

    @property
    def left(self) -> np.ndarray:
        """+1 for a leg on the left (hip y > 0), -1 on the right."""
        return np.where(self.hip_pos[:, 1] > 0, 1.0, -1.0)

    @property
    def phase(self) -> np.ndarray:
        """Cycle offset of each leg [cycles] (module docstring)."""
        left = self.left > 0
        if left.sum() != (~left).sum():
            raise LegError(f"the gait needs legs in left/right pairs; {self.names} has {int(left.sum())} left and "
                           f"{int((~left).sum())} right hips")
        row = np.zeros(self.n, int)
        for side in (left, ~left):
            idx = np.flatnonzero(side)
            row[idx[np.argsort(-self.hip_pos[idx, 0], kind="stable")]] = np.arange(idx.size)
        return 0.5 * ((row + (~left).astype(int)) % 2)

    @classmethod
    def from_model(cls, graph: BodyGraph, model: mujoco.MjModel) -> Legs:
        """The legs of robot.yaml's feet; LegError (one line) if the robot has none the gait can drive."""
        base = graph.meta.base_body or model.body(1).name
        feet = tuple(graph.meta.feet)
        if not feet:
            raise LegError(f"{graph.name} has no feet: name its foot geoms in robot.yaml's `feet:` "
                           f"(robots/meta.py) to give it a gait")
        base_id = model.body(base).id
        nominal = {model.joint(j).name: graph.meta.nominal_angle(model.joint(j).name) for j in range(model.njnt)
                   if model.jnt_type[j] == _HINGE}
        rows = [_leg(model, base_id, foot, nominal) for foot in feet]
        return cls(feet, tuple(r[0] for r in rows), *(np.array([r[i] for r in rows]) for i in range(1, 7)))


def _leg(model: mujoco.MjModel, base_id: int, foot: str, nominal: dict[str, float]):
    """(joint names, hip, thigh, knee, foot offsets, signs, knee sign) of the leg ending at foot."""
    gid = model.geom(foot).id
    offset = model.geom_pos[gid].copy()
    chain: list[tuple[int, np.ndarray]] = []  # (joint, offset of the next joint or foot in its body's frame)
    body = int(model.geom_bodyid[gid])
    while body != base_id:
        if body == 0:
            raise LegError(f"foot {foot!r} is not on a body below the base {model.body(base_id).name!r}")
        if not np.allclose(model.body_quat[body], (1, 0, 0, 0), atol=1e-9):
            raise LegError(f"leg of {foot!r}: body {model.body(body).name!r} is turned against its parent; "
                           f"the gait needs leg bodies aligned with the base at zero angles")
        joints = [j for j in range(model.njnt) if model.jnt_bodyid[j] == body]
        if len(joints) > 1 or (joints and model.jnt_type[joints[0]] != _HINGE):
            raise LegError(f"leg of {foot!r}: body {model.body(body).name!r} has joints other than one hinge")
        if joints:
            if np.abs(model.jnt_pos[joints[0]]).max() > 1e-9:
                raise LegError(f"leg of {foot!r}: joint {model.joint(joints[0]).name!r} is off its body's origin")
            chain.append((joints[0], offset))
            offset = model.body_pos[body].copy()
        else:
            offset = offset + model.body_pos[body]
        body = int(model.body_parentid[body])
    chain.reverse()
    if len(chain) != 3:
        raise LegError(f"leg of {foot!r} has {len(chain)} joints; the gait needs 3 (abduction about x, "
                       f"flexion and knee about y)")
    signs = []
    for (j, _), axis, role in zip(chain, _AXES, _ROLES):
        a = model.jnt_axis[j]
        k = "xyz".index(axis)
        if abs(abs(a[k]) - 1.0) > 1e-6:
            raise LegError(f"leg of {foot!r}: the {role} joint {model.joint(j).name!r} turns about {a.round(3)}; "
                           f"the gait needs it about ±{axis}")
        signs.append(float(np.sign(a[k])))
    names = tuple(model.joint(j).name for j, _ in chain)
    hip = offset
    thigh, knee, foot_pos = (o for _, o in chain)
    # the planar knee angle of the nominal pose picks the IK branch
    rest_thigh = np.arctan2(-knee[0], -knee[2])
    rest_shin = np.arctan2(-foot_pos[0], -foot_pos[2])
    q_knee = signs[2] * nominal.get(names[2], 0.0) + rest_shin - rest_thigh
    return names, hip, thigh, knee, foot_pos, np.array(signs), -1.0 if q_knee <= 0 else 1.0


def leg_fk(q: np.ndarray, legs: Legs) -> np.ndarray:
    """Foot-centre positions in the hip frames [m], (..., n, 3), of joint angles (..., n, 3)."""
    q = q * legs.signs
    q1, q2, q3 = q[..., 0], q[..., 1], q[..., 2]
    o = legs.thigh_offset
    l1, l2 = legs.thigh_length, legs.shin_length
    # rotations about y map (0, 0, -l) to (-l sin a, 0, -l cos a); a link's rest angle adds to its joint's
    a1 = q2 + legs.thigh_rest
    a2 = q2 + q3 + legs.shin_rest
    fx = o[:, 0] - l1 * np.sin(a1) - l2 * np.sin(a2)
    fz = o[:, 2] - l1 * np.cos(a1) - l2 * np.cos(a2)
    fy = np.broadcast_to(legs.lateral, fx.shape)
    c, s = np.cos(q1), np.sin(q1)
    return np.stack([fx, c * fy - s * fz, s * fy + c * fz], axis=-1)


def leg_ik(p: np.ndarray, legs: Legs) -> np.ndarray:
    """Joint angles (abduction, flexion, knee) [rad], (..., n, 3), putting the feet at p (..., n, 3).

    The knee branch of the nominal pose. Out-of-reach targets give the nearest
    stretched leg (the cosines are clipped), never NaN.
    """
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    o = legs.thigh_offset
    # abduction: the rotated foot must lie in the leg plane, y' = c y + s z = lateral
    r = np.maximum(np.hypot(y, z), 1e-9)
    q1 = np.arctan2(z, y) + np.arccos(np.clip(legs.lateral / r, -1.0, 1.0))
    c, s = np.cos(q1), np.sin(q1)
    px = x - o[:, 0]
    pz = -s * y + c * z - o[:, 2]
    l1, l2 = legs.thigh_length, legs.shin_length
    cos_knee = (px**2 + pz**2 - l1**2 - l2**2) / (2 * l1 * l2)
    k3 = legs.knee_sign * np.arccos(np.clip(cos_knee, -1.0, 1.0))  # planar angle between the links
    k2 = np.arctan2(-px, -pz) - np.arctan2(l2 * np.sin(k3), l1 + l2 * np.cos(k3))
    q = np.stack([q1, k2 - legs.thigh_rest, k3 - legs.shin_rest + legs.thigh_rest], axis=-1)
    return q * legs.signs


def actuator_columns(model: mujoco.MjModel, legs: Legs) -> np.ndarray:
    """(n, 3) actuator index driving each leg joint; LegError naming a joint without one."""
    by_joint = {int(model.actuator_trnid[i, 0]): i for i in range(model.nu)
                if model.actuator_trntype[i] == mujoco.mjtTrn.mjTRN_JOINT}
    cols = np.zeros((legs.n, 3), int)
    for k, names in enumerate(legs.joints):
        for i, name in enumerate(names):
            j = model.joint(name).id
            if j not in by_joint:
                raise LegError(f"joint {name!r} has no actuator: add it to an `actuators:` entry of robot.yaml")
            cols[k, i] = by_joint[j]
    return cols


def body_length_m(model: mujoco.MjModel, base_body: str) -> float:
    """Fore-aft extent of the base body's geoms [m] (their bounding boxes, in the base frame)."""
    body = model.body(base_body).id
    ids = np.flatnonzero(model.geom_bodyid == body)
    if ids.size == 0:
        return 0.0
    lo, hi = np.inf, -np.inf
    for g in ids:
        centre, half = model.geom_aabb[g, :3], model.geom_aabb[g, 3:]
        mat = np.zeros(9)
        mujoco.mju_quat2Mat(mat, model.geom_quat[g])
        extent = np.abs(mat.reshape(3, 3)) @ half
        x = model.geom_pos[g, 0] + mat.reshape(3, 3)[0] @ centre
        lo, hi = min(lo, x - extent[0]), max(hi, x + extent[0])
    return float(hi - lo)
