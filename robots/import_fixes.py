"""Repairs `robots.importer` makes to a parsed MjSpec before it is saved as model.xml.

Each function edits the spec in place, logs a warning for every change that alters the
physics (what was wrong, what it was set to) and returns those lines, so that the
importer can also write them into robot.yaml as comments.

    notes = resolve_assets(spec, source)       # package:// paths, .dae meshes dropped
    notes += fix_inertias(spec, urdf=True)      # non-positive-definite, massless moving
    feet, more = find_feet(spec, base, FOOT_RE, given=None)
    notes += more + fit_foot_spheres(spec, feet) + filter_collisions(spec)

Semantics worth knowing:
  * Meshes MuJoCo cannot read (.dae and anything but .stl/.obj/.msh) are dropped with
    every geom that uses them; the link keeps its URDF inertial, so the dynamics are
    unchanged and only that collision shape is lost.
  * An inertia is invalid if a principal moment is not positive or the moments break
    the triangle inequality (A + B >= C). It becomes isotropic at the mean moment, as
    MuJoCo's own `balanceinertia` does, floored at INERTIA_FLOOR.
  * Moving bodies must have mass and inertia (MuJoCo refuses a massless link on a
    joint); such dummy links get MASS_FLOOR_KG and INERTIA_FLOOR, far below any real
    link, so M(q) hardly changes. Massless links on fixed joints are left to MuJoCo's
    `fusestatic`, which merges them into their parent.
  * Every robot geom gets a name (`<link>_<type>`, numbered when a link has several), so
    every geom's friction or solref is a Param (`geom/.*/friction` reaches all of them).
  * Robot geoms get contype 0 / conaffinity 1: they touch the ground (1 / 1) but not
    each other, since overlapping URDF collision shapes would push the links apart.
  * The other collision geoms of a foot's link (the shank the foot is fixed to) collide
    with nothing: MuJoCo collides a mesh by its convex hull, which around a foot reaches
    the ground and stands the leg on its shin in every stance (Solo's and ANYmal's
    shanks did); the foot is the leg's contact.
"""

from __future__ import annotations

import logging
import os
import re
import sys
from collections.abc import Sequence
from pathlib import Path

import mujoco
import numpy as np

from robots.errors import UserError, did_you_mean

logger = logging.getLogger(__name__)

MASS_FLOOR_KG = 1e-6
INERTIA_FLOOR = 1e-6  # [kg·m²]
MESH_SUFFIXES = (".stl", ".obj", ".msh")
_GEOM = mujoco.mjtGeom
# foot geom preference when a foot link has several collision shapes
_FOOT_TYPES = (_GEOM.mjGEOM_SPHERE, _GEOM.mjGEOM_MESH, _GEOM.mjGEOM_CAPSULE, _GEOM.mjGEOM_ELLIPSOID)


def _note(notes: list[str], msg: str) -> None:
    logger.warning(msg)
    notes.append(msg)


def example_robot_data_dir() -> Path | None:
    """share/example-robot-data of the running environment (pip's cmeel or a system prefix)."""
    candidates = [Path(p) / "cmeel.prefix" / "share" for p in sys.path if p.endswith("site-packages")]
    candidates.append(Path(sys.prefix) / "share")
    for share in candidates:
        if (share / "example-robot-data" / "robots").is_dir():
            return share / "example-robot-data"
    return None


def _package_roots(source: Path) -> list[Path]:
    roots = list(source.resolve().parents)
    roots += [Path(p) for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]
    erd = example_robot_data_dir()
    if erd is not None:
        roots += [erd.parent, erd / "robots"]
    return roots


def resolve_file(name: str, source: Path, assetdir: str = "") -> Path:
    """The file a model's asset path means: package://pkg/..., file://, absolute or relative.

    package://pkg/rest is searched as <dir>/pkg/rest and, for a dir named pkg, <dir>/rest,
    for every dir above the source file, on $ROS_PACKAGE_PATH and in example-robot-data.
    """
    if name.startswith("file://"):
        name = name[len("file://") :]
    if name.startswith("package://"):
        pkg, _, rest = name[len("package://") :].partition("/")
        for root in _package_roots(source):
            for cand in (root / pkg / rest, root / rest if root.name == pkg else None):
                if cand is not None and cand.is_file():
                    return cand
        raise UserError(
            f"{source.name}: mesh {name!r} not found: no folder {pkg!r} above {source.parent} "
            f"or in example-robot-data holds {rest!r}; put the package folder next to the model "
            "or add its parent to $ROS_PACKAGE_PATH"
        )
    path = Path(name)
    if not path.is_absolute():
        path = source.parent / assetdir / path
    if not path.is_file():
        raise UserError(f"{source.name}: asset file {name!r} not found (looked for {path})")
    return path.resolve()


def resolve_assets(spec: mujoco.MjSpec, source: Path) -> list[str]:
    """Point every mesh, texture and height field at an absolute file; drop unreadable meshes."""
    notes: list[str] = []
    for mesh in list(spec.meshes):
        if not mesh.file:
            continue
        suffix = Path(mesh.file).suffix.lower()
        if suffix in MESH_SUFFIXES:
            mesh.file = str(resolve_file(mesh.file, source, spec.compiler.meshdir))
            continue
        users = [g for g in spec.geoms if g.meshname == mesh.name]
        links = sorted({g.parent.name for g in users})
        if users:
            _note(
                notes,
                f"mesh {Path(mesh.file).name}: MuJoCo cannot read {suffix} meshes; dropped its "
                f"{len(users)} geom(s) on {', '.join(links)} (inertials kept)",
            )
        for geom in users:
            spec.delete(geom)
        spec.delete(mesh)
    for asset in (*spec.textures, *spec.hfields):
        if asset.file:
            asset.file = str(resolve_file(asset.file, source, spec.compiler.texturedir))
    return notes


def _principal(body: mujoco.MjsBody) -> np.ndarray:
    """Principal moments [kg·m²] of the body's explicit inertial."""
    full = np.asarray(body.fullinertia, dtype=float)
    if np.isnan(full[0]):
        return np.asarray(body.inertia, dtype=float)
    ixx, iyy, izz, ixy, ixz, iyz = full
    return np.linalg.eigvalsh(np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]))


def _set_isotropic(body: mujoco.MjsBody, moment: float) -> None:
    body.fullinertia = [moment, moment, moment, 0.0, 0.0, 0.0]


def _inertia_str(body: mujoco.MjsBody) -> str:
    full = np.asarray(body.fullinertia, dtype=float)
    values = np.asarray(body.inertia) if np.isnan(full[0]) else full
    return np.array2string(values, precision=3, separator=" ")


def _static_mass(body: mujoco.MjsBody, urdf: bool) -> float:
    """Mass of the body plus the joint-less descendants fusestatic will merge into it;
    NaN where MuJoCo infers it from geoms (unknown here)."""
    mass = float(body.mass) if body.explicitinertial else (0.0 if urdf or not body.geoms else np.nan)
    for child in body.bodies:
        if not child.joints:
            mass += _static_mass(child, urdf)
    return mass


def fix_inertias(spec: mujoco.MjSpec, urdf: bool) -> list[str]:
    """Make every inertial acceptable to MuJoCo (see the module docstring)."""
    notes: list[str] = []
    if urdf:
        # URDF: a link without <inertial> is massless, not a solid of its collision shapes
        spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    for body in spec.bodies[1:]:
        if body.explicitinertial:
            if body.mass < 0:
                _note(notes, f"link {body.name!r}: mass {body.mass:g} kg is negative; set to 0")
                body.mass = 0.0
            p = np.sort(_principal(body))
            massless = body.mass == 0 and np.all(np.abs(p) == 0)
            if not massless and (p[0] <= 0 or p[0] + p[1] < p[2] * (1 - 1e-9)):
                new = max(float(np.mean(p)), INERTIA_FLOOR)
                why = "is not positive definite" if p[0] <= 0 else "breaks the triangle inequality A + B >= C"
                _note(
                    notes,
                    f"link {body.name!r}: inertia {_inertia_str(body)} {why} "
                    f"(principal moments {np.array2string(p, precision=3)}); set to {new:.3g}·I",
                )
                _set_isotropic(body, new)
        if body.joints and not _static_mass(body, urdf) > 0:  # NaN (inferred) passes
            had = "has no inertial" if not body.explicitinertial else "is massless"
            _note(
                notes,
                f"link {body.name!r} {had} but moves (joint {body.joints[0].name!r}); "
                f"set mass {MASS_FLOOR_KG:g} kg, inertia {INERTIA_FLOOR:g}·I",
            )
            body.explicitinertial = True
            body.mass = MASS_FLOOR_KG
            body.ipos = [0.0, 0.0, 0.0]
            _set_isotropic(body, INERTIA_FLOOR)
    return notes


def _is_collision(geom: mujoco.MjsGeom) -> bool:
    return bool(geom.contype or geom.conaffinity)


def _moving_bodies(base: mujoco.MjsBody) -> set[str]:
    """Bodies below base with at least one joint between base and them."""
    moving: set[str] = set()

    def walk(body: mujoco.MjsBody, below_joint: bool) -> None:
        for child in body.bodies:
            m = below_joint or bool(child.joints)
            if m:
                moving.add(child.name)
            walk(child, m)

    walk(base, False)
    return moving


def _welded_geoms(body: mujoco.MjsBody) -> list[mujoco.MjsGeom]:
    """Collision geoms of body and of its joint-less descendants."""
    geoms = [g for g in body.geoms if _is_collision(g)]
    for child in body.bodies:
        if not child.joints:
            geoms += _welded_geoms(child)
    return geoms


def _foot_geom(spec: mujoco.MjSpec, body: mujoco.MjsBody, notes: list[str]) -> mujoco.MjsGeom:
    """The collision geom that is the foot of a foot link; a small sphere if it has none."""
    geoms = _welded_geoms(body)
    for kind in _FOOT_TYPES:
        for geom in geoms:
            if geom.type == kind:
                return geom
    if geoms:
        return geoms[0]
    link = float(np.linalg.norm(body.pos))
    radius = float(np.clip(0.1 * link, 0.005, 0.03))
    _note(
        notes,
        f"foot link {body.name!r} has no collision geom; added a sphere of radius {radius:.3g} m "
        "at its origin",
    )
    return body.add_geom(type=_GEOM.mjGEOM_SPHERE, size=[radius, 0, 0])


def _name_foot(spec: mujoco.MjSpec, geom: mujoco.MjsGeom, link: str) -> None:
    if geom.name:
        return
    name = link if re.search("foot$", link, re.IGNORECASE) else f"{link}_foot"
    taken = {g.name for g in spec.geoms}
    base, i = name, 1
    while name in taken:
        name, i = f"{base}_{i}", i + 1
    geom.name = name


def find_feet(
    spec: mujoco.MjSpec, base: mujoco.MjsBody, pattern: str, given: list[str] | None
) -> tuple[list[mujoco.MjsGeom], list[str]]:
    """The foot geoms, named; given names may be geoms or links, else pattern picks them.

    A link or geom whose name fully matches pattern is a foot if a joint lies between
    it and the base (so `base_footprint` is not) and no matching link lies below it.
    """
    notes: list[str] = []
    moving = _moving_bodies(base)
    if given is not None:
        feet = []
        for name in given:
            geom, body = spec.geom(name), spec.body(name)
            if geom is None and body is None:
                known = [g.name for g in spec.geoms if g.name] + [b.name for b in spec.bodies]
                raise UserError(
                    f"foot {name!r} is neither a geom nor a link of the model"
                    f"{did_you_mean(name, known)}; fix feet=[...] (--feet)"
                )
            if geom is None:
                geom = _foot_geom(spec, body, notes)
                _name_foot(spec, geom, body.name)
            feet.append(geom)
        return feet, notes
    rx = re.compile(pattern)
    links = [b for b in spec.bodies if b.name in moving and rx.fullmatch(b.name)]
    below = {d.name for b in links for d in b.find_all("body") if d.name != b.name}
    named = [
        g
        for g in spec.geoms
        if g.name and rx.fullmatch(g.name) and _is_collision(g) and g.parent.name in moving
    ]
    feet = list(named)
    for link in links:
        if link.name in below or any(g in named for g in _welded_geoms(link)):
            continue
        geom = _foot_geom(spec, link, notes)
        _name_foot(spec, geom, link.name)
        feet.append(geom)
    return feet, notes


def fit_foot_spheres(spec: mujoco.MjSpec, feet: list[mujoco.MjsGeom]) -> list[str]:
    """Replace roughly round mesh feet by a sphere: one clean contact point per foot.

    The sphere sits at the centre of the mesh's bounding box (in the link frame) with
    its largest half-extent as radius; meshes whose smallest half-extent is under half
    the largest (soles, shins) stay meshes.
    """
    notes: list[str] = []
    meshes = [g for g in feet if g.type == _GEOM.mjGEOM_MESH and g.frame is None]
    if not meshes:
        return notes
    probe = spec.copy()
    probe.compiler.fusestatic = False
    model = probe.compile()
    for geom in meshes:
        g = model.geom(geom.name).id
        mesh = model.geom_dataid[g]
        start, count = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, model.geom_quat[g])
        verts = model.mesh_vert[start : start + count] @ rot.reshape(3, 3).T + model.geom_pos[g]
        lo, hi = verts.min(axis=0), verts.max(axis=0)
        half = (hi - lo) / 2
        if half.min() < 0.5 * half.max():
            logger.info("foot %s: mesh is not round (half extents %s); kept as a mesh", geom.name, half)
            continue
        msg = (
            f"foot {geom.name!r}: mesh {geom.meshname} replaced by a sphere of radius "
            f"{half.max():.4g} m at its bounding-box centre"
        )
        logger.info(msg)
        notes.append(msg)
        geom.type = _GEOM.mjGEOM_SPHERE
        geom.meshname = ""
        geom.size = [float(half.max()), 0.0, 0.0]
        geom.pos = ((lo + hi) / 2).tolist()
        geom.quat = [1.0, 0.0, 0.0, 0.0]
    return notes


def name_geoms(spec: mujoco.MjSpec) -> list[str]:
    """Name every unnamed robot geom `<link>_<type>` (then `_2`, `_3` ... on one link); no notes."""
    taken = {g.name for g in spec.geoms if g.name}
    for geom in spec.geoms:
        if geom.name or geom.parent.name == "world":
            continue
        base = f"{geom.parent.name}_{_GEOM(geom.type).name.removeprefix('mjGEOM_').lower()}"
        name, i = base, 2
        while name in taken:
            name, i = f"{base}_{i}", i + 1
        geom.name = name
        taken.add(name)
    return []


def filter_collisions(spec: mujoco.MjSpec, feet: Sequence[mujoco.MjsGeom] = ()) -> list[str]:
    """Robot geoms collide with the ground, not with each other (contype 0, conaffinity 1);
    a foot link's other geoms collide with nothing (module docstring)."""
    count = 0
    foot_ids = {id(g) for g in feet}
    shanks = {_joint_link(g.parent).name for g in feet}
    off: list[str] = []
    for geom in spec.geoms:
        if geom.parent.name == "world" or not _is_collision(geom):
            continue
        if id(geom) not in foot_ids and _joint_link(geom.parent).name in shanks:
            geom.contype, geom.conaffinity = 0, 0
            off.append(geom.name or f"{geom.parent.name}[{_GEOM(geom.type).name.removeprefix('mjGEOM_').lower()}]")
            continue
        geom.contype, geom.conaffinity = 0, 1
        count += 1
    logger.info("collision: %d robot geoms touch the ground but not each other", count)
    if not off:
        return []
    note = f"collision off for {len(off)} geoms on the feet's links (a shank's hull stands on the ground): {', '.join(off)}"
    logger.info(note)
    return [note]


def _joint_link(body: mujoco.MjsBody) -> mujoco.MjsBody:
    """The nearest body at or above body that has a joint (fixed links fuse into it)."""
    while not body.joints and body.parent is not None and body.parent.name != "world":
        body = body.parent
    return body
