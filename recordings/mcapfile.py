"""MCAP files of ardoise runs: one channel per key, JSON messages, JSON Schema per type.

Layout of a recording:

* one schema per message type (``Poses/1``), encoding ``jsonschema``;
* one channel per key (topic ``world/poses``), message encoding ``json``,
  channel metadata ``deterministic`` ("true" for what replay compares);
* log time and publish time = sim time of the message's tick [ns];
* metadata ``ardoise.run`` (run id, mode, rates, the launch file, package
  versions, seed) at the start and ``ardoise.summary`` (counts, drops,
  rejections, outcome) at the end.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import IO

from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from mcap.records import Channel, Message, Metadata, Schema
from mcap.writer import CompressionType, Writer

from ardoise.bus import codec
from ardoise.bus.keys import Key
from ardoise.errors import ArdoiseError

RUN_METADATA = "ardoise.run"
SUMMARY_METADATA = "ardoise.summary"
PROFILE = "ardoise"


class RecordingError(ArdoiseError):
    """A recording is missing, unreadable, or not an ardoise recording."""


class McapSink:
    """Writes messages of registry keys into an MCAP file."""

    def __init__(self, path: str | Path, run_metadata: dict[str, str], chunk_size: int = 256 * 1024) -> None:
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
        cid = self._channel(key)
        n = self.counts.get(key.name, 0)
        self._writer.add_message(cid, log_time=time_ns, data=payload, publish_time=time_ns, sequence=n)
        self.counts[key.name] = n + 1

    def close(self, summary: dict[str, str]) -> None:
        if self._closed:
            return
        self._closed = True
        self._writer.add_metadata(SUMMARY_METADATA, summary)
        self._writer.finish()
        self._file.close()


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
    channels: dict[int, Channel] = {}
    records: list[Record] = []
    meta: dict[str, dict[str, str]] = {}
    with open(p, "rb") as f:
        try:
            for rec in StreamReader(f, skip_magic=False).records:
                if isinstance(rec, Channel):
                    channels[rec.id] = rec
                elif isinstance(rec, Message):
                    ch = channels[rec.channel_id]
                    records.append(Record(ch.topic, rec.log_time, bytes(rec.data), ch.metadata.get("deterministic") == "true"))
                elif isinstance(rec, Metadata):
                    meta[rec.name] = dict(rec.metadata)
                elif isinstance(rec, Schema):
                    pass
        except Exception:
            pass  # cut mid-record: keep what was read
    if RUN_METADATA not in meta:
        raise RecordingError(f"{p}: not a readable ardoise recording (no {RUN_METADATA} metadata)")
    return Recording(p, meta[RUN_METADATA], meta.get(SUMMARY_METADATA, {}), records, False)
