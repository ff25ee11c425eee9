"""A log's Foxglove plot channel `<topic>/state`: protobuf `s2r.State`, encoded in blocks with numpy.

    view = StateView(mcap, "/s2r/ep0000", columns, every=2)   # LogWriter makes one per episode
    view.write(first_row, signals)                            # a block's rows; every-th row is viewed

Each viewed row is one message: time `t`, the base pose (`base`: x y z qw qx qy qz, if
qpos has a free joint), joint positions (`q`), commands (`ctrl`), torques (`tau`) and
contacts (`contact`), each group a message whose fields are the signal's column names
(made into protobuf identifiers: `FL_knee` stays, `qpos[3]` becomes `qpos_3_`). Foxglove's
Plot panel reads `/s2r/ep0000/state.q.FL_knee`. Every field is a double, written even when
zero, so every message of a view has the same bytes but for its values: one template per
view, and a block's rows are written into copies of it at once (`encode`), with no Python
work per field. The values are the bulk channel's (float32 by default, exact as doubles),
NaN included. The schema is carried as Foxglove reads it: encoding `protobuf`, the data
a serialized `FileDescriptorSet` of one generated file, `s2r_state.proto`.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence

import numpy as np

from transfer.foxglove_scene import tag, varint

SCHEMA = "s2r.State"
FREE_SUFFIXES = (".x", ".y", ".z", ".qw", ".qx", ".qy", ".qz")  # qpos columns of a free joint
_VIEWED = {"qpos": "q", "ctrl": "ctrl", "actuator_force": "tau", "contacts": "contact"}
_DOUBLE = 1  # protobuf wire type of a fixed64 / double
_LENGTH = 2  # wire type of a length-delimited field (a nested message)


def field_names(columns: Sequence[str]) -> list[str]:
    """Protobuf field names for column names: other characters become `_`, a letter first, no repeats."""
    out: list[str] = []
    seen: set[str] = set()
    for c in columns:
        name = re.sub(r"\W", "_", c, flags=re.ASCII)
        if not name[:1].isalpha():  # protobuf identifiers start with a letter
            name = "c_" + name
        base, k = name, 1
        while name in seen:
            k += 1
            name = f"{base}_{k}"
        seen.add(name)
        out.append(name)
    return out


def groups_of(columns: Mapping[str, Sequence[str]]) -> dict[str, tuple[str, list[int], list[str]]]:
    """{group: (signal, its column indices, field names)}: what a view shows, in message order."""
    q = list(columns.get("qpos", []))
    free = next((i for i in range(len(q) - 6)
                 if q[i].endswith(".x") and q[i : i + 7] == [q[i][:-2] + s for s in FREE_SUFFIXES]), None)
    groups: dict[str, tuple[str, list[int], list[str]]] = {}
    if free is not None:
        groups["base"] = ("qpos", list(range(free, free + 7)), [s[1:] for s in FREE_SUFFIXES])
    skip = set() if free is None else set(range(free, free + 7))
    for sig, key in _VIEWED.items():
        if sig in columns:
            picked = [j for j in range(len(columns[sig])) if sig != "qpos" or j not in skip]
            groups[key] = (sig, picked, field_names([columns[sig][j] for j in picked]))
    return groups


def schema_data(groups: Mapping[str, tuple[str, list[int], list[str]]]) -> bytes:
    """The serialized FileDescriptorSet of `s2r.State` with these groups (proto3, every field a double)."""
    from google.protobuf import descriptor_pb2

    double = descriptor_pb2.FieldDescriptorProto.TYPE_DOUBLE
    nested = descriptor_pb2.FieldDescriptorProto.TYPE_MESSAGE
    optional = descriptor_pb2.FieldDescriptorProto.LABEL_OPTIONAL
    file = descriptor_pb2.FileDescriptorProto(name="s2r_state.proto", package="s2r", syntax="proto3")
    state = file.message_type.add(name="State")
    state.field.add(name="t", number=1, type=double, label=optional)
    for number, (key, (_, _, names)) in enumerate(groups.items(), start=2):
        kind = key.capitalize()
        msg = state.nested_type.add(name=kind)
        for k, name in enumerate(names, start=1):
            msg.field.add(name=name, number=k, type=double, label=optional)
        state.field.add(name=key, number=number, type=nested, label=optional, type_name=f".s2r.State.{kind}")
    out = descriptor_pb2.FileDescriptorSet()
    out.file.append(file)
    return out.SerializeToString()


class StateView:
    """The plot channel of one episode: every `every`-th row of its signals as an `s2r.State` message."""

    def __init__(self, mcap, topic: str, columns: Mapping[str, Sequence[str]], every: int):
        self.mcap, self.every = mcap, every
        groups = groups_of(columns)
        self.picks = [(sig, np.array(cols, dtype=int)) for sig, cols, _ in groups.values()]
        template = bytearray(tag(1, _DOUBLE) + bytes(8))
        slots = [1]  # where each double's 8 bytes start, in value order: t, then the groups'
        for number, (_, cols, _) in enumerate(groups.values(), start=2):
            body, at = bytearray(), []
            for k in range(1, len(cols) + 1):
                body += tag(k, _DOUBLE)
                at.append(len(body))
                body += bytes(8)
            head = tag(number, _LENGTH) + varint(len(body))
            slots += [len(template) + len(head) + a for a in at]
            template += head + body
        self._template = np.frombuffer(bytes(template), np.uint8)
        self._columns = (np.asarray(slots)[:, None] + np.arange(8)).ravel()
        sid = mcap.register_schema(SCHEMA, "protobuf", schema_data(groups))
        self.channel = mcap.register_channel(f"{topic}/state", "protobuf", sid)

    def rows(self, first_row: int, n: int) -> np.ndarray:
        """Which of n rows from first_row are viewed: those whose row numbers are multiples of every."""
        return np.arange(-first_row % self.every, n, self.every)

    def encode(self, time_s: np.ndarray, values: np.ndarray) -> list[bytes]:
        """Messages of rows: time_s (m,) [s] and values (m, doubles) in the view's field order."""
        rows = np.ascontiguousarray(np.column_stack([time_s, values]), dtype="<f8")
        buf = np.tile(self._template, (len(rows), 1))
        buf[:, self._columns] = rows.view(np.uint8)
        blob, width = buf.tobytes(), buf.shape[1]
        return [blob[k : k + width] for k in range(0, len(blob), width)]

    def write(self, first_row: int, signals: Mapping[str, np.ndarray]) -> None:
        """Rows of signals whose row numbers (from first_row) are multiples of every."""
        time_s = np.asarray(signals["time"], dtype=float)
        rows = self.rows(first_row, len(time_s))
        if not len(rows):
            return
        values = np.concatenate([np.asarray(signals[sig], dtype=float)[rows][:, cols] for sig, cols in self.picks], axis=1)
        for ns, data in zip(np.rint(time_s[rows] * 1e9).astype(np.int64).tolist(), self.encode(time_s[rows], values)):
            self.mcap.add_message(self.channel, log_time=ns, publish_time=ns, data=data)
