"""Import a third-party URDF or MJCF robot into a user robot folder the framework can run.

    from robots.importer import import_robot
    from robots.graph import load_robot

    folder = import_robot(Path("solo12.urdf"), "solo12", dest_root=Path("s2r_robots"))
    graph = load_robot(folder / "robot.yaml")    # model.xml + robot.yaml, checked
    model = graph.compile()                       # ground, PD actuators, keyframe "nominal"

What is written, under dest_root (default `robots.registry.user_dir()`):
  <name>/model.xml      MJCF that compiles stand-alone (MuJoCo parses the URDF, the spec is
                        repaired, fused by `fusestatic` and saved with `MjSpec.to_xml`)
  <name>/meshes/        the mesh, texture and height-field files it uses, copied
  <name>/robot.yaml     `robots.meta` format; the changes made on import are listed on top
  configs/robot/<name>.yaml   `name: <name>`, for the Hydra apps' search path
  configs/controller/<name>.yaml   its baseline controller (stand: hold the nominal pose)

What is decided, and how:
  * Feet: collision geoms of links (or geoms) whose name fully matches foot_pattern, with
    a joint between them and the base; `feet=[...]` (geom or link names) overrides.
    Unnamed foot geoms are named after their link (`FL_foot`, `<link>_foot`). Feet found
    means legged, and a legged robot gets a free joint ("root"); with no feet, pass
    floating=False (a fixed-base robot, e.g. an arm) or name the feet.
  * Nominal pose (`robots.import_pose`): an MJCF keyframe if there is one; else each
    joint at 0 (mid-range if 0 is outside it), then, for legged robots, damped least
    squares puts every foot under its hip pitch joint at 75 % of the leg's reach, 5 % of
    each range clear of the limits. base_height_m puts the lowest foot on the ground.
  * Actuators: a `pd` entry per group of equal joints; torque_limit_nm from the joint's
    actuatorfrcrange (URDF <limit effort>), velocity_limit_rad_s from <limit velocity>;
    kp = torque limit / 0.3 rad, raised where the stance torque would sag the joint more
    than 0.05 rad, capped at 0.25·M_ii/dt² (M_ii: the joint's inertia in the nominal
    pose, armature included) as MuJoCo integrates the position gain explicitly; kd =
    kp / 20. An MJCF's own position actuators give kp and kd instead. Damping and
    friction loss are the model's, copied so robot.yaml keeps them; so is armature, and a
    hinge without any gets 4e-4 s² x its torque limit (reflected rotor inertia: without it
    the stance feet slide under implicit PD damping; `robots.import_pose`).
  * Repairs (`robots.import_fixes`): package:// and relative mesh paths, .dae meshes
    dropped, invalid or missing inertias, round mesh feet made spheres, self-collision
    off; the integrator becomes implicitfast (PD damping implicit, stable at 2 ms).
    URDF visuals are not imported (MuJoCo's URDF parser discards them): model.xml shows
    the collision shapes.

Failure modes: every user mistake (missing or non-XML file, unknown format, missing mesh,
no feet found, target folder exists) is a `UserError` with a one-line fix. Nothing is
left behind on failure: the folder is built aside and moved into place at the end.
"""

from __future__ import annotations

import logging
import math
import re
import shutil
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import yaml

from robots import import_fixes as fixes
from robots import import_pose as pose
from robots.errors import UserError
from robots.registry import user_dir

logger = logging.getLogger(__name__)

DEFAULT_FOOT_PATTERN = r".*(FOOT|foot|Foot|_ankle|toe).*"
TIMESTEP_S = 0.002
CONTROL_DECIMATION = 4
_HINGE, _SLIDE = mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE
_FREE = mujoco.mjtJoint.mjJNT_FREE
_SUFFIXES = (".urdf", ".xml", ".mjcf")


def import_robot(
    source: Path,
    name: str,
    dest_root: Path | None = None,
    feet: list[str] | None = None,
    foot_pattern: str = DEFAULT_FOOT_PATTERN,
    floating: bool | None = None,
    overwrite: bool = False,
) -> Path:
    """Import the URDF or MJCF file `source` as robot `name`; returns its folder.

    Args:
        source: the model file (.urdf, or .xml/.mjcf with a <mujoco> root).
        name: the robot's name and folder name (letters, digits, _ and -).
        dest_root: where the robot folder and configs/robot/ go; default the user dir.
        feet: foot geom or link names; default: those matching foot_pattern.
        foot_pattern: regex (full match) for foot link or geom names.
        floating: add a free joint; default: if feet were found.
        overwrite: replace an existing robot folder of that name.

    Raises:
        UserError: see the module docstring.
    """
    source = Path(source)
    kind, velocity = _read_source(source)
    if not re.fullmatch(r"[A-Za-z][A-Za-z0-9_\-]*", name):
        raise UserError(f"robot name {name!r}: use letters, digits, '_' and '-', starting with a letter")
    dest_root = Path(dest_root) if dest_root is not None else user_dir()
    target = dest_root / name
    if target.exists() and not overwrite:
        raise UserError(f"{target} already exists; pass overwrite=True (--overwrite) or choose another name")
    if target.exists() and any(target.iterdir()) and not (target / "robot.yaml").is_file():
        raise UserError(
            f"{target} exists and is not a robot folder (no robot.yaml); remove it or choose another name"
        )

    spec = _parse(source)
    notes = fixes.resolve_assets(spec, source)
    notes += fixes.fix_inertias(spec, urdf=kind == "urdf")
    hints = _authored_hints(spec, source)
    notes += _strip_scene(spec)
    base = _base_body(spec, source)
    foot_geoms, more = fixes.find_feet(spec, base, foot_pattern, feet)
    notes += more
    if floating is not False and not foot_geoms:
        raise UserError(
            f"{source.name}: no foot links or geoms match {foot_pattern!r}; pass feet=[...] "
            "(--feet) with the foot geom or link names, or floating=False (--fixed-base)"
        )
    floating = bool(foot_geoms) if floating is None else floating
    notes += _set_base_joint(spec, base, floating)
    base.fuse = 0  # a fixed base would otherwise be fused into the world and lose its name
    notes += fixes.fit_foot_spheres(spec, foot_geoms)
    notes += fixes.filter_collisions(spec, foot_geoms)
    notes += fixes.name_geoms(spec)
    for joint in spec.joints:  # graph.py gives ctrlrange only to joints limited == TRUE
        if (
            joint.type in (_HINGE, _SLIDE)
            and joint.range[0] < joint.range[1]
            and joint.limited != mujoco.mjtLimited.mjLIMITED_FALSE
        ):
            joint.limited = mujoco.mjtLimited.mjLIMITED_TRUE
    if spec.option.integrator == mujoco.mjtIntegrator.mjINT_EULER:
        spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.timestep = TIMESTEP_S
    spec.modelname = name
    model = _compile(spec, source)

    feet_names = [g.name for g in foot_geoms]
    foot_ids = [model.geom(n).id for n in feet_names]
    qpos, depth = pose.nominal_qpos(model, foot_ids, hints["pose"], floating)
    base_height = pose.base_height(model, qpos, foot_ids) if floating else float(model.body_pos[1][2])
    actuators, gain_notes = pose.actuator_entries(model, qpos, foot_ids, velocity, hints, depth)
    notes += gain_notes
    angles = {
        re.escape(model.joint(j).name): round(float(qpos[model.jnt_qposadr[j]]), 4) + 0.0
        for j in range(model.njnt)
        if int(model.jnt_type[j]) in (_HINGE, _SLIDE)
    }
    meta = {
        "name": name,
        "model": "model.xml",
        "description": f"imported from {source.name} by robots.importer",
        "floating_base": floating,
        "base_body": base.name,
        "timestep_s": TIMESTEP_S,
        "control_decimation": CONTROL_DECIMATION,
        "base_height_m": base_height,
        "feet": feet_names,
        "nominal_pose": angles,
        "actuators": actuators,
    }
    dest_root.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{name}-", dir=dest_root))
    try:
        _write_model(spec, tmp)
        _write_yaml(tmp / "robot.yaml", meta, source, notes)
        _verify(tmp / "robot.yaml")
        if target.exists():
            shutil.rmtree(target)
        tmp.rename(target)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp)
    config = dest_root / "configs" / "robot" / f"{name}.yaml"
    config.parent.mkdir(parents=True, exist_ok=True)
    config.write_text(f"# imported from {source.resolve()}\nname: {name}\n")
    # the robot's baseline controller (controller: ${robot} in the apps' defaults)
    controller = dest_root / "configs" / "controller" / f"{name}.yaml"
    controller.parent.mkdir(parents=True, exist_ok=True)
    controller.write_text(_baseline(name, dest_root / name / "robot.yaml"))
    logger.info(
        "imported %s as %s into %s (%d changes noted in robot.yaml)", source, name, target, len(notes)
    )
    return target


def _baseline(name: str, robot_yaml: Path) -> str:
    """The baseline controller config: the trot where the legs are ones it can drive, else standing still."""
    from robots.graph import load_robot
    from robots.legs import LegError, Legs

    graph = load_robot(robot_yaml)
    try:
        if not graph.meta.floating_base:
            raise LegError("a fixed base")
        Legs.from_model(graph, graph.compile()).phase  # noqa: B018 (the legs must pair up left/right)
    except LegError as err:
        logger.info("baseline of %s: stand (no trot: %s)", name, err)
        return f"# baseline of {name}: hold the nominal pose (the trot cannot drive it: {err})\ndefaults:\n  - stand\n"
    return f"# baseline of {name}: the trot, its legs read from the body graph\ndefaults:\n  - trot\n"


def _read_source(source: Path) -> tuple[str, dict[str, float]]:
    """('urdf' | 'mjcf', URDF joint velocity limits [rad/s]); UserError if unusable."""
    if not source.is_file():
        raise UserError(f"{source}: no such file; give the path of a URDF (.urdf) or MJCF (.xml) model")
    if source.suffix.lower() not in _SUFFIXES:
        hint = "; expand it first with `xacro`" if source.suffix == ".xacro" else ""
        raise UserError(f"{source.name}: not a URDF or MJCF file (expected {', '.join(_SUFFIXES)}){hint}")
    try:
        root = ET.parse(source).getroot()
    except ET.ParseError as err:
        raise UserError(f"{source.name}: not well-formed XML ({err}); fix or re-export the file") from None
    if root.tag not in ("robot", "mujoco"):
        raise UserError(
            f"{source.name}: root element <{root.tag}> is neither <robot> (URDF) nor <mujoco> (MJCF)"
        )
    velocity = {}
    for joint in root.iter("joint") if root.tag == "robot" else ():
        limit = joint.find("limit")
        try:
            value = float(limit.get("velocity", 0)) if limit is not None else 0.0
        except ValueError:
            value = 0.0
        if value > 0:
            velocity[joint.get("name", "")] = value
    return ("urdf" if root.tag == "robot" else "mjcf"), velocity


def _parse(source: Path) -> mujoco.MjSpec:
    try:
        return mujoco.MjSpec.from_file(str(source))
    except ValueError as err:
        raise UserError(f"{source.name}: MuJoCo cannot parse it: {' '.join(str(err).split())}") from None


def _compile(spec: mujoco.MjSpec, source: Path) -> mujoco.MjModel:
    try:
        return spec.compile()
    except ValueError as err:
        raise UserError(
            f"{source.name}: MuJoCo cannot compile the imported model: {' '.join(str(err).split())}"
        ) from None


def _authored_hints(spec: mujoco.MjSpec, source: Path) -> dict:
    """Pose of the first keyframe and the position actuators' kp, kd, force limit, by joint."""
    hints: dict = {"pose": {}, "gains": {}, "limit": {}}
    if not spec.keys and not spec.actuators:
        return hints
    try:
        model = spec.copy().compile()
    except ValueError:
        logger.info("%s: keyframes and actuators not read (the model does not compile yet)", source.name)
        return hints
    for j in range(model.njnt if model.nkey else 0):
        if int(model.jnt_type[j]) in (_HINGE, _SLIDE):
            hints["pose"][model.joint(j).name] = float(model.key_qpos[0][model.jnt_qposadr[j]])
    for a in range(model.nu):
        if model.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT:
            continue
        joint = model.joint(model.actuator_trnid[a, 0]).name
        gain, bias, gear = model.actuator_gainprm[a], model.actuator_biasprm[a], model.actuator_gear[a, 0]
        if model.actuator_forcelimited[a]:
            hints["limit"][joint] = float(abs(gear) * np.abs(model.actuator_forcerange[a]).max())
        if (
            model.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_AFFINE
            and gain[0] > 0
            and math.isclose(bias[1], -gain[0])
            and gear == 1
        ):
            hints["gains"][joint] = (float(gain[0]), float(-bias[2]))
    return hints


def _strip_scene(spec: mujoco.MjSpec) -> list[str]:
    """Remove what the framework adds itself: actuators, keyframes, world geoms."""
    notes = []
    removed = [f"{len(spec.actuators)} actuator(s)"] if spec.actuators else []
    removed += [f"{len(spec.keys)} keyframe(s)"] if spec.keys else []
    for sensor in list(spec.sensors):
        if sensor.objtype == mujoco.mjtObj.mjOBJ_ACTUATOR:
            spec.delete(sensor)
    for item in [*spec.actuators, *spec.keys]:
        spec.delete(item)
    world_geoms = list(spec.worldbody.geoms)
    removed += (
        [f"world geom(s) {', '.join(g.name or '(unnamed)' for g in world_geoms)}"] if world_geoms else []
    )
    for geom in world_geoms:
        spec.delete(geom)
    if removed:
        msg = f"removed {', '.join(removed)}: robot.yaml and the framework add their own"
        logger.info(msg)
        notes.append(msg)
    return notes


def _base_body(spec: mujoco.MjSpec, source: Path) -> mujoco.MjsBody:
    roots = spec.worldbody.bodies
    if len(roots) != 1:
        names = ", ".join(b.name for b in roots) or "none"
        raise UserError(
            f"{source.name}: expected one robot body under the world, found {names}; "
            "import one robot at a time"
        )
    return roots[0]


def _set_base_joint(spec: mujoco.MjSpec, base: mujoco.MjsBody, floating: bool) -> list[str]:
    joints = list(base.joints)
    if floating == any(j.type == _FREE for j in joints):
        return []
    notes = []
    if joints:
        notes.append(f"base {base.name!r}: removed joint(s) {', '.join(j.name for j in joints)}")
        logger.warning(notes[-1])
    for joint in joints:
        spec.delete(joint)
    if floating:
        base.add_freejoint(name="root")
        notes.append(f"base {base.name!r}: added free joint 'root'")
    return notes


def _write_model(spec: mujoco.MjSpec, folder: Path) -> None:
    """Copy the asset files into folder/meshes and save the spec as folder/model.xml."""
    (folder / "meshes").mkdir()
    used: dict[str, Path] = {}
    for asset in (*spec.meshes, *spec.textures, *spec.hfields):
        if not asset.file:
            continue
        src = Path(asset.file)
        name, i = src.name, 1
        while name in used and used[name] != src:
            name, i = f"{src.stem}_{i}{src.suffix}", i + 1
        if name not in used:
            shutil.copyfile(src, folder / "meshes" / name)
            used[name] = src
        asset.file = name
    spec.compiler.meshdir = spec.compiler.texturedir = "meshes"
    spec.modelfiledir = str(folder)
    (folder / "model.xml").write_text(spec.to_xml())


def _write_yaml(path: Path, meta: dict, source: Path, notes: list[str]) -> None:
    lines = [f"# Imported from {source.resolve()} by robots.importer; format: robots/meta.py."]
    if notes:
        lines.append("# Changes made on import:")
        lines += [f"#  - {n}" for n in notes]
    lines.append(
        f"# Gains: kp = max(torque limit / {pose.GAIN_ANGLE_RAD} rad, stance torque / "
        f"{pose.STANCE_SAG_RAD} rad), at most {pose.STABLE_KP}·M_ii/dt² (M_ii: joint inertia in the "
        f"nominal pose); kd = kp / {pose.KD_RATIO:g}; an MJCF's own position gains are kept."
    )
    body = yaml.safe_dump(meta, sort_keys=False, default_flow_style=None, width=100)
    path.write_text("\n".join(lines) + "\n" + body)


def _verify(robot_yaml: Path) -> None:
    """Load the written robot the way the framework will; a failure here is a bug."""
    from robots.graph import BodyGraph
    from robots.meta import load_meta

    BodyGraph(load_meta(robot_yaml)).compile()
