"""A robot as a body graph: bodies are nodes, joints (with their actuators) are edges.

One source, a model file (MJCF or URDF) plus `robot.yaml` (see `robots.meta`), gives
every engine its model: `robot_spec()` is the MuJoCo spec of the robot alone (the one
Pinocchio is built from, `robots.pinocchio_bridge`), `world_spec(ground)` adds the
ground (a plane, or what a `GroundBuilder` such as `transfer.terrain.board(terrain)`
adds), and `compile(ground)` returns the `MjModel` the simulator runs.

    graph = load_robot("littledog")
    model = graph.compile()                  # MjModel with ground, actuators, keyframe
    graph.body("trunk").mass, [j.name for j in graph.joints]
    graph.nominal_qpos(model)                # the standing pose of robot.yaml

The nodes and edges are read from the compiled model, so they state exactly what MuJoCo
simulates (inferred inertias included). The ground geom is always named `terrain` and
the nominal pose is the keyframe `nominal`, so Params and resets never use indices.
"""

from __future__ import annotations

import functools
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from robots.errors import UserError, did_you_mean
from robots.meta import ActuatorSpec, RobotMeta

log = logging.getLogger(__name__)

# adds the ground geom named TERRAIN_GEOM to a spec; returns the start x of the robot [m]
GroundBuilder = Callable[[mujoco.MjSpec, str], float]

TERRAIN_GEOM = "terrain"
NOMINAL_KEY = "nominal"
_JOINT_TYPES = {0: "free", 1: "ball", 2: "slide", 3: "hinge"}


@dataclass(frozen=True)
class BodyNode:
    """A rigid body: mass [kg], centre of mass and principal inertia in its frame."""

    name: str
    parent: str
    mass: float
    com: tuple[float, float, float]
    inertia: tuple[float, float, float]
    geoms: tuple[str, ...]
    is_foot: bool


@dataclass(frozen=True)
class JointEdge:
    """A joint from `parent` to `child`, with the actuator driving it, if any."""

    name: str
    type: str
    parent: str
    child: str
    axis: tuple[float, float, float]
    range: tuple[float, float] | None
    armature: float
    damping: float
    frictionloss: float
    actuator: ActuatorSpec | None


MIN_BODY_MASS_KG = 1e-4
"""Below this a moving body is taken as a modelling gap (a missing <inertial>, a dummy link): a warning."""
MIN_ROBOT_MASS_KG = 0.01
"""Below this the whole robot is a modelling mistake: a failure of `s2r robot check`."""


class BodyGraph:
    """A robot: its metadata, MuJoCo specs built from one source, nodes and edges."""

    def __init__(self, meta: RobotMeta):
        self.meta = meta
        model = self.robot_model  # compile once up front: errors surface at load
        self.bodies = tuple(_body_nodes(model, meta))
        self.joints = tuple(_joint_edges(model, meta))
        for warning in self.light_bodies() + self.mass_problems():
            log.warning("%s: %s", meta.name, warning)

    def light_bodies(self) -> list[str]:
        """Bodies that carry joints or geoms but (almost) no mass (often URDF dummy links)."""
        light = [b for b in self.bodies if b.mass < MIN_BODY_MASS_KG and (b.geoms or self._jointed(b.name))]
        if not light:
            return []
        names = ", ".join(f"{b.name} ({b.mass:.3g} kg)" for b in light[:4]) + (" ..." if len(light) > 4 else "")
        return [f"{len(light)} of {len(self.bodies)} bodies are nearly massless (< {MIN_BODY_MASS_KG:g} kg): "
                f"{names}; give them masses and inertias in the model file"]

    def mass_problems(self) -> list[str]:
        """The robot as a whole is nearly massless: what it simulates is no robot (a `robot check` failure)."""
        total = sum(b.mass for b in self.bodies)
        if total >= MIN_ROBOT_MASS_KG:
            return []
        return [f"the robot is nearly massless ({total:.3g} kg in all, < {MIN_ROBOT_MASS_KG:g} kg): set the "
                f"masses and inertias of its links in the model file"]

    def _jointed(self, body: str) -> bool:
        return any(j.child == body for j in self.joints)

    @property
    def name(self) -> str:
        return self.meta.name

    @functools.cached_property
    def robot_model(self) -> mujoco.MjModel:
        return _compile(self.robot_spec(), self.meta.model)

    def robot_spec(self) -> mujoco.MjSpec:
        """A fresh spec of the robot alone: free joint, joint and actuator properties."""
        spec = _parse(self.meta.model)
        spec.option.timestep = self.meta.timestep_s
        base = self._base_body(spec)
        has_free = any(j.type == mujoco.mjtJoint.mjJNT_FREE for j in base.joints)
        if self.meta.floating_base and not has_free:
            # a free joint must come first in its body
            for joint in list(base.joints):
                spec.delete(joint)
            base.add_freejoint(name="root")
        for joint in spec.joints:
            if joint.type == mujoco.mjtJoint.mjJNT_FREE:
                continue
            act = self.meta.actuator_for(joint.name)
            if act is not None:
                _drive(spec, joint, act, self.meta.timestep_s)
        names = {g.name for g in spec.geoms}
        for foot in self.meta.feet:
            if foot not in names:
                raise UserError(
                    f"{self.meta.model.name}: foot geom {foot!r} not found"
                    f"{did_you_mean(foot, names)}; fix 'feet' in robot.yaml"
                )
        return spec

    def world_spec(self, ground: GroundBuilder | None = None) -> mujoco.MjSpec:
        """The robot on the ground (a plane, or what ground adds), with its keyframe."""
        spec = self.robot_spec()
        spec.worldbody.add_light(pos=[0, 0, 3], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
        x0 = ground(spec, TERRAIN_GEOM) if ground is not None else _plane(spec, TERRAIN_GEOM)
        floor = spec.geom(TERRAIN_GEOM)
        floor.friction = [self.meta.ground.friction, 0.005, 0.0001]
        g = self.meta.ground
        if g.stiffness_n_m is not None:
            # MuJoCo's direct solref: (-stiffness, -damping). Its soft contact is a
            # spring-damper in constraint space scaled by the impedance d (modeling.rst,
            # eq:solref_direct), not the seed's linear ground. priority makes the
            # ground's parameters (not the foot's) govern contacts.
            floor.solref = [-g.stiffness_n_m, -(g.damping_n_s_m or 0.0)]
            floor.priority = 1
        model = _compile(spec, self.meta.model)
        qpos = self._nominal_qpos(model, x0)
        spec.add_key(name=NOMINAL_KEY, qpos=qpos, ctrl=self._nominal_ctrl(model, qpos))
        return spec

    def compile(self, ground: GroundBuilder | None = None) -> mujoco.MjModel:
        return _compile(self.world_spec(ground), self.meta.model)

    def nominal_qpos(self, model: mujoco.MjModel) -> np.ndarray:
        return model.key(NOMINAL_KEY).qpos.copy()

    def body(self, name: str) -> BodyNode:
        return _named(self.bodies, name, "body")

    def joint(self, name: str) -> JointEdge:
        return _named(self.joints, name, "joint")

    @property
    def actuated_joints(self) -> tuple[JointEdge, ...]:
        return tuple(j for j in self.joints if j.actuator is not None)

    def _base_body(self, spec: mujoco.MjSpec) -> mujoco.MjsBody:
        if self.meta.base_body is None:
            children = spec.worldbody.bodies
            if not children:
                raise UserError(f"{self.meta.model}: the model has no bodies")
            return children[0]
        body = spec.body(self.meta.base_body)
        if body is None:
            names = [b.name for b in spec.bodies]
            raise UserError(
                f"{self.meta.model.name}: base body {self.meta.base_body!r} not found"
                f"{did_you_mean(self.meta.base_body, names)}; fix 'base_body' in robot.yaml"
            )
        return body

    def _nominal_ctrl(self, model: mujoco.MjModel, qpos: np.ndarray) -> np.ndarray:
        """Servo set-points holding the nominal pose; zero for torque motors."""
        ctrl = np.zeros(model.nu)
        for i in range(model.nu):
            joint = model.actuator_trnid[i, 0]
            spec = self.meta.actuator_for(model.joint(joint).name)
            if spec is not None and spec.kind != "motor":
                ctrl[i] = qpos[model.jnt_qposadr[joint]]
        return ctrl

    def _nominal_qpos(self, model: mujoco.MjModel, x0: float = 0.0) -> np.ndarray:
        qpos = model.qpos0.copy()
        for j in range(model.njnt):
            adr = model.jnt_qposadr[j]
            if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE.value:
                qpos[adr : adr + 3] = [x0, 0.0, self.meta.base_height_m]
                qpos[adr + 3 : adr + 7] = [1.0, 0.0, 0.0, 0.0]
            elif model.jnt_type[j] in (mujoco.mjtJoint.mjJNT_HINGE.value, mujoco.mjtJoint.mjJNT_SLIDE.value):
                qpos[adr] = self.meta.nominal_angle(model.joint(j).name)
        return qpos


def _plane(spec: mujoco.MjSpec, name: str) -> float:
    spec.worldbody.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05], condim=3)
    return 0.0


def _parse(path: Path) -> mujoco.MjSpec:
    try:
        return mujoco.MjSpec.from_file(str(path))
    except ValueError as err:
        msg = " ".join(str(err).split())
        raise UserError(f"{path.name}: MuJoCo cannot parse the model file: {msg}") from None


def _compile(spec: mujoco.MjSpec, path: Path) -> mujoco.MjModel:
    try:
        return spec.compile()
    except ValueError as err:
        msg = " ".join(str(err).split())
        raise UserError(f"{path.name}: MuJoCo cannot compile the model: {msg}") from None


def _drive(spec: mujoco.MjSpec, joint: mujoco.MjsJoint, act: ActuatorSpec, dt: float) -> None:
    """Set the joint's passive properties and add its actuator, named like the joint."""
    joint.armature = act.armature
    joint.damping = [act.damping, 0.0, 0.0] if np.ndim(joint.damping) else act.damping
    joint.frictionloss = act.frictionloss
    a = spec.add_actuator(name=joint.name, target=joint.name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    a.gear = [act.gear, 0, 0, 0, 0, 0]
    limit = act.torque_limit_nm
    if act.kind == "pd":
        a.set_to_position(kp=act.kp, kv=act.kd)
    elif act.kind == "dcmotor":
        if limit <= 0 or act.velocity_limit_rad_s <= 0:
            raise UserError(
                f"actuator for {joint.name!r}: a dcmotor needs torque_limit_nm and "
                "velocity_limit_rad_s (stall torque and no-load speed) in robot.yaml"
            )
        k = act.voltage_v / act.velocity_limit_rad_s  # back-EMF constant [V·s/rad]
        r = k * act.voltage_v / limit  # winding resistance [Ω]
        # torque-space PD inside the driver; Vmax = supply gives τ ≤ K(V − Kω)/R
        a.set_to_dcmotor(
            motorconst=[k, k],
            resistance=r,
            controller=[act.kp, 0.0, act.kd, 0.0, 0.0, act.voltage_v],
            ctrlspec=1,
        )
        limit = 0.0  # the torque-speed line is the limit
    else:
        a.set_to_motor()
        a.ctrlrange = [-limit, limit]
        a.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    if limit > 0:
        a.forcerange = [-limit, limit]
        a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    if act.ctrl_range is not None:
        a.ctrlrange = list(act.ctrl_range)
        a.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    elif act.kind != "motor" and joint.limited == mujoco.mjtLimited.mjLIMITED_TRUE:
        a.ctrlrange = list(joint.range)
        a.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    if act.max_delay_s > 0 or act.delay_s > 0:
        a.nsample = max(1, math.ceil(max(act.max_delay_s, act.delay_s) / dt) + 1)
        a.delay = act.delay_s


def _body_nodes(model: mujoco.MjModel, meta: RobotMeta):
    feet = set(meta.feet)
    for b in range(1, model.nbody):
        geoms = tuple(model.geom(g).name for g in np.flatnonzero(model.geom_bodyid == b))
        yield BodyNode(
            name=model.body(b).name,
            parent=model.body(model.body_parentid[b]).name or "world",
            mass=float(model.body_mass[b]),
            com=tuple(model.body_ipos[b].tolist()),
            inertia=tuple(model.body_inertia[b].tolist()),
            geoms=geoms,
            is_foot=bool(feet & set(geoms)),
        )


def _joint_edges(model: mujoco.MjModel, meta: RobotMeta):
    for j in range(model.njnt):
        body = model.jnt_bodyid[j]
        dof = model.jnt_dofadr[j]
        name = model.joint(j).name
        yield JointEdge(
            name=name,
            type=_JOINT_TYPES[int(model.jnt_type[j])],
            parent=model.body(model.body_parentid[body]).name or "world",
            child=model.body(body).name,
            axis=tuple(model.jnt_axis[j].tolist()),
            range=tuple(model.jnt_range[j].tolist()) if model.jnt_limited[j] else None,
            armature=float(model.dof_armature[dof]),
            damping=float(model.dof_damping[dof]),
            frictionloss=float(model.dof_frictionloss[dof]),
            actuator=meta.actuator_for(name) if model.jnt_type[j] != 0 else None,
        )


def _named(items, name: str, kind: str):
    for item in items:
        if item.name == name:
            return item
    names = [i.name for i in items]
    raise UserError(f"unknown {kind} {name!r}{did_you_mean(name, names)}")


def load_robot(name_or_path: str | Path) -> BodyGraph:
    """The BodyGraph of a shipped or user robot by name, or of a robot.yaml path."""
    from robots.meta import load_meta
    from robots.registry import find_robot

    return BodyGraph(load_meta(find_robot(name_or_path)))
