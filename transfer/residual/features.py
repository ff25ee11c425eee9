"""What a residual model sees: per-joint and base features from qpos, qvel and commands.

    layout = JointLayout.from_model(graph, sim.model)     # actuated joints, by name
    joint, base = features(layout, qpos, qvel, ctrl, prev_ctrl, names=DEFAULT_FEATURES["mlp"])
    # joint: (n, J, F) in `names` order, base: (n, BASE_DIM)

One row of `joint` per actuated (hinge) joint, in actuator order:

| name         | meaning                                                  | unit  |
|--------------|----------------------------------------------------------|-------|
| `q_rel`      | q − q_nominal                                            | rad   |
| `qd`         | q̇                                                        | rad/s |
| `err`        | ctrl − q (set-point error; 0 for torque motors)          | rad   |
| `tau_pd_rel` | (kp (ctrl − q) − kd q̇) / torque limit: the servo's demand | –     |
| `qd_rel`     | q̇ / velocity limit: where a torque–speed line bites       | –     |
| `dctrl`      | ctrl − previous ctrl: what delays and rate limits see     | rad   |
| `axis`       | the joint axis in the base frame, nominal pose (3 columns)| –     |
| `anchor`     | the joint's position in the base frame, nominal pose, over the largest of them (3) | – |

`base` is the projected gravity, and the base's angular and linear velocity, all in the
base frame (zeros for a fixed base). The dimensionless columns are what lets one shared
per-joint module (the body-graph model) run on a robot with other gains and limits, and
`axis`/`anchor` (constant per joint: the body graph's node attributes) let it tell a
left hip from a right knee without a joint index, so it carries to another body plan. The
layout also holds each joint's torque scale (its torque limit, 1 N·m when unlimited),
in which the models express their output, and the body graph's joint adjacency.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from robots.errors import UserError, did_you_mean
from robots.graph import BodyGraph
from transfer.spatial import rotate_inverse

JOINT_FEATURES = ("q_rel", "qd", "err", "tau_pd_rel", "qd_rel", "dctrl", "axis", "anchor")
# per model kind: the MLP knows each joint by its input slot, so constant columns add nothing
DEFAULT_FEATURES = {"mlp": ("q_rel", "qd", "err", "tau_pd_rel", "qd_rel"),
                    "graph": ("q_rel", "qd", "err", "tau_pd_rel", "qd_rel", "axis", "anchor")}
_WIDTH = {"axis": 3, "anchor": 3}
BASE_DIM = 9
_FREE, _HINGE = mujoco.mjtJoint.mjJNT_FREE.value, mujoco.mjtJoint.mjJNT_HINGE.value


@dataclass(frozen=True)
class JointLayout:
    """Addresses and actuator constants of a model's actuated joints, (J,) arrays."""

    names: tuple[str, ...]
    actuator: np.ndarray  # ctrl column driving each joint
    qpos: np.ndarray  # qpos address
    dof: np.ndarray  # dof (qvel, qfrc_applied) address
    nominal: np.ndarray  # q of the nominal pose [rad]
    kp: np.ndarray  # [N·m/rad]; 0 for torque motors
    kd: np.ndarray  # [N·m·s/rad]
    torque_scale: np.ndarray  # torque limit [N·m]; 1 where unlimited
    velocity_scale: np.ndarray  # velocity limit [rad/s]; 10 where none is given
    position: np.ndarray  # bool: ctrl is a set-point (pd, dcmotor), else a torque
    adjacency: np.ndarray  # (J, J) row-normalized neighbours in the kinematic tree
    axis: np.ndarray  # (J, 3) joint axes in the base frame, nominal pose
    anchor: np.ndarray  # (J, 3) joint positions in the base frame over the largest norm
    base_qpos: int | None  # free joint's qpos address (None: fixed base)
    base_dof: int | None

    @property
    def num_joints(self) -> int:
        return len(self.names)

    @staticmethod
    def from_model(graph: BodyGraph, model: mujoco.MjModel) -> JointLayout:
        """The layout of every joint-transmission actuator of model (hinges only)."""
        names, acts = [], []
        for i in range(model.nu):
            j = int(model.actuator_trnid[i, 0])
            if model.actuator_trntype[i] != mujoco.mjtTrn.mjTRN_JOINT or model.jnt_type[j] != _HINGE:
                raise UserError(f"{graph.name}: actuator {model.actuator(i).name!r} does not drive a hinge; "
                                "residual models cover hinge-joint actuators only")
            names.append(model.joint(j).name)
            acts.append(i)
        joints = [model.joint(n).id for n in names]
        specs = [graph.meta.actuator_for(n) for n in names]
        kinds = [s.kind if s is not None else "motor" for s in specs]
        free = [j for j in range(model.njnt) if model.jnt_type[j] == _FREE]
        return JointLayout(
            names=tuple(names),
            actuator=np.array(acts, dtype=int),
            qpos=np.array([model.jnt_qposadr[j] for j in joints], dtype=int),
            dof=np.array([model.jnt_dofadr[j] for j in joints], dtype=int),
            nominal=np.array([graph.meta.nominal_angle(n) for n in names]),
            kp=np.array([s.kp if s is not None and k != "motor" else 0.0 for s, k in zip(specs, kinds)]),
            kd=np.array([s.kd if s is not None and k != "motor" else 0.0 for s, k in zip(specs, kinds)]),
            torque_scale=np.array([s.torque_limit_nm if s is not None and s.torque_limit_nm > 0 else 1.0
                                   for s in specs]),
            velocity_scale=np.array([s.velocity_limit_rad_s if s is not None and s.velocity_limit_rad_s > 0
                                     else 10.0 for s in specs]),
            position=np.array([k != "motor" for k in kinds]),
            adjacency=_adjacency(model, joints),
            **_geometry(graph, model, joints),
            base_qpos=int(model.jnt_qposadr[free[0]]) if free else None,
            base_dof=int(model.jnt_dofadr[free[0]]) if free else None,
        )


def _adjacency(model: mujoco.MjModel, joints: list[int]) -> np.ndarray:
    """Joints are neighbours when on one body, or when one's body is the nearest jointed ancestor of the other's."""
    body = [int(model.jnt_bodyid[j]) for j in joints]
    owner = {b: [k for k, bk in enumerate(body) if bk == b] for b in set(body)}
    adj = np.zeros((len(joints), len(joints)))
    for k, b in enumerate(body):
        for other in owner[b]:
            adj[k, other] = other != k
        parent = int(model.body_parentid[b])
        while parent > 0 and parent not in owner:
            parent = int(model.body_parentid[parent])
        for other in owner.get(parent, []):
            adj[k, other] = adj[other, k] = 1.0
    rows = adj.sum(1, keepdims=True)
    return np.divide(adj, rows, out=np.zeros_like(adj), where=rows > 0)


def _geometry(graph: BodyGraph, model: mujoco.MjModel, joints: list[int]) -> dict[str, np.ndarray]:
    """Joint axes and anchors in the base body's frame at the nominal keyframe."""
    from robots.graph import NOMINAL_KEY

    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(NOMINAL_KEY).id)
    mujoco.mj_kinematics(model, data)
    base = model.body(graph.meta.base_body).id if graph.meta.base_body else 1
    rot, origin = data.xmat[base].reshape(3, 3), data.xpos[base]
    axis = np.array([rot.T @ data.xaxis[j] for j in joints])
    anchor = np.array([rot.T @ (data.xanchor[j] - origin) for j in joints])
    size = np.linalg.norm(anchor, axis=1).max() if len(joints) else 1.0
    return {"axis": axis, "anchor": anchor / max(size, 1e-9)}


def feature_dim(names: Sequence[str]) -> int:
    """Columns of the joint features of names."""
    return sum(_WIDTH.get(n, 1) for n in names)


def check_features(names: Sequence[str]) -> tuple[str, ...]:
    bad = [n for n in names if n not in JOINT_FEATURES]
    if bad or not names:
        hint = did_you_mean(bad[0], list(JOINT_FEATURES)) if bad else ""
        raise UserError(f"residual features {list(names)}: unknown {bad or 'none given'}{hint}; "
                        f"choose from {', '.join(JOINT_FEATURES)}")
    return tuple(names)


def features(layout: JointLayout, qpos: np.ndarray, qvel: np.ndarray, ctrl: np.ndarray,
             prev_ctrl: np.ndarray | None = None, names: Sequence[str] = DEFAULT_FEATURES["graph"]
             ) -> tuple[np.ndarray, np.ndarray]:
    """Per-joint features (n, J, feature_dim(names)) and base features (n, BASE_DIM); see module docstring."""
    q, qd = qpos[:, layout.qpos], qvel[:, layout.dof]
    u = ctrl[:, layout.actuator]
    err = np.where(layout.position, u - q, 0.0)
    demand = np.where(layout.position, layout.kp * err - layout.kd * qd, u)
    du = u - (prev_ctrl[:, layout.actuator] if prev_ctrl is not None else u)
    static = lambda a: np.broadcast_to(a, (len(q), *a.shape))  # noqa: E731
    columns = {"q_rel": lambda: q - layout.nominal, "qd": lambda: qd, "err": lambda: err,
               "tau_pd_rel": lambda: demand / layout.torque_scale, "qd_rel": lambda: qd / layout.velocity_scale,
               "dctrl": lambda: du, "axis": lambda: static(layout.axis), "anchor": lambda: static(layout.anchor)}
    cols = [columns[n]() for n in check_features(names)]
    joint = np.concatenate([c if c.ndim == 3 else c[..., None] for c in cols], axis=-1)
    return joint, base_features(layout, qpos, qvel)


def base_features(layout: JointLayout, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
    """Gravity direction, angular and linear velocity in the base frame, (n, BASE_DIM)."""
    n = len(qpos)
    if layout.base_qpos is None or layout.base_dof is None:
        return np.zeros((n, BASE_DIM))
    quat = qpos[:, layout.base_qpos + 3 : layout.base_qpos + 7]
    quat = quat / np.linalg.norm(quat, axis=1, keepdims=True)
    down = np.broadcast_to(np.array([0.0, 0.0, -1.0]), (n, 3))
    d = layout.base_dof
    return np.concatenate([rotate_inverse(quat, down), qvel[:, d + 3 : d + 6],  # MuJoCo: angular in body frame
                           rotate_inverse(quat, qvel[:, d : d + 3])], axis=1)
