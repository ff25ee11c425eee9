"""Test rigs: the robot hung from its base (fixed base), for excitation logs.

    model = hung_model(graph)                  # no free joint: the base is welded in the air
    sim = Sim(graph, 1, models=[model])        # excite the legs without touching anything
    is_hung(model, graph)                      # True: qpos holds only the leg joints

A floating-base robot's legs are identified best with the base fixed, in the air: no
contact forces (unknown to a torque regressor) and no falls. The rig is the robot's own
spec with the free joint removed and the base placed `height_m` above the origin, level;
there is no ground, so contact, friction and terrain Params name nothing on it. Its
keyframe `nominal` holds the standing joint angles of robot.yaml, like the world model's.
"""

from __future__ import annotations

import mujoco
import numpy as np

from robots.graph import NOMINAL_KEY, BodyGraph

_FREE = mujoco.mjtJoint.mjJNT_FREE


def hung_spec(graph: BodyGraph, height_m: float = 1.0) -> mujoco.MjSpec:
    """graph's robot spec with its base welded `height_m` above the origin, level."""
    spec = graph.robot_spec()
    base = spec.body(graph.meta.base_body) if graph.meta.base_body else spec.worldbody.bodies[0]
    for joint in list(base.joints):
        if joint.type == _FREE:
            spec.delete(joint)
    base.pos = [0.0, 0.0, height_m]
    base.quat = [1.0, 0.0, 0.0, 0.0]
    model = spec.compile()
    qpos = model.qpos0.copy()
    for j in range(model.njnt):
        if model.jnt_type[j] in (mujoco.mjtJoint.mjJNT_HINGE.value, mujoco.mjtJoint.mjJNT_SLIDE.value):
            qpos[model.jnt_qposadr[j]] = graph.meta.nominal_angle(model.joint(j).name)
    ctrl = np.zeros(model.nu)
    for i in range(model.nu):
        joint = model.actuator_trnid[i, 0]
        act = graph.meta.actuator_for(model.joint(joint).name)
        if act is not None and act.kind != "motor":
            ctrl[i] = qpos[model.jnt_qposadr[joint]]
    spec.add_key(name=NOMINAL_KEY, qpos=qpos, ctrl=ctrl)
    return spec


def hung_model(graph: BodyGraph, height_m: float = 1.0) -> mujoco.MjModel:
    return hung_spec(graph, height_m).compile()


def is_hung(model: mujoco.MjModel) -> bool:
    """True if the model has no free joint (a fixed-base rig or a fixed-base robot)."""
    return not np.any(model.jnt_type == _FREE.value)
