"""Compile a robot's MjSpec to a Pinocchio model, and convert states between the two.

  robot = to_pinocchio(spec)                     # spec: mujoco.MjSpec of the robot alone
  q = robot.q_from_mujoco(data.qpos)
  v = robot.v_from_mujoco(data.qpos, data.qvel)
  tau_pin = pinocchio.rnea(robot.model, robot.model.createData(), q, v, a)
  qfrc = robot.tau_to_mujoco(data.qpos, tau_pin)  # generalized force in MuJoCo's dofs

Construction path. The model is built directly from the compiled MjModel (addJoint and
appendBodyToJoint with body_pos/quat, jnt_pos/axis, body_ipos/iquat, mass, inertia and
dof_armature), not by round-tripping through ``spec.to_xml()`` and
``pin.buildModelFromMJCF``. Measured with MuJoCo 4.0.1 and pin 4.1.0, the round trip
(explicit inertials written back, geoms dropped) fails the 1e-6 check: ``to_xml`` writes
6 significant digits, so inferred inertias come back rounded (M off by 4e-7, bias forces
by 1.6e-6 on a 3-joint arm). Its parser also turns several joints in one body into one
``Composite_<name>`` joint (no name match), offsets hinge coordinates by ``ref``
(q = qpos - ref), and reads files only, not XML strings. The direct build keeps every
value in double precision; the engines then agree to ~1e-15.

Conventions (q, v are Pinocchio's; qpos, qvel MuJoCo's):
  * Joint order: Pinocchio's joints are added in MuJoCo's body order, but the maps are
    built by joint name (``PinocchioRobot.from_models``), so a model parsed elsewhere
    (URDF, MJCF) with another depth-first order works too. Unnamed MuJoCo joints are
    called ``mj_joint<id>``.
  * Quaternions: MuJoCo stores (w, x, y, z), Pinocchio (x, y, z, w), for free and
    ball joints alike. The reorder is part of the qpos -> q index map.
  * Free joint velocity: MuJoCo's linear part is the world-frame velocity of the body
    origin, its angular part is in the body (local) frame; Pinocchio's free flyer has
    both in the local frame. So v = T(q) qvel with T = P blockdiag(R^T, I, I, ...),
    R the base rotation and P the dof permutation. T is orthogonal, hence
    generalized forces map back as qfrc = T^T tau and M_mujoco = T^T M_pin T.
  * Accelerations: a = T qacc + dT/dt qvel, and dT/dt qvel = (-w x v_local, 0, ...)
    on the free flyer's linear block (d/dt R^T = -[w_local]x R^T).
  * Joint ``ref`` (MuJoCo's qpos0 of hinges/slides) is folded into the joint placement,
    so hinge and slide coordinates and limits are identical in both engines.
  * Armature: dof_armature is copied to ``model.armature``; pin 4.1's crba, rnea and
    aba already include it (do not add it a second time). Armature on a free joint's
    linear dofs acts in MuJoCo's world frame, Pinocchio's in the local frame; both
    agree only if it is the same on the three axes (a warning is logged otherwise).
"""

from __future__ import annotations

import dataclasses
import logging
import re
from typing import TYPE_CHECKING

import mujoco
import numpy as np

if TYPE_CHECKING:
    import pinocchio

logger = logging.getLogger(__name__)

_FREE, _BALL = int(mujoco.mjtJoint.mjJNT_FREE), int(mujoco.mjtJoint.mjJNT_BALL)
_SLIDE, _HINGE = int(mujoco.mjtJoint.mjJNT_SLIDE), int(mujoco.mjtJoint.mjJNT_HINGE)
_WXYZ_TO_XYZW = np.array([1, 2, 3, 0])


def import_pinocchio():
    """Imports pinocchio, or raises ImportError saying how to install it."""
    try:
        import pinocchio
    except ImportError as err:
        raise ImportError(
            "robots.pinocchio_bridge needs Pinocchio, a core dependency: pip install pin (or `make install`)"
        ) from err
    return pinocchio


def _rotation(qpos: np.ndarray, qadr: int) -> np.ndarray:
    """(3, 3) world-from-body rotation of the free joint whose qpos starts at qadr."""
    quat = np.asarray(qpos[qadr + 3 : qadr + 7], dtype=float)
    mat = np.empty(9)
    mujoco.mju_quat2Mat(mat, quat / np.linalg.norm(quat))
    return mat.reshape(3, 3)


def _pin_joint_type(shortname: str, nq: int) -> int | None:
    """The MuJoCo joint type a Pinocchio joint model corresponds to, or None."""
    kind = shortname.removeprefix("JointModel")
    if kind == "FreeFlyer":
        return _FREE
    if kind == "Spherical" and nq == 4:  # not SphericalZYX (Euler angles)
        return _BALL
    if re.fullmatch(r"R[XYZ]|RevoluteUnaligned", kind):
        return _HINGE
    if re.fullmatch(r"P[XYZ]|PrismaticUnaligned", kind):
        return _SLIDE
    return None


def joint_name(model: mujoco.MjModel, jnt: int) -> str:
    """MuJoCo joint name, or ``mj_joint<id>`` for an unnamed joint."""
    return model.joint(jnt).name or f"mj_joint{jnt}"


@dataclasses.dataclass(frozen=True)
class PinocchioRobot:
    """A Pinocchio model of a MuJoCo robot plus the maps between their coordinates.

    Attributes:
        model: the Pinocchio model (gravity copied from ``opt.gravity``).
        floating: whether the robot has a free joint (a free-flyer root in Pinocchio).
        q_index: (nq,) int; ``q = qpos[q_index]`` (quaternions reordered to xyzw).
        v_index: (nv,) int; Pinocchio dof i is MuJoCo dof ``v_index[i]``.
        free_joints: (qposadr, dofadr) in MuJoCo of each free joint.
    """

    model: pinocchio.Model
    floating: bool
    q_index: np.ndarray
    v_index: np.ndarray
    free_joints: tuple[tuple[int, int], ...]

    @classmethod
    def from_models(cls, mj_model: mujoco.MjModel, pin_model: pinocchio.Model) -> PinocchioRobot:
        """Matches joints by name; raises ValueError if the joint sets or types differ.

        Assumes Pinocchio's hinge/slide coordinate equals MuJoCo's qpos: true for
        ``build_model`` and for URDF parsed by both engines, not for
        ``pin.buildModelFromMJCF`` on joints with a nonzero ``ref``.
        """
        pin_ids = {name: i for i, name in enumerate(pin_model.names) if i > 0}
        mj_names = [joint_name(mj_model, j) for j in range(mj_model.njnt)]
        missing, extra = set(mj_names) - set(pin_ids), set(pin_ids) - set(mj_names)
        if missing or extra:
            raise ValueError(
                f"joint names differ: only in MuJoCo {sorted(missing)}, only in Pinocchio {sorted(extra)}"
            )
        q_index = np.zeros(pin_model.nq, dtype=int)
        v_index = np.zeros(pin_model.nv, dtype=int)
        free = []
        for j, name in enumerate(mj_names):
            jm = pin_model.joints[pin_ids[name]]
            qadr, dadr, jtype = mj_model.jnt_qposadr[j], mj_model.jnt_dofadr[j], int(mj_model.jnt_type[j])
            if _pin_joint_type(jm.shortname(), jm.nq) != jtype:
                raise ValueError(
                    f"joint {name!r}: Pinocchio's {jm.shortname()} (nq={jm.nq}) does not match "
                    f"MuJoCo's {mujoco.mjtJoint(jtype).name}; unbounded (URDF 'continuous') and "
                    "composite joints have no MuJoCo counterpart, build with to_pinocchio()"
                )
            local_q = {_FREE: np.r_[0, 1, 2, 3 + _WXYZ_TO_XYZW], _BALL: _WXYZ_TO_XYZW}.get(jtype, [0])
            q_index[jm.idx_q : jm.idx_q + jm.nq] = qadr + np.asarray(local_q)
            v_index[jm.idx_v : jm.idx_v + jm.nv] = dadr + np.arange(jm.nv)
            if jtype == _FREE:
                free.append((int(qadr), int(dadr)))
        return cls(pin_model, bool(free), q_index, v_index, tuple(free))

    def q_from_mujoco(self, qpos: np.ndarray) -> np.ndarray:
        """(nq,) MuJoCo qpos -> (nq,) Pinocchio q."""
        return np.asarray(qpos, dtype=float)[self.q_index]

    def velocity_map(self, qpos: np.ndarray) -> np.ndarray:
        """(nv, nv) matrix T(q) with v = T qvel. Orthogonal: its inverse is T.T."""
        t = np.eye(len(self.v_index))
        for qadr, dadr in self.free_joints:
            t[dadr : dadr + 3, dadr : dadr + 3] = _rotation(qpos, qadr).T
        return t[self.v_index]

    def v_from_mujoco(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """(nv,) MuJoCo qvel -> (nv,) Pinocchio v at configuration qpos."""
        return self.velocity_map(qpos) @ np.asarray(qvel, dtype=float)

    def velocity_drift(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """(nv,) dT/dt qvel in Pinocchio's dofs: -w x v_local on each free flyer's linear part."""
        drift = np.zeros(len(self.v_index))
        for qadr, dadr in self.free_joints:
            v_local = _rotation(qpos, qadr).T @ qvel[dadr : dadr + 3]
            drift[dadr : dadr + 3] = -np.cross(qvel[dadr + 3 : dadr + 6], v_local)
        return drift[self.v_index]

    def a_from_mujoco(self, qpos: np.ndarray, qvel: np.ndarray, qacc: np.ndarray) -> np.ndarray:
        """(nv,) MuJoCo qacc -> (nv,) Pinocchio a = T qacc + dT/dt qvel."""
        t = self.velocity_map(qpos)
        return t @ np.asarray(qacc, dtype=float) + self.velocity_drift(qpos, qvel)

    def tau_to_mujoco(self, qpos: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """(nv,) Pinocchio generalized force -> MuJoCo qfrc (T^T tau)."""
        return self.velocity_map(qpos).T @ np.asarray(tau, dtype=float)

    def matrix_to_mujoco(self, qpos: np.ndarray, mat: np.ndarray) -> np.ndarray:
        """(nv, nv) Pinocchio joint-space matrix (e.g. M) -> MuJoCo dofs (T^T M T)."""
        t = self.velocity_map(qpos)
        return t.T @ mat @ t


def to_pinocchio(spec: mujoco.MjSpec) -> PinocchioRobot:
    """Builds the Pinocchio model of the robot in ``spec`` (not modified).

    Args:
        spec: the robot alone: bodies, joints, geoms, maybe actuators and world geoms.

    Returns:
        The model, with one Pinocchio joint per MuJoCo joint, a body frame per body.

    Raises:
        ValueError: if a free joint is not on a child of the world body.
    """
    model = spec.copy().compile()
    return PinocchioRobot.from_models(model, build_model(model))


def build_model(model: mujoco.MjModel) -> pinocchio.Model:
    """Builds a pinocchio.Model from a compiled MjModel (see the module docstring)."""
    pin = import_pinocchio()
    if model.ntendon and np.any(model.tendon_armature):
        logger.warning("tendon armature adds to MuJoCo's M(q) and is not in the Pinocchio model")
    if model.neq:
        logger.warning("%d equality constraints are not in the Pinocchio model (tree only)", model.neq)
    out = pin.Model()
    out.name = model.names[: model.names.index(b"\0")].decode() or "robot"
    # body id -> (Pinocchio joint it is rigidly attached to, its pose in that joint's frame,
    # the id of its body frame)
    attach = {0: (0, pin.SE3.Identity(), 0)}
    armature, lower, upper = [], [], []
    for b in range(1, model.nbody):
        parent_joint, parent_pose, parent_frame = attach[model.body_parentid[b]]
        pose = parent_pose * _se3(pin, model.body_quat[b], model.body_pos[b])
        joint = parent_joint
        for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b]):
            jtype, anchor = int(model.jnt_type[j]), model.jnt_pos[j]
            axis, ref = model.jnt_axis[j], model.qpos0[model.jnt_qposadr[j]]
            if jtype == _FREE:
                if model.body_parentid[b] != 0:
                    raise ValueError(f"free joint {joint_name(model, j)!r} is not on a world child")
                placement, jmodel = pin.SE3.Identity(), pin.JointModelFreeFlyer()
            elif jtype == _BALL:
                placement, jmodel = pose * _se3(pin, None, anchor), pin.JointModelSpherical()
            else:
                # MuJoCo turns (slides) by qpos - ref about the anchor; folding -ref into
                # the placement gives Pinocchio MuJoCo's coordinate and limits.
                if jtype == _SLIDE:
                    offset = pin.SE3(np.eye(3), -ref * axis)
                    jmodel = _axis_joint(pin, "P", pin.JointModelPrismaticUnaligned, axis)
                else:
                    offset = pin.SE3(pin.AngleAxis(-ref, axis).matrix(), np.zeros(3))
                    jmodel = _axis_joint(pin, "R", pin.JointModelRevoluteUnaligned, axis)
                placement = pose * _se3(pin, None, anchor) * offset
            joint = out.addJoint(joint, jmodel, placement, joint_name(model, j))
            # body pose in the new joint's frame: T(-anchor) undoes the anchor offset
            pose = _se3(pin, None, -anchor) if jtype != _FREE else pin.SE3.Identity()
            dofs = slice(model.jnt_dofadr[j], model.jnt_dofadr[j] + jmodel.nv)
            armature.extend(model.dof_armature[dofs])
            if jtype in (_SLIDE, _HINGE) and model.jnt_limited[j]:
                lower.append(model.jnt_range[j, 0])
                upper.append(model.jnt_range[j, 1])
            else:
                lower.extend(out.lowerPositionLimit[-jmodel.nq :])
                upper.extend(out.upperPositionLimit[-jmodel.nq :])
            if jtype == _FREE and np.ptp(model.dof_armature[dofs][:3]) > 0:
                logger.warning(
                    "free joint %r: armature %s differs across the linear dofs; "
                    "Pinocchio applies it in the base frame, MuJoCo in the world "
                    "frame",
                    joint_name(model, j),
                    model.dof_armature[dofs][:3],
                )
        inertia = pin.Inertia(
            model.body_mass[b],
            model.body_ipos[b],
            _rot(model.body_iquat[b]) @ np.diag(model.body_inertia[b]) @ _rot(model.body_iquat[b]).T,
        )
        out.appendBodyToJoint(joint, pose.act(inertia), pin.SE3.Identity())
        name = model.body(b).name or f"mj_body{b}"
        frame = out.addBodyFrame(name, joint, pose, parent_frame)
        attach[b] = (joint, pose, frame)
    out.armature = np.asarray(armature, dtype=float)
    out.lowerPositionLimit = np.asarray(lower, dtype=float)
    out.upperPositionLimit = np.asarray(upper, dtype=float)
    gravity_off = model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_GRAVITY
    out.gravity = pin.Motion(np.zeros(3) if gravity_off else model.opt.gravity.copy(), np.zeros(3))
    return out


def _axis_joint(pin, prefix: str, unaligned, axis: np.ndarray):
    """JointModel{prefix}X/Y/Z for a positive unit axis, else the unaligned variant."""
    for i, letter in enumerate("XYZ"):
        if np.array_equal(axis, np.eye(3)[i]):
            return getattr(pin, f"JointModel{prefix}{letter}")()
    return unaligned(axis)


def _rot(quat: np.ndarray) -> np.ndarray:
    mat = np.empty(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, dtype=float))
    return mat.reshape(3, 3)


def _se3(pin, quat: np.ndarray | None, pos: np.ndarray):
    return pin.SE3(np.eye(3) if quat is None else _rot(quat), np.asarray(pos, dtype=float))
