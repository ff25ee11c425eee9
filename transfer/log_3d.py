"""A log's Foxglove 3D channels: the robot and its board, moving, for Foxglove's 3D panel.

    scene = Scene3D(mcap, np.float32)              # LogWriter does this (foxglove_3d=True)
    scene.add_episode(0, model)                    # the model episode 0 simulates
    scene.write(0, time_s, poses, qpos)            # (m,) [s], (m, nbody, 7) xpos+xquat (None: from qpos)
    scene.end(0)
    models = read_models("rollouts.mcap")          # {episode: MjModel}, from the attachments

What a log holds (all beside the bulk channel, which does not change):

- An attachment `model<s>.mjb` (media type `MODEL_MEDIA_TYPE`) per distinct model: the
  compiled MuJoCo model of robot and board as the episodes simulated it (their Params
  included), as MJB, which loads back to the same model bit for bit
  (`mujoco.MjModel.from_binary_path(name, {name: data})`) under the same MuJoCo version,
  recorded in the metadata. Episodes with identical models share one attachment.
- Metadata `s2r.model` per episode: its attachment, MuJoCo version, and frame names.
- `/s2r/scene` (`foxglove.SceneUpdate`, protobuf): per model, once, an entity `m<s>/world`
  with the world body's geoms (the board); per episode, at its first row, an entity per
  other body, `epNNNN/<body>` (transfer.foxglove_scene).
- `/s2r/tf` (`foxglove.FrameTransforms`, protobuf): per view row (the plot view's rate),
  one transform per body of every episode written together: `m<s>/world` from `world`,
  every other body `epNNNN/<body>` from `m<s>/world`. Episodes whose rows arrive for the
  same times (a recording's parallel environments) share one message per row, in episode
  order, so a member of 8 episodes writes 8 times fewer messages; an episode written on
  its own (a converted log) gets messages of its own. A group's messages are written with
  the last of its episodes' blocks, so a killed writer can lose the last block's transforms
  of the episodes before it (their bulk rows are kept). Model s's board is drawn `s` slots along +y
  (`LAYOUT_GAP_M` between boards) so that the members of a target lie side by side; the
  bodies' transforms are the simulation's world poses, relative to their board's frame,
  rounded to the log's float dtype (float32 by default, as the bulk channel stores them).

Protobuf channels carry their schema as Foxglove reads it: encoding `protobuf`, the data a
serialized `FileDescriptorSet` of the message's file and its dependencies. The transforms
are encoded straight to protobuf's wire format with numpy (`FrameEncoder`): one template
per group of episodes, the doubles written in place, no Python work per body or per field.
"""

from __future__ import annotations

import hashlib
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate

from transfer.foxglove_scene import PLANE_HALF_M, body_entities
from transfer.foxglove_scene import tag as _tag
from transfer.foxglove_scene import varint as _varint

SCENE_TOPIC, TF_TOPIC = "/s2r/scene", "/s2r/tf"
MODEL_RECORD = "s2r.model"
MODEL_MEDIA_TYPE = "application/x-mujoco-mjb"
LAYOUT_GAP_M = 0.5
"""Free space between two models' boards in the layout along +y [m]."""
WORLD = "world"


def model_bytes(model: mujoco.MjModel) -> bytes:
    """model as MJB."""
    buf = np.empty(mujoco.mj_sizeModel(model), np.uint8)
    mujoco.mj_saveModel(model, None, buf)
    return buf.tobytes()


def load_model(name: str, data: bytes) -> mujoco.MjModel:
    """The MjModel of an MJB attachment."""
    return mujoco.MjModel.from_binary_path(name, {name: data})


def descriptor_set(message_class: Any) -> bytes:
    """A protobuf message's schema as Foxglove reads it: its file and every file it imports, imports first."""
    from google.protobuf.descriptor_pb2 import FileDescriptorSet

    out = FileDescriptorSet()
    done: set[str] = set()

    def add(file) -> None:
        if file.name in done:
            return
        done.add(file.name)
        for dep in file.dependencies:
            add(dep)
        file.CopyToProto(out.file.add())

    add(message_class.DESCRIPTOR.file)
    return out.SerializeToString()


@dataclass
class _Model:
    name: str  # the attachment
    frame: str  # its world body's frame
    offset_y_m: float
    half_width_m: float


class Scene3D:
    """The 3D channels of one LogWriter's file; see the module docstring."""

    def __init__(self, mcap, float_dtype=np.float32):
        self.mcap = mcap
        # poses rounded to the log's float precision: zeroed low mantissa bits halve the zstd'd size
        self.float_dtype = np.dtype(float_dtype)
        self._models: dict[bytes, _Model] = {}
        self._episodes: dict[int, tuple[mujoco.MjModel, _Model, list[str], list[str]]] = {}  # + parents, children
        self._pending: dict[int, list[bytes]] = {}  # scene messages written at the episode's first row
        self._rows: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # transforms not yet written: (ns, poses)
        self._encoders: dict[tuple[int, ...], FrameEncoder] = {}  # per group of episodes
        self._open: set[int] = set()  # episodes that have not ended
        self._scene_channel = mcap.register_channel(
            SCENE_TOPIC, "protobuf", mcap.register_schema(SceneUpdate.DESCRIPTOR.full_name, "protobuf",
                                                          descriptor_set(SceneUpdate)))
        self._tf_channel = mcap.register_channel(
            TF_TOPIC, "protobuf", mcap.register_schema(FrameTransforms.DESCRIPTOR.full_name, "protobuf",
                                                       descriptor_set(FrameTransforms)))
        self._sequence = 0

    def add_episode(self, episode: int, model: mujoco.MjModel) -> None:
        """Attach model (once per distinct model) and prepare episode's scene and transforms."""
        data = model_bytes(model)
        key = hashlib.blake2b(data, digest_size=16).digest()
        scene = []
        if key not in self._models:
            s = len(self._models)
            half = _half_width(model)
            prev = list(self._models.values())[-1] if self._models else None
            offset = 0.0 if prev is None else prev.offset_y_m + prev.half_width_m + LAYOUT_GAP_M + half
            self._models[key] = _Model(f"model{s}.mjb", f"m{s}/{WORLD}", offset, half)
            now = time.time_ns()
            self.mcap.add_attachment(create_time=now, log_time=now, name=self._models[key].name,
                                     media_type=MODEL_MEDIA_TYPE, data=data)
            board = self._models[key].frame
            scene.append(SceneUpdate(entities=body_entities(model, [0], lambda b: board)).SerializeToString())
        entry = self._models[key]
        prefix = f"ep{episode:04d}/"
        frames = [entry.frame, *(prefix + _body_name(model, b) for b in range(1, model.nbody))]
        robot = body_entities(model, range(1, model.nbody), lambda b: frames[b])
        scene.append(SceneUpdate(entities=robot).SerializeToString())
        self._pending[episode] = scene
        self._episodes[episode] = (model, entry, [WORLD] + [entry.frame] * (model.nbody - 1), frames)
        self._open.add(episode)
        self.mcap.add_metadata(MODEL_RECORD, {
            "episode": str(episode), "attachment": entry.name, "mujoco": mujoco.__version__,
            "world_frame": entry.frame, "body_frames": prefix, "offset_y_m": repr(entry.offset_y_m)})

    def has(self, episode: int) -> bool:
        return episode in self._episodes

    def nbody(self, episode: int) -> int:
        return self._episodes[episode][0].nbody

    def end(self, episode: int) -> None:
        """The episode has written its last rows: its model goes once they are written."""
        self._open.discard(episode)
        self._pending.pop(episode, None)
        if self._rows and self._open <= self._rows.keys():
            self.flush()
        elif episode not in self._rows:
            self._release(episode)

    def _release(self, episode: int) -> None:
        self._episodes.pop(episode, None)
        self._encoders = {group: e for group, e in self._encoders.items() if episode not in group}

    def write(self, episode: int, time_s: np.ndarray, poses: np.ndarray | None, qpos: np.ndarray) -> None:
        """Transforms of rows at time_s [s]: poses (m, nbody, 7) world xpos and xquat, or None: from qpos (m, nq).

        Held until every episode that has not ended holds rows for the same times (then one
        message per row for all that hold rows), or until rows for other times come, or `flush`.
        """
        model, entry, _, _ = self._episodes[episode]
        if not len(time_s):
            return
        ns = np.rint(np.asarray(time_s, dtype=float) * 1e9).astype(np.int64)
        for data in self._pending.pop(episode, []):
            self.mcap.add_message(self._scene_channel, log_time=int(ns[0]), publish_time=int(ns[0]), data=data)
        poses = (_kinematics(model, qpos) if poses is None else np.asarray(poses)).astype(self.float_dtype).astype(float)
        poses[:, 0, :3] = (0.0, entry.offset_y_m, 0.0)  # the board's place in the layout
        poses[:, 0, 3:] = (1.0, 0.0, 0.0, 0.0)
        if self._rows and (episode in self._rows or not np.array_equal(next(iter(self._rows.values()))[0], ns)):
            self.flush()
        self._rows[episode] = (ns, poses)
        if self._open <= self._rows.keys():
            self.flush()

    def flush(self) -> None:
        """Write the held transforms: one message per row for the episodes that hold them."""
        if not self._rows:
            return
        group = tuple(sorted(self._rows))
        if group not in self._encoders:
            parents = [p for e in group for p in self._episodes[e][2]]
            self._encoders[group] = FrameEncoder(parents, [c for e in group for c in self._episodes[e][3]])
        ns = self._rows[group[0]][0]
        poses = np.concatenate([self._rows[e][1] for e in group], axis=1)
        self._rows.clear()
        for t, data in zip(ns.tolist(), self._encoders[group].encode(ns, poses)):
            self.mcap.add_message(self._tf_channel, log_time=t, publish_time=t, data=data, sequence=self._sequence)
            self._sequence += 1
        for e in group:
            if e not in self._open:
                self._release(e)


class FrameEncoder:
    """`foxglove.FrameTransforms` of fixed frames, encoded with numpy from (m, nframe, 7) poses.

    A message is one `FrameTransform` per frame, each with the message's timestamp; only
    the timestamp's varint length varies, so each length gets a byte template once, with
    the columns of the timestamp and of the 7 doubles, which `encode` writes in place.
    """

    def __init__(self, parents: Sequence[str], children: Sequence[str]):
        fields = FrameTransform.DESCRIPTOR.fields_by_name
        self._num = {name: fields[name].number for name in ("timestamp", "parent_frame_id", "child_frame_id",
                                                            "translation", "rotation")}
        vec = fields["translation"].message_type.fields_by_name
        quat = fields["rotation"].message_type.fields_by_name
        self._list = FrameTransforms.DESCRIPTOR.fields_by_name["transforms"].number
        self._vec = [vec[a].number for a in "xyz"]
        self._quat = [quat[a].number for a in "xyzw"]
        self._names = [_field(self._num["parent_frame_id"], p.encode()) + _field(self._num["child_frame_id"], c.encode())
                       for p, c in zip(parents, children)]
        self._layouts: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    def encode(self, time_ns: np.ndarray, poses: np.ndarray) -> list[bytes]:
        """One message per row: time_ns (m,), poses (m, nframe, 7) as x y z qw qx qy qz."""
        stamps, lengths = _timestamps(np.asarray(time_ns, dtype=np.int64))
        # wire order: translation x y z, rotation x y z w
        values = np.ascontiguousarray(poses[:, :, [0, 1, 2, 4, 5, 6, 3]], dtype="<f8").reshape(len(stamps), -1)
        out: list[bytes] = [b""] * len(stamps)
        for length in np.unique(lengths).tolist():
            rows = np.flatnonzero(lengths == length)
            template, stamp_cols, value_cols = self._layout(length)
            buf = np.tile(template, (len(rows), 1))
            buf[:, stamp_cols] = np.tile(stamps[rows, :length], len(self._names))
            buf[:, value_cols] = values[rows].view(np.uint8)
            blob, width = buf.tobytes(), buf.shape[1]
            for k, r in enumerate(rows.tolist()):
                out[r] = blob[k * width : (k + 1) * width]
        return out

    def _layout(self, stamp_len: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if stamp_len in self._layouts:
            return self._layouts[stamp_len]
        template = bytearray()
        stamp_cols: list[int] = []
        value_cols: list[int] = []
        for names in self._names:
            body = bytearray(_tag(self._num["timestamp"], 2) + _varint(stamp_len))
            stamp_at = len(body)
            body += bytes(stamp_len) + names
            value_at = []
            for field, numbers in ((self._num["translation"], self._vec), (self._num["rotation"], self._quat)):
                body += _tag(field, 2) + _varint(9 * len(numbers))
                for n in numbers:
                    body += _tag(n, 1)
                    value_at.append(len(body))
                    body += bytes(8)
            head = _tag(self._list, 2) + _varint(len(body))
            base = len(template) + len(head)
            stamp_cols += range(base + stamp_at, base + stamp_at + stamp_len)
            value_cols += [base + at + i for at in value_at for i in range(8)]
            template += head + body
        layout = (np.frombuffer(bytes(template), np.uint8), np.array(stamp_cols), np.array(value_cols))
        self._layouts[stamp_len] = layout
        return layout


def read_models(path: str | Path) -> dict[int, mujoco.MjModel]:
    """{episode: the MjModel it simulated} from a log's attachments ({} for a log without them).

    Streams the file's records, chunks left compressed, so a log cut off mid-write gives
    the models attached before the cut.
    """
    from mcap.exceptions import McapError
    from mcap.records import Attachment, Metadata
    from mcap.stream_reader import StreamReader

    names: dict[int, str] = {}
    blobs: dict[str, bytes] = {}
    with Path(path).open("rb") as f:
        try:
            for record in StreamReader(f, emit_chunks=True).records:
                if isinstance(record, Metadata) and record.name == MODEL_RECORD:
                    names[int(record.metadata["episode"])] = record.metadata["attachment"]
                elif isinstance(record, Attachment) and record.media_type == MODEL_MEDIA_TYPE:
                    blobs[record.name] = bytes(record.data)
        except (McapError, EOFError, ValueError):
            pass  # a cut: keep what came before it
    loaded = {name: load_model(name, data) for name, data in blobs.items()}
    return {episode: loaded[name] for episode, name in sorted(names.items()) if name in loaded}


def _kinematics(model: mujoco.MjModel, qpos: np.ndarray) -> np.ndarray:
    """(m, nbody, 7) world poses of qpos rows (m, nq): for episodes logged without poses."""
    data = mujoco.MjData(model)
    out = np.zeros((len(qpos), model.nbody, 7))
    for r, q in enumerate(np.asarray(qpos, dtype=float)):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        out[r, :, :3], out[r, :, 3:] = data.xpos, data.xquat
    return out


def _half_width(model: mujoco.MjModel) -> float:
    """Half the board's extent along y [m]: of the world body's hfields and planes."""
    half = 0.0
    for g in range(int(model.body_geomadr[0]), int(model.body_geomadr[0]) + int(model.body_geomnum[0])):
        kind = int(model.geom_type[g])
        if kind == mujoco.mjtGeom.mjGEOM_HFIELD:
            half = max(half, abs(float(model.geom_pos[g][1])) + float(model.hfield_size[model.geom_dataid[g]][1]))
        elif kind == mujoco.mjtGeom.mjGEOM_PLANE:
            half = max(half, abs(float(model.geom_pos[g][1])) + (float(model.geom_size[g][1]) or PLANE_HALF_M))
    return half or 1.0


def _body_name(model: mujoco.MjModel, b: int) -> str:
    return model.body(b).name or f"body{b}"


def _timestamps(ns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """google.protobuf.Timestamps of ns (m,), seconds (1) and nanos (2) both written: (bytes (m, 22), lengths (m,))."""
    seconds, nanos = np.divmod(ns, 1_000_000_000)
    (sec, n_sec), (nan, n_nan) = _varints(seconds), _varints(nanos)
    m, cols = len(ns), np.arange(10)
    full = np.concatenate([np.full((m, 1), _tag(1, 0)[0]), sec, np.full((m, 1), _tag(2, 0)[0]), nan], axis=1)
    keep = np.concatenate([np.ones((m, 1), bool), cols < n_sec[:, None], np.ones((m, 1), bool), cols < n_nan[:, None]], 1)
    order = np.argsort(~keep, axis=1, kind="stable")  # each row's kept bytes first, in order
    return np.take_along_axis(full, order, axis=1).astype(np.uint8), keep.sum(axis=1)


def _varints(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Varints of x >= 0 (m,): (bytes (m, 10), zero after each one's length; lengths (m,))."""
    groups = (np.asarray(x, dtype=np.int64)[:, None] >> (7 * np.arange(10))) & 0x7F
    nonzero = groups > 0
    lengths = np.where(nonzero.any(axis=1), 10 - np.argmax(nonzero[:, ::-1], axis=1), 1)  # up to the last non-zero group
    more = np.arange(10) < (lengths[:, None] - 1)
    return groups | np.where(more, 0x80, 0), lengths


def _field(number: int, payload: bytes) -> bytes:
    return _tag(number, 2) + _varint(len(payload)) + payload

