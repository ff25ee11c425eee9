"""What `robots.importer` computes on the compiled model: nominal pose, base height, gains.

    qpos, depth = nominal_qpos(model, foot_ids, authored_pose, floating=True)
    base_height_m = base_height(model, qpos, foot_ids)
    entries, notes = actuator_entries(model, qpos, foot_ids, velocity_limits, hints, depth)

The model is the robot alone with its base at the origin (free joint at identity), so
positions are in the base frame [m]. The standing pose comes from damped least squares
on all legs at once (J stacked over the feet, base dofs fixed, joints clipped into their
ranges): each leg first reaches for a point one leg length (the sum of its segment
lengths) below its hip, xy weighted 10 times z, which measures how far down it gets
under the hip; then every foot goes under its hip (x of the leg's first pitch joint, y
of the foot in the seed pose) at STAND_FRACTION of the smallest such reach, so that the
trunk stands level. The seed bends the last two joints of each leg by (+0.3, -0.6) rad,
which keeps a straight leg out of its singularity and picks the knee-behind-hip branch
where the limits allow both.

Armature: a URDF has no rotor inertia, and an MJCF often none; a hinge without armature
gets ARMATURE_S2 × its torque limit (`default_armature`). Without it the stance legs
slide: MuJoCo solves contact forces with the mass matrix M, then implicitfast integrates
velocities with M + h·kd, so where h·kd is not small next to a joint's inertia M_ii the
velocity the contact asked for is not the one integrated. A bare knee has h·kd/M_ii
about 2 on every example-robot-data quadruped (0.66 on LittleDog with its armature), and
ANYmal B's stance feet slid backward at 12 cm/s at 0.36 of the friction force. The
reflected rotor inertia is real, and large next to a light shank.

Gains: see `actuator_entries`. The stance torque is the static one with the weight
shared by the feet in least-norm fashion (`stance_torques`); a robot whose stance needs
more than a torque limit is reported, not fixed.
"""

from __future__ import annotations

import logging
import re

import mujoco
import numpy as np

logger = logging.getLogger(__name__)

GAIN_ANGLE_RAD = 0.3  # kp·GAIN_ANGLE_RAD = torque limit
KD_RATIO = 20.0  # kd = kp / KD_RATIO
STABLE_KP = 0.25  # kp <= STABLE_KP·M_ii/dt²: ω·dt <= 0.5 for the explicit position term
STANCE_SAG_RAD = 0.05  # kp >= stance torque / STANCE_SAG_RAD
PLACEHOLDER_FACTOR = 20.0  # an effort limit over this many times weight x half the stance depth is a placeholder
STAND_FRACTION = 0.75  # foot depth below the hip / leg reach
ARMATURE_S2 = 4e-4
"""Default armature per N·m of torque limit [kg·m²/(N·m) = s²]: an unloaded drive
accelerates its reflected rotor at 1 / ARMATURE_S2 = 2500 rad/s² at peak torque. Menagerie's
Unitree Go1/Go2/A1 (0.01 kg·m², 23.7 N·m: 4.2e-4) and LittleDog (5e-4 kg·m², 1.47 N·m:
3.4e-4) agree over three decades of torque."""
LIMIT_MARGIN = 0.05  # fraction of a joint range the nominal pose keeps clear (at most 0.1)
_JOINT_TYPES = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
_FREE = int(mujoco.mjtJoint.mjJNT_FREE)


def _actuated(model: mujoco.MjModel) -> list[int]:
    return [j for j in range(model.njnt) if model.jnt_type[j] in _JOINT_TYPES]


def _bounds(model: mujoco.MjModel, j: int) -> tuple[float, float]:
    if not model.jnt_limited[j]:
        return -np.inf, np.inf
    lo, hi = model.jnt_range[j]
    margin = min(LIMIT_MARGIN * (hi - lo), 0.1)
    return lo + margin, hi - margin


def _chains(model: mujoco.MjModel, foot_ids: list[int]) -> list[list[int]]:
    """Per foot, its hinge/slide joints from the base down."""
    chains = []
    for g in foot_ids:
        joints, body = [], model.geom_bodyid[g]
        while body > 0:
            joints += [
                j
                for j in range(model.njnt)
                if model.jnt_bodyid[j] == body and model.jnt_type[j] in _JOINT_TYPES
            ][::-1]
            body = model.body_parentid[body]
        chains.append(joints[::-1])
    return chains


def _hip(data: mujoco.MjData, chain: list[int]) -> np.ndarray:
    """Anchor of the leg's first pitch joint (axis along the base's y), else its first joint."""
    pitch = [j for j in chain if abs(data.xaxis[j][1]) > 0.7]
    return data.xanchor[(pitch or chain)[0]].copy()


def _solve(model, data, qpos, foot_ids, targets, joints, weight=(1.0, 1.0, 1.0), iters=200) -> np.ndarray:
    """Weighted damped least squares on the joints' qpos so that the feet reach targets (F, 3)."""
    qadr, dadr = model.jnt_qposadr[joints], model.jnt_dofadr[joints]
    lo, hi = np.array([_bounds(model, j) for j in joints]).T
    jacp, w = np.zeros((3, model.nv)), np.tile(weight, len(foot_ids))
    for _ in range(iters):
        data.qpos[:] = qpos
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        err = w * (targets - data.geom_xpos[foot_ids]).ravel()
        rows = []
        for g in foot_ids:
            mujoco.mj_jacGeom(model, data, jacp, None, g)
            rows.append(jacp[:, dadr].copy())
        jac = w[:, None] * np.vstack(rows)
        step = np.linalg.solve(jac.T @ jac + 1e-4 * np.eye(len(joints)), jac.T @ err)
        step *= min(1.0, 0.2 / max(np.abs(step).max(), 1e-12))  # at most 0.2 per iteration
        qpos[qadr] = np.clip(qpos[qadr] + step, lo, hi)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    return qpos


def nominal_qpos(
    model: mujoco.MjModel, foot_ids: list[int], authored: dict[str, float], floating: bool
) -> tuple[np.ndarray, float]:
    """(qpos (nq,) with the base at the origin, foot depth below the hips [m], 0 if none)."""
    qpos = model.qpos0.copy()
    for j in range(model.njnt):
        adr = model.jnt_qposadr[j]
        if model.jnt_type[j] == _FREE:
            qpos[adr : adr + 7] = [0, 0, 0, 1, 0, 0, 0]
        elif model.jnt_type[j] in _JOINT_TYPES:
            lo, hi = _bounds(model, j)
            seed = authored.get(model.joint(j).name, qpos[adr])
            qpos[adr] = seed if lo <= seed <= hi else (np.clip(seed, lo, hi) if authored else (lo + hi) / 2)
    if authored or not floating or not foot_ids:
        return qpos, 0.0
    data = mujoco.MjData(model)
    chains = _chains(model, foot_ids)
    for chain in chains:
        for j, bend in zip(chain[-2:], (0.3, -0.6)[-len(chain[-2:]) :], strict=True):
            qpos[model.jnt_qposadr[j]] = np.clip(qpos[model.jnt_qposadr[j]] + bend, *_bounds(model, j))
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    hips = np.array(
        [_hip(data, c) if c else data.geom_xpos[g] for c, g in zip(chains, foot_ids, strict=True)]
    )
    targets = np.column_stack([hips[:, 0], data.geom_xpos[foot_ids, 1], hips[:, 2]])
    joints = sorted({j for c in chains for j in c})
    seed = qpos.copy()
    # the chain's segment lengths bound the reach; stay under the hip while reaching for it
    length = [
        np.linalg.norm(np.diff(np.vstack([data.xanchor[c], data.geom_xpos[g]]), axis=0), axis=1).sum()
        for c, g in zip(chains, foot_ids, strict=True)
    ]
    _solve(
        model, data, qpos.copy(), foot_ids, targets - np.outer(length, [0, 0, 1]), joints, (10.0, 10.0, 1.0)
    )
    reach = hips[:, 2] - data.geom_xpos[foot_ids, 2]
    depth = STAND_FRACTION * float(reach.min())
    qpos = _solve(model, data, seed, foot_ids, targets - [0, 0, depth], joints)
    for j in joints:
        qpos[model.jnt_qposadr[j]] = round(float(qpos[model.jnt_qposadr[j]]), 4)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    off = np.linalg.norm(data.geom_xpos[foot_ids, :2] - targets[:, :2], axis=1).max()
    logger.info(
        "nominal pose: feet %.3f m below the hips (reach %.3f m), at most %.3f m off under them",
        depth,
        reach.min(),
        off,
    )
    return qpos, depth


def lowest_z(model: mujoco.MjModel, data: mujoco.MjData, g: int) -> float:
    """World z of the lowest point of geom g [m]."""
    pos, rot, size = data.geom_xpos[g], data.geom_xmat[g].reshape(3, 3), model.geom_size[g]
    kind = mujoco.mjtGeom(model.geom_type[g])
    up = rot[2]  # world z of the geom's axes
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return pos[2] - size[0]
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return pos[2] - abs(up[2]) * size[1] - size[0]
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return pos[2] - abs(up[2]) * size[1] - size[0] * np.sqrt(max(0.0, 1 - up[2] ** 2))
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return pos[2] - float(np.abs(up) @ size)
    if kind == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
        return pos[2] - float(np.linalg.norm(up * size))
    if kind == mujoco.mjtGeom.mjGEOM_MESH:
        mesh = model.geom_dataid[g]
        verts = model.mesh_vert[
            model.mesh_vertadr[mesh] : model.mesh_vertadr[mesh] + model.mesh_vertnum[mesh]
        ]
        return pos[2] + float((verts @ rot.T)[:, 2].min())
    return pos[2]


def base_height(model: mujoco.MjModel, qpos: np.ndarray, foot_ids: list[int]) -> float:
    """Base height [m] that puts the lowest foot on z = 0, rounded up to 0.1 mm."""
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    feet = min(lowest_z(model, data, g) for g in foot_ids)
    others = [
        (lowest_z(model, data, g), model.geom(g).name or f"geom {g}")
        for g in range(model.ngeom)
        if g not in foot_ids and model.geom_conaffinity[g]
    ]
    if others and min(others)[0] < feet - 1e-3:
        logger.warning(
            "nominal pose: %s reaches %.3f m below the feet; the robot stands on it",
            min(others)[1],
            feet - min(others)[0],
        )
    return float(np.ceil(-feet * 1e4) / 1e4)


def stance_torques(model: mujoco.MjModel, data: mujoco.MjData, foot_ids: list[int]) -> np.ndarray:
    """(nv,) generalized forces the joints need to hold the pose in data on the feet.

    Static balance, qfrc_bias = tau + sum_f J_f^T F_f: the vertical foot forces F_f are
    the least-norm ones that carry the base dofs (tau = 0 there); tau is the rest.
    """
    free = [j for j in range(model.njnt) if model.jnt_type[j] == _FREE]
    if not free or not foot_ids:
        return data.qfrc_bias.copy()
    base = model.jnt_dofadr[free[0]] + np.arange(6)
    jacp, rows = np.zeros((3, model.nv)), []
    for g in foot_ids:
        mujoco.mj_jacGeom(model, data, jacp, None, g)
        rows.append(jacp[2].copy())
    jz = np.array(rows)  # (F, nv): foot heights' Jacobian
    forces = np.linalg.lstsq(jz[:, base].T, data.qfrc_bias[base], rcond=None)[0]
    if forces.min() < 0:
        logger.warning(
            "nominal pose: the centre of mass is outside the feet (foot forces %s N)", np.round(forces, 1)
        )
    return data.qfrc_bias - jz.T @ forces


def _group_pattern(names: list[str], all_names: list[str]) -> str:
    """'.*<common suffix>' if that matches exactly names among all_names, else 'a|b|c'."""
    if len(names) == 1:
        return re.escape(names[0])
    suffix = names[0]
    for n in names[1:]:
        while not n.endswith(suffix):
            suffix = suffix[1:]
    pattern = ".*" + re.escape(suffix)
    if suffix and {n for n in all_names if re.fullmatch(pattern, n)} == set(names):
        return pattern
    return "|".join(re.escape(n) for n in names)


def _summary(items: dict[str, str]) -> str:
    """'a, b: x; c: y' for {a: x, b: x, c: y}."""
    by_value: dict[str, list[str]] = {}
    for name, value in items.items():
        by_value.setdefault(value, []).append(name)
    return "; ".join(f"{', '.join(names)}: {value}" for value, names in by_value.items())


def default_armature(model: mujoco.MjModel, joint: int, torque_limit_nm: float) -> float:
    """The joint's own armature, else ARMATURE_S2 · torque limit for a hinge [kg·m²]; see the module docstring."""
    own = float(model.dof_armature[model.jnt_dofadr[joint]])
    if own > 0 or int(model.jnt_type[joint]) != int(mujoco.mjtJoint.mjJNT_HINGE):
        return own
    return float(f"{ARMATURE_S2 * torque_limit_nm:.3g}")


def actuator_entries(
    model: mujoco.MjModel,
    qpos: np.ndarray,
    foot_ids: list[int],
    velocity: dict[str, float],
    hints: dict,
    depth: float,
) -> tuple[list[dict], list[str]]:
    """robot.yaml `actuators`, one entry per group of joints with equal values; and notes.

    kp = max(torque limit / GAIN_ANGLE_RAD, stance torque / STANCE_SAG_RAD), at most
    STABLE_KP·M_ii/dt²; kd = kp / KD_RATIO; an authored position actuator's kp, kd win.
    M_ii includes the armature, `default_armature` where the model has none.
    """
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_forward(model, data)
    mass_matrix = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, mass_matrix)
    stance = stance_torques(model, data, foot_ids)
    lever = 0.5 * depth if depth > 0 else 0.1
    default_limit = float(f"{mujoco.mj_getTotalmass(model) * 9.81 * lever:.3g}")
    capped: dict[str, str] = {}
    weak: dict[str, str] = {}
    defaulted: list[str] = []
    placeholders: dict[str, str] = {}
    armatures: dict[str, str] = {}
    groups: dict[tuple, list[str]] = {}
    for j in _actuated(model):
        name, dof = model.joint(j).name, model.jnt_dofadr[j]
        limit = float(np.abs(model.jnt_actfrcrange[j]).max()) if model.jnt_actfrclimited[j] else 0.0
        limit = float(f"{limit or hints['limit'].get(name, 0.0):.6g}")
        if limit <= 0:
            limit = default_limit
            defaulted.append(name)
        elif name not in hints["gains"] and limit > PLACEHOLDER_FACTOR * default_limit:
            # e.g. Solo's URDF: 1000 N·m on a 2.5 kg robot; gains from it would shake the robot apart
            placeholders[name] = f"{limit:g} N·m"
            limit = default_limit
        if abs(stance[dof]) > limit:
            weak[name] = f"{abs(stance[dof]):.3g} > {limit:g} N·m"
        armature = default_armature(model, j, limit)
        if armature != model.dof_armature[dof]:
            armatures[name] = f"{armature:g} kg·m²"
        inertia = mass_matrix[dof, dof] + armature - model.dof_armature[dof]  # armature is diagonal
        kp, kd = hints["gains"].get(name, (0.0, 0.0))
        if name not in hints["gains"]:
            kp = max(limit / GAIN_ANGLE_RAD, abs(stance[dof]) / STANCE_SAG_RAD)
            cap = STABLE_KP * inertia / model.opt.timestep**2
            if kp > cap:
                capped[name] = f"{kp:.3g} -> {cap:.3g}" + (
                    " (effort limit a placeholder?)" if kp > 10 * cap else ""
                )
                kp = cap
            kp = float(f"{kp:.3g}")
            kd = float(f"{kp / KD_RATIO:.3g}")
        values = (
            kp,
            kd,
            limit,
            velocity.get(name, 0.0),
            armature,
            float(model.dof_damping[dof]),
            float(model.dof_frictionloss[dof]),
        )
        groups.setdefault(values, []).append(name)
    notes = []
    if defaulted:
        notes.append(
            f"no effort limit for {', '.join(defaulted)}; torque_limit_nm set to {default_limit:g} "
            "(robot weight x half the stance depth): set the real value in robot.yaml"
        )
    if placeholders:
        notes.append(
            f"effort limits over {PLACEHOLDER_FACTOR:g}x the robot's weight x half the stance depth taken for "
            f"placeholders and set to {default_limit:g} N·m: {_summary(placeholders)}; set the real values in robot.yaml"
        )
    if armatures:
        notes.append(
            f"no armature: reflected rotor inertia set to {ARMATURE_S2:g} s² x torque limit "
            f"(keeps the stance feet from sliding under implicit PD damping) at {_summary(armatures)}"
        )
    if weak:
        notes.append(f"the nominal stance needs more than the torque limit at {_summary(weak)}")
    if capped:
        notes.append(
            f"kp capped at {STABLE_KP}·M_ii/dt² (explicit position term stable) at {_summary(capped)}"
        )
    for note in notes:
        logger.warning(note)
    all_names = [model.joint(j).name for j in _actuated(model)]
    keys = ("kp", "kd", "torque_limit_nm", "velocity_limit_rad_s", "armature", "damping", "frictionloss")
    entries = []
    for group, names in groups.items():
        entry: dict = {"joints": _group_pattern(names, all_names), "kind": "pd"}
        entry.update({k: v for k, v in zip(keys, group, strict=True) if v or k in ("kp", "kd")})
        entries.append(entry)
    return entries, notes
