"""The reader's salvage: walk an MCAP file record by record, checking every chunk, and
put the recovered blocks of an episode back together.

    with open(path, "rb") as f:
        for event in walk(f, keep=lambda channel_id: channel_id in bulk):
            ...                       # Header, Metadata, Channel, ChunkMessages, BadRecord, End
    runs = assemble(layout, blocks)   # continuous runs of rows, as numpy arrays per signal

Why not `mcap`'s readers: the seeking reader needs the summary at the end of the file, so
it reads nothing from a file cut off mid-write (a crash, `kill -9`); the streaming reader
recovers the complete chunks but raises at the cut, returns corrupted rows silently, or
with `validate_crcs=True` aborts the whole read at the first bad chunk. This walker reads
the records of the MCAP spec (https://mcap.dev/spec) in file order and:

- checks each chunk on its own: decompression, uncompressed size and CRC-32; a bad chunk
  is reported (`BadRecord`: offset and reason) and skipped, and the walk goes on;
- stops at the first record that does not fit in the file (`End.cut_at`): everything
  before it has been yielded, nothing after it is guessed at;
- yields the messages of a chunk only for the channel ids `keep` accepts, as memoryviews
  into the decompressed chunk (no copies).

A length field that is itself corrupted cannot be told from a cut (the record seems to
run past the end of the file), so the walk stops there too; the reader reports it as a cut.
Channel records inside a chunk come in its `ChunkMessages.channels`. Chunk compression:
none, zstd or lz4 (the packages `mcap` installs). Memory: one chunk at a time plus what
the caller keeps. No record is ever trusted past its own bounds. This module parses
bytes itself and does not import `mcap`.

`assemble` turns the blocks of one episode (first row, row count, payload: each signal's
rows in layout order, see `transfer.logs`) into continuous runs of rows, skipping blocks
whose size does not fit the layout and blocks that overlap rows already placed;
`episodes` makes an Episode of each run and notes what was lost; `episode_record` parses
and CRC-checks an episode's metadata record.
"""

from __future__ import annotations

import dataclasses
import json
import struct
import zlib
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from robots.errors import UserError
from transfer.rollouts import REQUIRED_SIGNALS, Episode, EpisodeMeta

MAGIC = b"\x89MCAP0\r\n"
# opcodes of the MCAP spec
HEADER, FOOTER, SCHEMA, CHANNEL, MESSAGE, CHUNK, METADATA, DATA_END = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x0C, 0x0F
EPISODE_KEYS = ("episode", "channel", "meta", "layout", "columns", "recording")  # of s2r.episode
_OPLEN = struct.Struct("<BQ")
_CHUNK_HEAD = struct.Struct("<QQQI")  # start time, end time, uncompressed size, crc
_MESSAGE_HEAD = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time
_U16, _U32, _U64 = struct.Struct("<H"), struct.Struct("<I"), struct.Struct("<Q")


class NotMcapError(ValueError):
    """The file does not start with the MCAP magic."""


@dataclass(frozen=True)
class Header:
    profile: str
    library: str


@dataclass(frozen=True)
class Metadata:
    name: str
    data: dict[str, str]


@dataclass(frozen=True)
class Channel:
    id: int
    topic: str
    message_encoding: str
    metadata: dict[str, str]


@dataclass(frozen=True)
class ChunkMessages:
    """A chunk that passed its checks: its channels, and the kept messages as
    (channel_id, log_time_ns, data)."""

    offset: int
    messages: list[tuple[int, int, memoryview]]
    channels: list[Channel]


@dataclass(frozen=True)
class BadRecord:
    """A record that failed its checks and was skipped."""

    offset: int  # byte offset of the record in the file
    kind: str  # chunk | metadata | channel
    reason: str


@dataclass(frozen=True)
class End:
    """How the walk ended: footer reached, or cut at a byte offset."""

    complete: bool  # footer and closing magic read
    bytes_read: int  # end of the last complete record
    cut_at: int | None  # offset of the first incomplete record (None if complete)
    chunks_ok: int
    chunks_bad: int


Event = Header | Metadata | Channel | ChunkMessages | BadRecord | End


def walk(f: BinaryIO, keep: Callable[[int], bool]) -> Iterator[Event]:
    """Events of an MCAP stream in file order, ending with one `End`; see the module docstring.

    Raises:
        NotMcapError: the first 8 bytes are not the MCAP magic.
    """
    head = f.read(len(MAGIC))
    if head != MAGIC:
        raise NotMcapError(f"it starts with {head[:8]!r}, not the MCAP magic")
    pos, ok, bad = len(MAGIC), 0, 0
    while True:
        frame = f.read(_OPLEN.size)
        if len(frame) < _OPLEN.size:
            yield End(False, pos, pos, ok, bad)
            return
        opcode, length = _OPLEN.unpack(frame)
        body = f.read(length)
        if len(body) < length:
            yield End(False, pos, pos, ok, bad)
            return
        start, pos = pos, pos + _OPLEN.size + length
        if opcode == CHUNK:
            result = _chunk(memoryview(body), start, keep)
            ok, bad = ok + isinstance(result, ChunkMessages), bad + isinstance(result, BadRecord)
            yield result
        elif opcode in _PARSERS:
            try:
                yield _PARSERS[opcode](memoryview(body))
            except (struct.error, UnicodeDecodeError) as err:
                yield BadRecord(start, _KINDS[opcode], str(err))
        elif opcode == FOOTER:
            complete = f.read(len(MAGIC)) == MAGIC
            yield End(complete, pos + (len(MAGIC) if complete else 0), None if complete else pos, ok, bad)
            return


def _chunk(body: memoryview, offset: int, keep: Callable[[int], bool]) -> ChunkMessages | BadRecord:
    try:
        _, _, size, crc = _CHUNK_HEAD.unpack_from(body, 0)
        compression, at = _string(body, _CHUNK_HEAD.size)
        (nbytes,) = _U64.unpack_from(body, at)
        packed = body[at + 8 : at + 8 + nbytes]
        if len(packed) != nbytes:
            return BadRecord(offset, "chunk", f"records field of {nbytes} bytes overruns the chunk")
        data = _decompress(packed, compression, size)
    except Exception as err:  # zstd/lz4/struct raise many types on garbage input
        return BadRecord(offset, "chunk", f"cannot decode ({type(err).__name__}: {err})")
    if len(data) != size:
        return BadRecord(offset, "chunk", f"decompressed to {len(data)} bytes, header says {size}")
    if crc and zlib.crc32(data) != crc:
        return BadRecord(offset, "chunk", f"CRC mismatch (stored {crc:08x}, computed {zlib.crc32(data):08x})")
    view = memoryview(data)
    messages: list[tuple[int, int, memoryview]] = []
    channels: list[Channel] = []
    at = 0
    try:
        while at < len(view):
            opcode, length = _OPLEN.unpack_from(view, at)
            at += _OPLEN.size
            if opcode == MESSAGE:
                channel_id, _, log_time, _ = _MESSAGE_HEAD.unpack_from(view, at)
                if keep(channel_id):
                    messages.append((channel_id, log_time, view[at + _MESSAGE_HEAD.size : at + length]))
            elif opcode == CHANNEL:
                channels.append(_channel(view[at : at + length]))
            at += length
    except (struct.error, UnicodeDecodeError) as err:
        return BadRecord(offset, "chunk", f"records do not parse ({err})")
    return ChunkMessages(offset, messages, channels)


def _decompress(packed: memoryview, compression: str, size: int) -> bytes:
    if compression == "":
        return bytes(packed)
    if compression == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompress(packed, max_output_size=size)
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.decompress(packed)
    raise ValueError(f"unknown compression {compression!r}")


def _string(buf: memoryview, at: int) -> tuple[str, int]:
    (n,) = _U32.unpack_from(buf, at)
    end = at + 4 + n
    if end > len(buf):
        raise struct.error(f"string of {n} bytes overruns its record")
    return bytes(buf[at + 4 : end]).decode(), end


def _map(buf: memoryview, at: int) -> tuple[dict[str, str], int]:
    (n,) = _U32.unpack_from(buf, at)
    end, at, out = at + 4 + n, at + 4, {}
    while at < end:
        key, at = _string(buf, at)
        out[key], at = _string(buf, at)
    return out, end


def _metadata(body: memoryview) -> Metadata:
    name, at = _string(body, 0)
    data, _ = _map(body, at)
    return Metadata(name, data)


def _header(body: memoryview) -> Header:
    profile, at = _string(body, 0)
    return Header(profile, _string(body, at)[0])


def _channel(body: memoryview) -> Channel:
    (cid,) = _U16.unpack_from(body, 0)
    topic, at = _string(body, 4)  # after id and schema id
    encoding, at = _string(body, at)
    metadata, _ = _map(body, at)
    return Channel(cid, topic, encoding, metadata)


_PARSERS: dict[int, Callable[[memoryview], Event]] = {HEADER: _header, METADATA: _metadata, CHANNEL: _channel}
_KINDS = {HEADER: "header", METADATA: "metadata", CHANNEL: "channel"}

# one block of an episode: (first row, row count, payload)
Block = tuple[int, int, memoryview]


@dataclass(frozen=True)
class Runs:
    """An episode's recovered rows: continuous runs, and what did not fit."""

    runs: list[tuple[int, dict[str, np.ndarray]]] = field(default_factory=list)  # (first row, signals)
    holes: list[tuple[int, int]] = field(default_factory=list)  # [first, last] rows missing between runs
    wrong_size: int = 0  # blocks whose payload does not match the layout
    overlapping: int = 0  # blocks repeating rows already placed

    @property
    def rows(self) -> int:
        return sum(len(sig["time"]) for _, sig in self.runs) if self.runs else 0


def assemble(layout: Sequence[dict], blocks: Sequence[Block], wanted: set[str] | None = None) -> Runs:
    """Runs of consecutive rows from blocks; layout: [{name, dtype, shape}] in payload order."""
    sizes = [np.dtype(s["dtype"]).itemsize * int(np.prod(s["shape"])) for s in layout]
    fits = [b for b in blocks if len(b[2]) == b[1] * sum(sizes)]
    groups: list[list[Block]] = []
    overlapping = 0
    for b in sorted(fits, key=lambda b: b[0]):
        end = groups[-1][-1][0] + groups[-1][-1][1] if groups else None
        if end is None or b[0] > end:
            groups.append([b])
        elif b[0] == end:
            groups[-1].append(b)
        else:
            overlapping += 1
    out = Runs(wrong_size=len(blocks) - len(fits), overlapping=overlapping)
    for before, after in zip(groups, groups[1:]):
        out.holes.append((before[-1][0] + before[-1][1], after[0][0] - 1))
    for group in groups:
        n = sum(b[1] for b in group)
        sig = {s["name"]: np.empty((n, *s["shape"]), s["dtype"]) for s in layout if wanted is None or s["name"] in wanted}
        at = 0
        for _, k, payload in group:
            offset = 0
            for s, size in zip(layout, sizes):
                if s["name"] in sig:
                    flat = np.frombuffer(payload, s["dtype"], k * int(np.prod(s["shape"])), offset)
                    sig[s["name"]][at : at + k] = flat.reshape(k, *s["shape"])
                offset += k * size
            at += k
        out.runs.append((group[0][0], sig))
    return out


@dataclass(frozen=True)
class EpisodeInfo:
    """What the log says about one returned episode besides its meta."""

    index: int  # the episode's number in the file
    first_row: int  # row of the file's episode this segment starts at (0 unless split)
    rows_written: int | None  # rows the writer ended the episode with (None: it never ended)
    columns: dict[str, list[str]]  # column names per signal
    recording: dict  # how it was recorded (free-form, as the writer got it)


def episode_record(data: dict[str, str], notes: list[str]) -> dict | None:
    """An `s2r.episode` metadata record, parsed and CRC-checked; None (and a note) if bad."""
    try:
        if record_crc({k: data[k] for k in EPISODE_KEYS}) != data["crc32"]:
            raise ValueError("CRC mismatch")
        meta = json.loads(data["meta"])
        fields = {f.name: str(f.type) for f in dataclasses.fields(EpisodeMeta)}
        kwargs: dict[str, Any] = {k: tuple(v) if fields[k].startswith("tuple") else v
                                  for k, v in meta.items() if k in fields}
        return {"episode": int(data["episode"]), "channel": int(data["channel"]), "meta": EpisodeMeta(**kwargs),
                "layout": json.loads(data["layout"]), "columns": json.loads(data["columns"]),
                "recording": json.loads(data["recording"])}
    except (KeyError, ValueError, TypeError) as err:
        notes.append(f"episode record {data.get('episode', '?')} is unreadable ({err}); its data is skipped")
        return None


def episodes(rec: dict, blocks: list, rows_written: int | None, signals, notes: list[str], path: Path):
    """(Episode, EpisodeInfo) per continuous run of rows of one episode, with notes on losses."""
    wanted = None if signals is None else {*REQUIRED_SIGNALS, *signals}
    runs = assemble(rec["layout"], blocks, wanted)
    name = f"episode {rec['episode']} ({rec['meta'].target or rec['meta'].robot})"
    if runs.wrong_size or runs.overlapping:
        notes.append(f"{name}: skipped {runs.wrong_size} block(s) of the wrong size, {runs.overlapping} overlapping")
    if not runs.runs:
        notes.append(f"{name}: no rows recovered")
    elif runs.holes:
        holes = ", ".join(f"{a}-{b}" for a, b in runs.holes)
        notes.append(f"{name}: rows {holes} lost; returned as {len(runs.runs)} episodes")
    if rows_written is None and runs.runs:
        notes.append(f"{name}: {runs.rows} rows recovered; the recording never ended it")
    elif rows_written is not None and runs.rows < rows_written:
        notes.append(f"{name}: {runs.rows} of {rows_written} rows recovered")
    for first, sig in runs.runs:
        try:
            ep = Episode(rec["meta"], sig)
        except ValueError as err:
            raise UserError(f"{path}: {name}: {err}; a log needs {', '.join(REQUIRED_SIGNALS)}") from None
        yield ep, EpisodeInfo(rec["episode"], first, rows_written, rec["columns"], rec["recording"])


def record_crc(record: Mapping[str, str]) -> str:
    """CRC-32 of an episode record's fields (metadata records have no CRC of their own)."""
    return f"{zlib.crc32(chr(0).join(record[k] for k in EPISODE_KEYS).encode()):08x}"
