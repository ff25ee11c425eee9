"""A MuJoCo model's geoms as Foxglove scene entities: one `foxglove.SceneEntity` per body.

    model = sim.batch.get_model(0)
    robot = body_entities(model, range(1, model.nbody), lambda b: f"ep0000/{model.body(b).name}")
    board = body_entities(model, [0], lambda b: "m0/world")
    update = SceneUpdate(entities=[*board, *robot])     # foxglove_schemas_protobuf.SceneUpdate_pb2

Each entity has `frame_id` = `id` = the body's frame (`frame_of(body)`), is `frame_locked`
(it moves with its frame, which the log's `foxglove.FrameTransforms` carry) and lives for
ever; its primitives are the body's visible geoms in the body frame, as MuJoCo's viewer
shows them by default (groups 0–2, alpha > 0): boxes as cubes, spheres and ellipsoids as
spheres, cylinders as cylinders, capsules as a cylinder and two end spheres, a plane as a
thin cube (`PLANE_HALF_M` when MuJoCo's plane is infinite), meshes and heightfields as
indexed triangle lists (a heightfield also gets its base box). SDF geoms are skipped.

The triangle lists are encoded with numpy straight to protobuf's wire format (a repeated
`Point3` is a run of fixed 29-byte records, indices a packed fixed32 array) and parsed
once, so a 20 000-node board costs milliseconds, not a Python call per vertex.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

import mujoco
import numpy as np
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.KeyValuePair_pb2 import KeyValuePair
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.TriangleListPrimitive_pb2 import TriangleListPrimitive
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3

VISIBLE_GROUPS = (0, 1, 2)
"""Geom groups drawn: those MuJoCo's viewer shows by default (3–5 are usually collision-only)."""
PLANE_HALF_M = 5.0
"""Half side of the square drawn for an infinite plane (MuJoCo size 0) [m]."""
PLANE_THICKNESS_M = 0.01
"""Thickness of the cube drawn for a plane, below its surface [m]."""
_DEFAULT_RGBA = (0.5, 0.5, 0.5, 1.0)  # MuJoCo's geom rgba default: a material's colour wins over it
_G = mujoco.mjtGeom
_FIXED64, _LEN = 1, 2  # protobuf wire types: doubles, and strings / messages / packed arrays


def body_entities(model: mujoco.MjModel, bodies: Iterable[int], frame_of: Callable[[int], str]) -> list[SceneEntity]:
    """An entity per body of bodies (even one without visible geoms), in its frame `frame_of(body)`."""
    out = []
    for b in bodies:
        frame = frame_of(b)
        entity = SceneEntity(frame_id=frame, id=frame, frame_locked=True,
                             metadata=[KeyValuePair(key="body", value=model.body(b).name or f"body{b}")])
        start, count = int(model.body_geomadr[b]), int(model.body_geomnum[b])
        for g in range(start, start + count) if start >= 0 else ():
            add_geom(entity, model, g)
        out.append(entity)
    return out


def visible(model: mujoco.MjModel, g: int) -> bool:
    """Whether body_entities draws geom g."""
    return int(model.geom_group[g]) in VISIBLE_GROUPS and _rgba(model, g)[3] > 0


def add_geom(entity: SceneEntity, model: mujoco.MjModel, g: int) -> None:
    """Geom g's primitives, in its body's frame, added to entity (nothing if not visible)."""
    if not visible(model, g):
        return
    kind, size = int(model.geom_type[g]), np.asarray(model.geom_size[g], dtype=float)
    pos, quat = np.asarray(model.geom_pos[g], dtype=float), np.asarray(model.geom_quat[g], dtype=float)
    color = Color(**dict(zip("rgba", _rgba(model, g))))
    pose = _pose(pos, quat)
    if kind == _G.mjGEOM_BOX:
        entity.cubes.add(pose=pose, size=_vec(2 * size), color=color)
    elif kind == _G.mjGEOM_SPHERE:
        entity.spheres.add(pose=pose, size=_vec([2 * size[0]] * 3), color=color)
    elif kind == _G.mjGEOM_ELLIPSOID:
        entity.spheres.add(pose=pose, size=_vec(2 * size), color=color)
    elif kind in (_G.mjGEOM_CYLINDER, _G.mjGEOM_CAPSULE):
        r, half = size[0], size[1]
        entity.cylinders.add(pose=pose, size=_vec([2 * r, 2 * r, 2 * half]), bottom_scale=1.0, top_scale=1.0, color=color)
        if kind == _G.mjGEOM_CAPSULE:
            for end in (-half, half):
                entity.spheres.add(pose=_pose(pos + _rotate(quat, [0, 0, end]), quat), size=_vec([2 * r] * 3), color=color)
    elif kind == _G.mjGEOM_PLANE:
        half = [s if s > 0 else PLANE_HALF_M for s in size[:2]]
        entity.cubes.add(pose=_pose(pos + _rotate(quat, [0, 0, -PLANE_THICKNESS_M / 2]), quat),
                         size=_vec([2 * half[0], 2 * half[1], PLANE_THICKNESS_M]), color=color)
    elif kind == _G.mjGEOM_HFIELD:
        h = int(model.geom_dataid[g])
        sx, sy, sz, base = (float(v) for v in model.hfield_size[h])
        entity.triangles.append(_triangles(pose, color, *_hfield_mesh(model, h)))
        entity.cubes.add(pose=_pose(pos + _rotate(quat, [0, 0, -base / 2]), quat), size=_vec([2 * sx, 2 * sy, base]),
                         color=color)
    elif kind == _G.mjGEOM_MESH:
        m = int(model.geom_dataid[g])
        v0, nv = int(model.mesh_vertadr[m]), int(model.mesh_vertnum[m])
        f0, nf = int(model.mesh_faceadr[m]), int(model.mesh_facenum[m])
        entity.triangles.append(_triangles(pose, color, model.mesh_vert[v0 : v0 + nv], model.mesh_face[f0 : f0 + nf]))


def _hfield_mesh(model: mujoco.MjModel, h: int) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (nrow·ncol, 3), triangles (2·(nrow-1)·(ncol-1), 3)) of hfield h, in its geom's frame.

    MuJoCo's surface: node (r, c) at x = sx (2c/(ncol-1) - 1), y = sy (2r/(nrow-1) - 1),
    z = sz·data[r, c]; each cell split along the diagonal (r, c)-(r+1, c+1); both
    triangles wound counter-clockwise seen from +z.
    """
    nrow, ncol, adr = int(model.hfield_nrow[h]), int(model.hfield_ncol[h]), int(model.hfield_adr[h])
    sx, sy, sz, _ = model.hfield_size[h]
    z = np.asarray(model.hfield_data[adr : adr + nrow * ncol], dtype=float).reshape(nrow, ncol) * sz
    y, x = np.meshgrid(np.linspace(-sy, sy, nrow), np.linspace(-sx, sx, ncol), indexing="ij")
    vertices = np.stack([x, y, z], axis=-1).reshape(-1, 3)
    node = np.arange(nrow * ncol).reshape(nrow, ncol)
    a, b, c, d = node[:-1, :-1], node[:-1, 1:], node[1:, 1:], node[1:, :-1]  # (r,c) (r,c+1) (r+1,c+1) (r+1,c)
    faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    return vertices, faces


def _triangles(pose: Pose, color: Color, vertices: np.ndarray, faces: np.ndarray) -> TriangleListPrimitive:
    """An indexed triangle list, encoded with numpy (see the module docstring) and parsed once."""
    # each point: field 2, length 27, then x y z as (tag, little-endian double); numpy packs the record
    points = np.zeros(len(vertices), dtype=[("head", "u1", (2,)), ("tx", "u1"), ("x", "<f8"), ("ty", "u1"),
                                            ("y", "<f8"), ("tz", "u1"), ("z", "<f8")])
    points["head"] = np.frombuffer(tag(2, _LEN) + varint(27), np.uint8)
    for k, axis in enumerate("xyz"):
        points["t" + axis] = tag(k + 1, _FIXED64)[0]
        points[axis] = vertices[:, k]
    indices = np.ascontiguousarray(faces, dtype="<u4").ravel()
    wire = points.tobytes() + tag(5, _LEN) + varint(indices.nbytes) + indices.tobytes()
    prim = TriangleListPrimitive(pose=pose, color=color)
    prim.MergeFromString(wire)
    return prim


def tag(number: int, wire_type: int) -> bytes:
    """A protobuf field's key: (number << 3) | wire_type, as a varint."""
    return varint((number << 3) | wire_type)


def varint(n: int) -> bytes:
    """n >= 0 as a protobuf varint: 7 bits a byte, low bits first."""
    out = bytearray()
    while True:
        byte, n = n & 0x7F, n >> 7
        out.append(byte | (0x80 if n else 0))
        if not n:
            return bytes(out)


def _rgba(model: mujoco.MjModel, g: int) -> tuple[float, ...]:
    rgba = tuple(float(v) for v in model.geom_rgba[g])
    mat = int(model.geom_matid[g])
    if mat >= 0 and np.allclose(rgba, _DEFAULT_RGBA):
        return tuple(float(v) for v in model.mat_rgba[mat])
    return rgba


def _rotate(quat: np.ndarray, v) -> np.ndarray:
    out = np.zeros(3)
    mujoco.mju_rotVecQuat(out, np.asarray(v, dtype=float), quat)
    return out


def _pose(pos: np.ndarray, quat: np.ndarray) -> Pose:
    """A Foxglove Pose from a MuJoCo position and (w, x, y, z) quaternion."""
    w, x, y, z = (float(v) for v in quat)
    return Pose(position=_vec(pos), orientation=Quaternion(x=x, y=y, z=z, w=w))


def _vec(v) -> Vector3:
    x, y, z = (float(c) for c in v)
    return Vector3(x=x, y=y, z=z)
