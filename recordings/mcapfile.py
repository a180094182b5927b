"""MCAP files of ardoise runs: one channel per key, JSON messages, JSON Schema per type.

Layout of a recording:

* one schema per message type (``Poses/1``), encoding ``jsonschema``;
* one channel per key (topic ``world/poses``), message encoding ``json``,
  channel metadata ``deterministic`` ("true" for what replay compares);
* log time and publish time = sim time of the message's tick [ns];
* metadata ``ardoise.run`` (run id, mode, rates, the launch file, package
  versions, seed) at the start and ``ardoise.summary`` (counts, drops,
  rejections, outcome) at the end.

A recorder killed mid-run (SIGKILL) leaves a file without its footer and index:
:class:`McapSink` hands a whole chunk to the OS at least every ``flush_s`` of
wall clock, so only that much is lost; :func:`read` reads such a file up to its
last whole record, and :func:`scan` gives the records themselves (``ardoise
repair`` rewrites them into a complete file).
"""

from __future__ import annotations

import json
import struct
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

from mcap.exceptions import EndOfFile
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Channel, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import MCAP0_MAGIC, CompressionType, Writer

from ardoise.bus import codec
from ardoise.bus.keys import Key
from ardoise.errors import ArdoiseError, InvalidParameter

RUN_METADATA = "ardoise.run"
SUMMARY_METADATA = "ardoise.summary"
PROFILE = "ardoise"


class RecordingError(ArdoiseError):
    """A recording is missing, unreadable, or not an ardoise recording."""


class McapSink:
    """Writes messages of registry keys into an MCAP file.

    Time bound: the open chunk is finalised and the file handed to the OS
    (``flush()``, no fsync: a killed process loses nothing the OS holds) once
    ``flush_s`` of ``clock`` has passed since the last flush. This is checked on
    each write, at the first message of a new sim time (so such a chunk ends
    between ticks; one that outgrows ``chunk_size`` may still end inside a
    tick), and by :meth:`flush`, which an idle writer calls.
    Data written at time t is on the OS by t + ``flush_s`` + the writer's idle
    period. Only chunk boundaries depend on the wall clock; the messages and
    their order do not (replay compares messages, never file bytes).

    It finalises chunks (mcap's ``Writer.flush()``: the chunk, its message
    index and its chunk index) rather than writing chunk-less records: the file
    stays compressed and indexed, the same reader path opens it, and what a kill
    cuts is the one record being written (a chunk), which the reader drops whole.
    """

    def __init__(
        self,
        path: str | Path,
        run_metadata: dict[str, str],
        chunk_size: int = 256 * 1024,
        flush_s: float = 0.5,  # [s] of wall clock between flushes, at most (plus the writer's idle period)
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if not flush_s > 0.0:
            raise InvalidParameter(f"flush_s must be > 0 s, got {flush_s}")
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file: IO[bytes] = open(self.path, "wb")
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        self._writer.start(profile=PROFILE, library="ardoise")
        self._writer.add_metadata(RUN_METADATA, run_metadata)
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self.counts: dict[str, int] = {}
        self._closed = False
        self._flush_s, self._clock = flush_s, clock
        _flush(self._writer, self._file)  # the header and the run metadata reach the file before any message
        self._flushed_at = clock()
        self._unflushed = 0  # messages written since the last flush
        self._last_time_ns: int | None = None
        self.flushes = 0

    def _channel(self, key: Key) -> int:
        cid = self._channels.get(key.name)
        if cid is None:
            tag = codec.schema_tag(key.type)
            sid = self._schemas.get(tag)
            if sid is None:
                sid = self._writer.register_schema(tag, "jsonschema", codec.json_schema(key.type))
                self._schemas[tag] = sid
            cid = self._writer.register_channel(
                key.topic, "json", sid, {"deterministic": "true" if key.deterministic else "false"}
            )
            self._channels[key.name] = cid
        return cid

    def write(self, key: Key, time_ns: int, payload: bytes) -> None:
        if time_ns != self._last_time_ns:
            self.flush()  # a new tick begins: the chunk may end here, if it is due
            self._last_time_ns = time_ns
        cid = self._channel(key)
        n = self.counts.get(key.name, 0)
        self._writer.add_message(cid, log_time=time_ns, data=payload, publish_time=time_ns, sequence=n)
        self.counts[key.name] = n + 1
        self._unflushed += 1

    def flush(self, force: bool = False) -> bool:
        """Finalise the open chunk and hand the file to the OS, if messages are waiting and
        ``flush_s`` has passed since the last flush (or ``force``); returns whether it did."""
        if self._closed or not self._unflushed:
            return False
        now = self._clock()
        if not force and now - self._flushed_at < self._flush_s:
            return False
        _flush(self._writer, self._file)
        self._flushed_at, self._unflushed = now, 0
        self.flushes += 1
        return True

    def close(self, summary: dict[str, str]) -> None:
        if self._closed:
            return
        self._closed = True
        self._writer.add_metadata(SUMMARY_METADATA, summary)
        self._writer.finish()
        self._file.close()


def _flush(writer: Writer, file: IO[bytes]) -> None:
    """Finish the open chunk (if it holds a message), write what the writer buffers, flush ``file``.

    mcap's public ``Writer.flush()`` does exactly this in recent releases (1.6
    has it); older ones (the project accepts mcap >= 1.2) have only the private
    steps it is made of, called here in the same order.
    """
    if hasattr(writer, "flush"):
        writer.flush()
        return
    writer._Writer__finalize_chunk()  # type: ignore[attr-defined]
    writer._Writer__flush()  # type: ignore[attr-defined]
    file.flush()


@dataclass(frozen=True)
class Record:
    topic: str
    log_time_ns: int
    payload: bytes
    deterministic: bool


@dataclass
class Recording:
    """An ardoise recording read back: its metadata and its messages in file order."""

    path: Path
    run: dict[str, str]
    summary: dict[str, str]
    records: list[Record]
    complete: bool  # False when the file was cut (read with the stream reader)

    @property
    def launch(self) -> dict:
        return json.loads(self.run.get("launch_json", "{}"))

    def topic(self, name: str) -> list[Record]:
        return [r for r in self.records if r.topic == name]


def read(path: str | Path) -> Recording:
    """Read a whole recording; a file cut mid-write is read up to the cut."""
    p = Path(path)
    if not p.exists():
        raise RecordingError(f"{p}: no such recording (expected an .mcap file written by ardoise)")
    try:
        return _read_indexed(p)
    except RecordingError:
        raise
    except Exception:
        return _read_stream(p)


def _read_indexed(p: Path) -> Recording:
    with open(p, "rb") as f:
        reader = make_reader(f)
        meta: dict[str, dict[str, str]] = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        records = [
            Record(ch.topic, msg.log_time, bytes(msg.data), ch.metadata.get("deterministic") == "true")
            for _schema, ch, msg in reader.iter_messages(log_time_order=False)
        ]
    if RUN_METADATA not in meta:
        raise RecordingError(f"{p}: not an ardoise recording (no {RUN_METADATA} metadata)")
    return Recording(p, meta[RUN_METADATA], meta.get(SUMMARY_METADATA, {}), records, True)


def _read_stream(p: Path) -> Recording:
    found = scan(p)
    meta = {rec.name: dict(rec.metadata) for rec in found.records if isinstance(rec, Metadata)}
    if RUN_METADATA not in meta:
        raise RecordingError(f"{p}: not a readable ardoise recording (no {RUN_METADATA} metadata)")
    channels: dict[int, Channel] = {}
    records: list[Record] = []
    for rec in found.records:
        if isinstance(rec, Channel):
            channels[rec.id] = rec
        elif isinstance(rec, Message):
            ch = channels[rec.channel_id]
            records.append(Record(ch.topic, rec.log_time, bytes(rec.data), ch.metadata.get("deterministic") == "true"))
    return Recording(p, meta[RUN_METADATA], meta.get(SUMMARY_METADATA, {}), records, False)


DataRecord = Header | Schema | Channel | Message | Metadata


@dataclass
class Scan:
    """An MCAP file read record by record, up to its last whole record."""

    path: Path
    size: int  # [bytes] of the file
    kept: int  # [bytes]: the prefix the records were read from; the rest is a cut record
    complete: bool  # the file ends with its footer and magic (an indexed reader opens it)
    records: list[DataRecord] = field(default_factory=list)  # in file order; a schema or channel once
    error: str = ""  # why the reading stopped before ``kept``, when it did (e.g. a chunk that fails its CRC)

    @property
    def discarded(self) -> int:
        """[bytes] of the cut tail that no whole record covers."""
        return self.size - self.kept


def scan(path: str | Path) -> Scan:
    """The records of an MCAP file, whole or cut mid-write, in file order.

    First the framing is walked (opcode, length) to find the longest prefix of
    whole records, so that a record cut by a kill is never parsed into a short
    payload; then mcap's stream reader reads that prefix, checking chunk CRCs.
    Raises :class:`RecordingError` for a missing or non-MCAP file.
    """
    p = Path(path)
    if not p.exists():
        raise RecordingError(f"{p}: no such recording (expected an .mcap file written by ardoise)")
    with open(p, "rb") as f:
        size = f.seek(0, 2)
        f.seek(0)
        magic = f.read(len(MCAP0_MAGIC))
        if magic != MCAP0_MAGIC:
            raise RecordingError(f"{p}: not an MCAP file (expected the MCAP magic {MCAP0_MAGIC.hex(' ')}, got {magic[:8].hex(' ') or 'an empty file'})")
        whole, complete = _whole_prefix(f, size)
        f.seek(0)
        prefix = _Prefix(f, whole)
        out = Scan(p, size, len(MCAP0_MAGIC), complete)
        ids: set[tuple[type, int]] = set()
        try:
            for rec in StreamReader(prefix, skip_magic=False, validate_crcs=True).records:
                if isinstance(rec, (Schema, Channel)):
                    if (type(rec), rec.id) in ids:
                        continue  # repeated in the summary section
                    ids.add((type(rec), rec.id))
                if isinstance(rec, (Header, Schema, Channel, Message, Metadata)):
                    out.records.append(rec)
                out.kept = prefix.pos
            out.kept = prefix.pos  # the footer and the closing magic
        except EndOfFile:
            if prefix.pos == whole:
                out.kept = whole  # the end of the whole records: the rest is the cut one
            else:
                out.error = f"a record runs past its length at byte {prefix.pos}"
        except Exception as exc:  # noqa: BLE001 - a damaged record: keep what came before it
            out.error = f"{type(exc).__name__}: {exc}"
        out.complete = complete and not out.error
    return out


def _whole_prefix(f: IO[bytes], size: int) -> tuple[int, bool]:
    """[bytes] of the file made of whole records after the magic, and whether they end with the footer and magic."""
    pos = len(MCAP0_MAGIC)
    while pos + 9 <= size:
        f.seek(pos)
        opcode, length = struct.unpack("<BQ", f.read(9))
        end = pos + 9 + length
        if end > size:
            break
        pos = end
        if opcode == Opcode.FOOTER:
            f.seek(pos)
            if f.read(len(MCAP0_MAGIC)) == MCAP0_MAGIC:
                return pos + len(MCAP0_MAGIC), True
            break
    return pos, False


class _Prefix:
    """The first ``limit`` bytes of a file, as a stream: reading past them gives nothing."""

    def __init__(self, f: IO[bytes], limit: int) -> None:
        self._f, self._limit, self.pos = f, limit, 0

    def read(self, n: int = -1) -> bytes:
        left = self._limit - self.pos
        data = self._f.read(left if n < 0 else min(n, left))
        self.pos += len(data)
        return data
