"""Rollout logs in MCAP: a fast bulk channel per episode, a Foxglove-viewable one beside it.

    with LogWriter("rollouts.mcap") as w:
        ep = w.begin_episode(EpisodeMeta(robot="littledog", ...), recording={"noise": ...})
        w.add_model(ep, model)          # optional: the 3D scene (transfer.log_3d)
        w.append(ep, {"time": t, "qpos": q, "qvel": v, "ctrl": u})   # (n, ...) rows, any n
        w.end_episode(ep)
    log = read_log("rollouts.mcap", robot="littledog")    # log.episodes, log.report

Layout (docs/log_schema.md has the full schema, for converting a real robot's logs):

- `/s2r/epNNNN/bulk`: message encoding `s2r.block`. Each message is a block of consecutive
  rows of one episode: `<QI` (first row, row count) then each signal's rows as raw
  little-endian C-order bytes, in the episode's layout order. Floats are float32 by default
  (`float_dtype`), `time` float64, integer signals kept. One block per `flush_every_s` of
  data, and every block ends its MCAP chunk and is flushed to the OS: a killed writer
  loses at most the block it was filling (default 1 s of data).
- `/s2r/epNNNN/state` (protobuf `s2r.State`, transfer.log_view) at `view_hz`: base pose,
  joint positions, commands, torques and contacts by name, for Foxglove's plots. Readers
  here skip it.
- With `foxglove_3d` (default) and a model per episode (`add_model`): the model as an MJB
  attachment, `/s2r/scene` (`foxglove.SceneUpdate`: the board and every body's geoms) and
  `/s2r/tf` (`foxglove.FrameTransforms`, a frame per body) at `view_hz`, so Foxglove's 3D
  panel shows the robots walking on their boards (transfer.log_3d has the layout).
  Readers here skip them; `transfer.log_3d.read_models` loads the models back.
- Metadata records, outside chunks: `s2r.log` (format, version) first; `s2r.episode` per
  episode before its first block (EpisodeMeta, layout, column names, the free-form
  `recording` dict and a CRC-32 of them); `s2r.episode_end` (rows) when it ends.

Reading walks the file record by record (`transfer.log_salvage`), validates each chunk's
CRC, skips and reports bad chunks, and stops at a cut, so a file cut off mid-write yields
every complete chunk before the cut. An episode whose rows have a hole (a bad chunk)
comes back as two Episodes (an Episode is continuous); `LogContents.report` says what was
recovered and lost. Arrays come back in their stored dtype (float32 by default).

Why this encoding (docs/log_schema.md, benchmarks/bench_logs.py): float32 blocks in lz4
chunks read at 0.6–1.1 M steps/s and write at 0.85–0.93 M, 30–80× one JSON message per
step, in files 2.5× smaller. The view costs most of the writer's time (mcap spends ~5 µs a
message) and a third of the file; `view_hz=0` drops it. Memory: the writer holds one
block per open episode; the reader holds the file's bulk payloads until it returns the arrays.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import os
import struct
from collections import defaultdict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from robots.errors import UserError
from transfer import log_salvage as salvage
from transfer.log_salvage import BadRecord, EpisodeInfo, record_crc
from transfer.log_view import StateView
from transfer.rollouts import REQUIRED_SIGNALS, Episode, EpisodeMeta

if TYPE_CHECKING:
    import mujoco

log = logging.getLogger(__name__)

FORMAT, VERSION = "s2r-log", "1"
LIBRARY = "sim2real-transfer"  # the MCAP header's library field starts with it
BLOCK_ENCODING = "s2r.block"
LOG_RECORD, EPISODE_RECORD, END_RECORD = "s2r.log", "s2r.episode", "s2r.episode_end"
_BLOCK_HEAD = struct.Struct("<QI")  # first row, row count


@dataclass
class _Open:
    """Writer-side state of one episode."""

    index: int
    meta: EpisodeMeta
    recording: dict
    columns: dict[str, list[str]]
    layout: list[dict] | None = None
    channel: int = 0
    view: StateView | None = None
    buffers: dict[str, list[np.ndarray]] = dataclasses.field(default_factory=dict)
    poses: list[np.ndarray] = dataclasses.field(default_factory=list)  # rows' body poses, for the 3D view
    buffered: int = 0
    rows: int = 0
    blocks: int = 0
    open: bool = True


class LogWriter:
    """Streams episodes into one MCAP file; `begin_episode` → `append`* → `end_episode`.

    Episodes may interleave (parallel simulations). `close()` (or leaving the `with`
    block, also on an exception) ends open episodes and writes the MCAP summary.

    The file is opened at the first `begin_episode`, so a recorder that fails before it
    (a bad input) writes nothing. An existing file is refused unless `overwrite=True`;
    then the new log is written beside it and renamed over it when it closes, and a run
    that fails leaves the old one as it was.

    Args:
        path: the file to write.
        overwrite: replace an existing file at path (else UserError).
        float_dtype: storage dtype of float signals (`time` is always float64).
        flush_every_s: data per block and chunk [s of episode time]; the most a kill loses.
        view_hz: rate of the Foxglove plot channels and 3D transforms (0: none).
        foxglove_3d: write the 3D channels and model attachments for episodes given a model.
        compression: chunk compression, "lz4" (the default: the writer's time with the 3D
            view ~0.8x zstd's, reads ~1.5x faster), "zstd" (files 15-25 % smaller) or "none".
    """

    def __init__(self, path: str | Path, *, float_dtype=np.float32, flush_every_s: float = 1.0,
                 view_hz: float = 50.0, compression: str = "lz4", overwrite: bool = False,
                 foxglove_3d: bool = True):
        from mcap.writer import CompressionType

        kinds = {"lz4": CompressionType.LZ4, "zstd": CompressionType.ZSTD, "none": CompressionType.NONE}
        if compression not in kinds:
            raise UserError(f"log compression {compression!r} is unknown; choose one of {', '.join(kinds)}")
        self.path = Path(path)
        if self.path.exists() and not overwrite:
            raise UserError(f"{self.path} exists; give another out= or overwrite=true to replace it")
        if self.path.is_dir():
            raise UserError(f"{self.path} is a directory; out= names the log file to write")
        self._compression = kinds[compression]
        self._replace = self.path.exists()
        self.float_dtype = np.dtype(float_dtype)
        self.flush_every_s, self.view_hz = float(flush_every_s), float(view_hz)
        self.foxglove_3d = bool(foxglove_3d)
        self.mcap: Any = None
        self._scene: Any = None  # transfer.log_3d.Scene3D, made at the first add_model
        self._episodes: list[_Open] = []
        self._closed = False

    def _open(self) -> None:
        from mcap.writer import Writer

        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._target = self.path.with_name(f".{self.path.name}.tmp") if self._replace else self.path
        self._file = self._target.open("wb")
        # chunks end at block boundaries (flush); the size limit only guards huge blocks
        self.mcap = Writer(self._file, chunk_size=64 << 20, compression=self._compression)
        self.mcap.start(profile="", library=f"{LIBRARY} {FORMAT}/{VERSION}")
        self.mcap.add_metadata(LOG_RECORD, {"format": FORMAT, "version": VERSION})

    def begin_episode(self, meta: EpisodeMeta, recording: Mapping[str, Any] | None = None,
                      columns: Mapping[str, Sequence[str]] | None = None) -> int:
        """A new episode's index. columns: names of each signal's columns (default `qpos[3]`)."""
        if self.mcap is None:
            self._open()
        index = len(self._episodes)
        self._episodes.append(_Open(index, meta, dict(recording or {}), {k: list(v) for k, v in (columns or {}).items()}))
        return index

    @property
    def wants_models(self) -> bool:
        """Whether `add_model` writes anything: the 3D channels are on (foxglove_3d, view_hz > 0)."""
        return self.foxglove_3d and self.view_hz > 0

    def add_model(self, episode: int, model: mujoco.MjModel) -> None:
        """The MjModel episode simulates, before its first rows: attached, drawn in 3D (transfer.log_3d).

        Give `append` the rows' body poses as well, else they are computed from qpos.
        Nothing happens unless `wants_models`.
        """
        ep = self._episodes[episode]
        if ep.layout is not None:
            raise ValueError(f"episode {episode}: add_model comes before its first append")
        if not self.wants_models:
            return
        if self._scene is None:
            from transfer.log_3d import Scene3D

            self._scene = Scene3D(self.mcap, self.float_dtype)
        self._scene.add_episode(ep.index, model)

    def append(self, episode: int, signals: Mapping[str, np.ndarray], poses: np.ndarray | None = None) -> None:
        """Rows (n, ...) of every signal of the episode; copied, so live views are fine.

        poses: (n, nbody, 7) world position and quaternion (w x y z) of every body of the
        episode's model (MuJoCo's xpos, xquat), for the 3D transforms; ignored without one.
        """
        ep = self._episodes[episode]
        if not ep.open:
            raise ValueError(f"episode {episode} has ended")
        if ep.layout is None:
            self._start(ep, signals)
        assert ep.layout is not None
        names = [s["name"] for s in ep.layout]
        if set(signals) != set(names):
            raise ValueError(f"episode {episode}: signals {sorted(signals)} differ from its first rows' {sorted(names)}")
        rows = {s["name"]: np.array(signals[s["name"]], dtype=s["dtype"]) for s in ep.layout}
        bad = [f"{s['name']} {r.shape}" for s, r in zip(ep.layout, rows.values()) if list(r.shape[1:]) != s["shape"]]
        n = {len(r) for r in rows.values()}
        if bad or len(n) != 1:
            raise ValueError(f"episode {episode}: rows {', '.join(bad) or sorted(n)} do not fit its layout "
                             f"{[(s['name'], s['shape']) for s in ep.layout]} or one row count")
        for name, r in rows.items():
            ep.buffers[name].append(r)
        count = n.pop()
        if poses is not None and self._scene is not None and self._scene.has(ep.index):
            p = np.array(poses, dtype=float)
            if p.shape != (count, self._scene.nbody(ep.index), 7):
                raise ValueError(f"episode {episode}: poses {p.shape} are not (rows, nbody, 7) = "
                                 f"({count}, {self._scene.nbody(ep.index)}, 7)")
            ep.poses.append(p)
        ep.rows += count
        ep.buffered += count
        block = self.rows_per_block(ep.meta.control_dt_s)
        if ep.buffered >= block:
            self._emit(ep, block)

    def rows_per_block(self, control_dt_s: float) -> int:
        """Rows of an episode sampled every control_dt_s [s] that make one block (and chunk)."""
        return max(1, int(round(self.flush_every_s / control_dt_s)))

    def end_episode(self, episode: int) -> None:
        ep = self._episodes[episode]
        if not ep.open:
            return
        ep.open = False
        if ep.buffered:
            self._emit(ep, ep.buffered)
        if self._scene is not None:
            self._scene.end(ep.index)
        self.mcap.add_metadata(END_RECORD, {"episode": str(ep.index), "rows": str(ep.rows)})
        self.mcap.flush()
        ep.buffers.clear()

    def close(self) -> None:
        if self._closed:
            return
        if self.mcap is None:
            self._open()  # no episode: an empty, valid log
        for ep in self._episodes:
            self.end_episode(ep.index)
        self.mcap.finish()
        self._file.close()
        self._closed = True
        if self._target != self.path:
            os.replace(self._target, self.path)

    def __enter__(self) -> LogWriter:
        return self

    def __exit__(self, exc_type, *exc) -> None:
        if exc_type is not None and (self.mcap is None or self._replace):
            # failed before the first episode, or while replacing a log: leave the file as it was
            self._closed = True
            if self.mcap is not None:
                self._file.close()
                self._target.unlink(missing_ok=True)
            return
        self.close()

    def _start(self, ep: _Open, signals: Mapping[str, np.ndarray]) -> None:
        missing = [s for s in REQUIRED_SIGNALS if s not in signals]
        if missing:
            raise ValueError(f"episode {ep.index} of {ep.meta.robot}: missing signals {missing}")
        order = [*REQUIRED_SIGNALS, *(s for s in signals if s not in REQUIRED_SIGNALS)]
        ep.layout = []
        for name in order:
            arr = np.asarray(signals[name])
            shape = list(arr.shape[1:])
            ep.layout.append({"name": name, "dtype": self._dtype(name, arr).str, "shape": shape})
            width = int(np.prod(shape))
            ep.columns.setdefault(name, [name] if not shape else [f"{name}[{i}]" for i in range(width)])
            ep.buffers[name] = []
        topic = f"/s2r/ep{ep.index:04d}"
        ep.channel = self.mcap.register_channel(f"{topic}/bulk", BLOCK_ENCODING, 0, {"episode": str(ep.index)})
        if self.view_hz > 0:
            every = max(1, int(round(1.0 / (self.view_hz * ep.meta.control_dt_s))))
            ep.view = StateView(self.mcap, topic, ep.columns, every)
        record = {
            "episode": str(ep.index), "channel": str(ep.channel),
            "meta": json.dumps(dataclasses.asdict(ep.meta), default=_jsonable),
            "layout": json.dumps(ep.layout), "columns": json.dumps(ep.columns),
            "recording": json.dumps(ep.recording, default=_jsonable),
        }
        self.mcap.add_metadata(EPISODE_RECORD, {**record, "crc32": record_crc(record)})

    def _dtype(self, name: str, arr: np.ndarray) -> np.dtype:
        if name == "time":
            return np.dtype("<f8")
        if arr.dtype == bool:
            return np.dtype("u1")
        if np.issubdtype(arr.dtype, np.integer):
            return arr.dtype.newbyteorder("<")
        return self.float_dtype.newbyteorder("<")

    def _emit(self, ep: _Open, block: int) -> None:
        assert ep.layout is not None
        data = {k: np.concatenate(v) for k, v in ep.buffers.items()}
        poses = np.concatenate(ep.poses) if ep.poses else None
        scene = self._scene if self._scene is not None and self._scene.has(ep.index) else None
        first = ep.rows - ep.buffered
        start = 0
        while ep.buffered - start >= block:
            n = block
            if ep.view is not None:  # the block's view rows go in the block's chunk
                ep.view.write(first + start, {k: v[start : start + n] for k, v in data.items()})
                if scene is not None:
                    rows = start + ep.view.rows(first + start, n)
                    scene.write(ep.index, data["time"][rows], None if poses is None else poses[rows], data["qpos"][rows])
            parts = [_BLOCK_HEAD.pack(first + start, n)]
            parts += [np.ascontiguousarray(data[s["name"]][start : start + n]).tobytes() for s in ep.layout]
            t = int(round(float(data["time"][start]) * 1e9))
            self.mcap.add_message(ep.channel, log_time=t, publish_time=t, data=b"".join(parts), sequence=ep.blocks)
            ep.blocks += 1
            start += n
            self.mcap.flush()  # ends the chunk and flushes the file: a kill loses at most one block
        ep.buffered -= start
        ep.buffers = {k: [v[start:]] for k, v in data.items()}
        ep.poses = [] if poses is None else [poses[start:]]


def write_log(path: str | Path, episodes: Sequence[Episode], recording: Sequence[Mapping] | None = None,
              columns: Sequence[Mapping] | None = None, models: Sequence[mujoco.MjModel] | None = None,
              **writer_options) -> Path:
    """Write whole episodes (e.g. converted from a real robot's logs) to path; returns path.

    models: the MjModel of each episode, for the 3D view (body poses from its qpos).
    """
    with LogWriter(path, **writer_options) as w:
        for i, ep in enumerate(episodes):
            k = w.begin_episode(ep.meta, recording[i] if recording else None, columns[i] if columns else None)
            if models:
                w.add_model(k, models[i])
            w.append(k, ep.signals)
            w.end_episode(k)
    return Path(path)


@dataclass(frozen=True)
class ReadReport:
    """What a read recovered: bytes, chunks, skipped records, and notes on lost rows."""

    path: str
    file_bytes: int
    bytes_read: int  # end of the last complete record
    complete: bool  # the file ends with its footer (it was closed properly)
    chunks_read: int
    bad_records: tuple[BadRecord, ...]
    notes: tuple[str, ...]  # one line per loss: cut, bad chunk, split or short episode
    topics: tuple[str, ...] = ()  # every channel's topic, sorted

    @property
    def recovered(self) -> bool:
        """True when the reader had to salvage: the file was cut off or had bad records."""
        return not self.complete or bool(self.bad_records)

    @property
    def message(self) -> str:
        if not self.recovered:
            return f"complete: {self.chunks_read} chunks, {self.file_bytes} bytes"
        return "recovered: " + "; ".join(self.notes)


@dataclass(frozen=True)
class LogContents:
    episodes: list[Episode]
    info: list[EpisodeInfo]  # aligned with episodes
    report: ReadReport


def read_log(path: str | Path, robot: str | None = None, require: Sequence[str] = (),
             signals: Sequence[str] | None = None) -> LogContents:
    """Every recoverable episode of a log; see the module docstring.

    Args:
        robot: the robot the log must be of (UserError otherwise).
        require: signals every episode must have (UserError otherwise).
        signals: read only these (plus the required time, qpos, qvel, ctrl); None: all.

    Raises:
        UserError: no such file, not MCAP, not an s2r log, another robot, missing signals.
    """
    path = Path(path)
    if not path.is_file():
        raise UserError(f"{path}: no such file")
    records: dict[int, dict] = {}
    ends: dict[int, int] = {}
    owner: dict[int, int] = {}  # bulk channel id -> episode
    blocks: dict[int, list[tuple[int, int, memoryview]]] = defaultdict(list)
    topics: set[str] = set()
    bad: list[BadRecord] = []
    notes: list[str] = []
    is_s2r = False
    end = salvage.End(False, 0, 0, 0, 0)
    with path.open("rb") as f:
        try:
            for ev in salvage.walk(f, keep=owner.__contains__):
                if isinstance(ev, salvage.ChunkMessages):
                    topics.update(c.topic for c in ev.channels)
                    for cid, _, data in ev.messages:
                        row0, n = _BLOCK_HEAD.unpack_from(data) if len(data) >= _BLOCK_HEAD.size else (0, -1)
                        blocks[owner[cid]].append((row0, n, data[_BLOCK_HEAD.size :]))
                elif isinstance(ev, salvage.Metadata):
                    is_s2r |= ev.name in (LOG_RECORD, EPISODE_RECORD)
                    if ev.name == EPISODE_RECORD and (rec := salvage.episode_record(ev.data, notes)):
                        records[rec["episode"]] = rec
                        owner[rec["channel"]] = rec["episode"]
                    elif ev.name == END_RECORD and all(ev.data.get(k, "").isdigit() for k in ("episode", "rows")):
                        ends[int(ev.data["episode"])] = int(ev.data["rows"])
                elif isinstance(ev, salvage.Channel):
                    topics.add(ev.topic)
                elif isinstance(ev, salvage.Header):
                    is_s2r |= ev.library.startswith(LIBRARY)
                elif isinstance(ev, BadRecord):
                    bad.append(ev)
                    notes.append(f"bad {ev.kind} at byte {ev.offset} skipped: {ev.reason}")
                elif isinstance(ev, salvage.End):
                    end = ev
        except salvage.NotMcapError as err:
            raise UserError(f"{path}: not an MCAP file ({err})") from None
    size = path.stat().st_size
    if not is_s2r:
        cut = "" if end.complete else f"; it is cut off at byte {end.bytes_read} of {size}"
        raise UserError(f"{path}: not a sim2real-transfer log (no s2r channels; its topics: "
                        f"{', '.join(sorted(topics)) or 'none'}{cut}); convert it as docs/log_schema.md describes")
    if not end.complete:
        notes.insert(0, f"file cut off at byte {end.bytes_read} of {size} (no footer): read the "
                        f"{end.chunks_ok} complete chunks before the cut")
    losses = len(notes)
    episodes, info = [], []
    for index in sorted(records):
        for ep, inf in salvage.episodes(records[index], blocks.get(index, []), ends.get(index), signals, notes, path):
            episodes.append(ep)
            info.append(inf)
    if not end.complete and len(notes) == losses == 1:
        notes.append("every episode ended and came back whole: no rows lost" if records else
                     "no episode had begun before the cut: the file holds no data")
    report = ReadReport(str(path), size, end.bytes_read, end.complete, end.chunks_ok, tuple(bad), tuple(notes),
                        tuple(sorted(topics)))
    if report.recovered:
        log.warning("%s: %s", path, report.message)
    _check(path, records, episodes, info, robot, require)
    return LogContents(episodes, info, report)


def _check(path: Path, records: dict, episodes: list[Episode], info: list[EpisodeInfo],
           robot: str | None, require: Sequence[str]) -> None:
    robots = sorted({r["meta"].robot for r in records.values()})
    if robot is not None and robots and robots != [robot]:
        raise UserError(f"{path}: a log of {', '.join(robots)}, not {robot}; "
                        f"record one of {robot} (s2r rollout robot={robot}) or use robot={robots[0]}")
    for ep, inf in zip(episodes, info):
        missing = [s for s in require if s not in ep.signals]
        if missing:
            raise UserError(f"{path}: episode {inf.index} ({ep.meta.target or ep.meta.robot}) has no "
                            f"{', '.join(missing)}; it has {', '.join(ep.signals)}")


def _jsonable(x: Any) -> Any:
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, Path):
        return str(x)
    raise TypeError(f"{type(x).__name__} is not JSON serializable")
