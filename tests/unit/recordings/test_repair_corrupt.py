"""A chunk damaged in the middle of a recording: named as corrupt, and ``ardoise repair`` keeps every intact chunk around it.

::

    McapSink (fake clock) ─▶ closed.mcap: header │ run │ chunk 0 │ … │ chunk k ✗ │ … │ chunk n │ summary │ footer
                                                    overwrite bytes of chunk k ─▶ info: "corrupt", chunk k's offset
                                                                               ─▶ repair: chunks 0..n but k, its ticks named lost

What the chunks hold is read independently of ardoise: mcap's ``StreamReader``
(``emit_chunks``) on the intact file, each chunk broken up by ``breakup_chunk``.
"""

from __future__ import annotations

import json
import struct
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.records import Channel, Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk

from ardoise.bus import codec, keys
from ardoise.bus.mcapfile import McapSink, read
from ardoise.cli import main
from ardoise.recordings.info import info
from ardoise.recordings.repair import repair
from tests.unit.recordings.test_repair import RUN, Clock, Msg, indexed, write_ticks

TICKS = 40
# Chunk record layout after its opcode and length: start time, end time, uncompressed size (u64 each), CRC (u32), compression (u32 + "zstd"), data length (u64)
CRC_AT, DATA_AT = 9 + 24, 9 + 24 + 4 + 8 + 8


@dataclass(frozen=True)
class Chunked:
    path: Path
    data: bytes = field(repr=False)
    offsets: list[int] = field(repr=False)  # [bytes] where each chunk record starts
    ends: list[int] = field(repr=False)  # [bytes] where each chunk record ends
    messages: list[list[Msg]] = field(repr=False)  # each chunk's messages, in file order

    def __repr__(self) -> str:
        return f"Chunked({self.path}, {len(self.offsets)} chunks)"

    def ticks(self, k: int) -> list[int]:
        return [codec.decode(keys.TICK, p).tick for t, _, p in self.messages[k] if t == keys.TICK.topic]

    def without(self, k: int) -> list[Msg]:
        return [msg for j, msgs in enumerate(self.messages) if j != k for msg in msgs]


def chunks_of(path: Path) -> Chunked:
    """Each chunk's offset and messages, read with mcap alone."""
    data = path.read_bytes()
    offsets, ends, raw, topics = [], [], [], {}
    pos = 8
    while pos + 9 <= len(data):
        opcode, length = struct.unpack_from("<BQ", data, pos)
        if opcode == 0x06:
            offsets.append(pos)
            ends.append(pos + 9 + length)
        pos += 9 + length
    for rec in StreamReader(str(path), emit_chunks=True).records:
        if isinstance(rec, Chunk):
            inner = breakup_chunk(rec, validate_crc=True)
            topics.update({c.id: c.topic for c in inner if isinstance(c, Channel)})
            raw.append([m for m in inner if isinstance(m, Message)])
        elif isinstance(rec, Channel):
            topics[rec.id] = rec.topic
    messages = [[(topics[m.channel_id], m.log_time, bytes(m.data)) for m in ms] for ms in raw]
    assert len(offsets) == len(messages) >= 6
    return Chunked(path, data, offsets, ends, messages)


def record(path: Path) -> list[Msg]:
    clock = Clock()
    sink = McapSink(path, RUN, flush_s=0.5, clock=clock)  # a chunk each 4 ticks of the fake clock
    written = write_ticks(sink, clock, range(TICKS))
    sink.close({"complete": "true", "stop_tick": str(TICKS - 1), "counts": "{}"})
    return written


@pytest.fixture(scope="module")
def chunked(tmp_path_factory: pytest.TempPathFactory) -> Chunked:
    path = tmp_path_factory.mktemp("corrupt") / "closed.mcap"
    written = record(path)
    c = chunks_of(path)
    assert [m for ms in c.messages for m in ms] == written
    return c


def corrupt(c: Chunked, k: int, how: str, at: int = 0) -> bytes:
    """The file with chunk ``k`` damaged: its CRC, a byte of its compressed data, its length or its opcode overwritten."""
    b, off = bytearray(c.data), c.offsets[k]
    if how == "crc":
        b[off + CRC_AT : off + CRC_AT + 4] = (struct.unpack_from("<I", b, off + CRC_AT)[0] ^ 0xA5A5A5A5).to_bytes(4, "little")
    elif how == "data":
        i = off + DATA_AT + at % (c.ends[k] - off - DATA_AT)
        b[i] ^= 0xFF
    elif how == "length":
        b[off + 1 : off + 9] = struct.pack("<Q", [1 << 40, 100, c.ends[k] - off + 7][at % 3])  # past the file, short, long
    elif how == "opcode":
        b[off] = [0x00, 0x07, 0x0C, 0x42][at % 4]
    return bytes(b)


def test_info_names_a_corrupt_middle_chunk(chunked: Chunked, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A chunk whose CRC fails, with intact chunks after it: corrupt (not cut), named by its offset, the CRCs expected and computed."""
    k = len(chunked.offsets) // 2
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(corrupt(chunked, k, "crc"))
    crc = struct.unpack_from("<I", chunked.data, chunked.offsets[k] + CRC_AT)[0]
    rec = read(bad)
    assert not rec.complete and not rec.cut and [d.start for d in rec.damage] == [chunked.offsets[k]]
    assert [(r.topic, r.log_time_ns, r.payload) for r in rec.records] == chunked.without(k)
    damage = rec.damage[0]
    assert damage.end == chunked.offsets[k + 1]  # the chunk and its message indexes, up to the next chunk
    lines = info(rec).lines()
    assert lines[2] == "complete   no: corrupt: 1 damaged record(s) skipped; run ardoise repair to keep the intact chunks"
    assert lines[3] == (
        f"damaged    chunk at byte {chunked.offsets[k]}: expected its data to match its CRC {crc ^ 0xA5A5A5A5:#010x}, computed {crc:#010x} "
        f"({damage.end - damage.start} bytes dropped, up to byte {damage.end})"
    )
    assert main(["info", str(bad)]) == 0
    assert capsys.readouterr().out.splitlines()[2:4] == lines[2:4]


def test_repair_keeps_the_chunks_before_and_after_a_corrupt_one(chunked: Chunked, tmp_path: Path) -> None:
    """Bytes of a middle chunk's compressed data overwritten: repair keeps every message of the other chunks, and its summary
    says it was recovered, which byte range was discarded, why, and the ticks lost."""
    k = len(chunked.offsets) // 2
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(corrupt(chunked, k, "data", at=37))
    report = repair(bad, tmp_path / "fixed.mcap")
    msgs, meta = indexed(report.output)
    assert msgs == chunked.without(k)
    summary = meta["ardoise.summary"]
    ticks = chunked.ticks(k)
    (dropped,) = json.loads(summary["discarded_chunks"])
    assert (dropped["record"], dropped["start"], dropped["end"]) == ("chunk", chunked.offsets[k], chunked.offsets[k + 1])
    assert dropped["reason"].startswith("expected ") and dropped["ticks_lost"] == [ticks[0], ticks[-1]]
    assert json.loads(summary["ticks_lost"]) == [[ticks[0], ticks[-1]]]
    assert summary["recovered"] == "true" and summary["complete"] == "false" and summary["discarded_tail_bytes"] == "0"
    assert int(summary["discarded_bytes"]) == dropped["bytes"] == chunked.offsets[k + 1] - chunked.offsets[k] == report.discarded_bytes
    assert summary["messages"] == str(len(msgs)) and summary["last_tick"] == str(TICKS - 1)
    assert report.lines()[4] == f"dropped    {report.dropped[0].damage.describe()}: ticks {ticks[0]}..{ticks[-1]} lost"
    assert info(read(report.output)).lines()[2] == (
        f"complete   no: recovered by ardoise repair from a corrupt file (1 damaged record(s) dropped: chunk at bytes "
        f"{chunked.offsets[k]}..{chunked.offsets[k + 1]}; ticks lost: {ticks[0]}..{ticks[-1]}; {report.discarded_bytes} bytes discarded, 0 of them the cut tail)"
    )


def test_repair_of_a_cut_file_with_a_corrupt_chunk(chunked: Chunked, tmp_path: Path) -> None:
    """Cut inside the last chunk and damaged in the middle: both are said; the intact chunks between them are kept."""
    k, last = 2, len(chunked.offsets) - 1
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(corrupt(chunked, k, "crc")[: chunked.offsets[last] + 50])
    rec = read(bad)
    assert rec.cut and [d.start for d in rec.damage] == [chunked.offsets[k]]
    assert info(rec).lines()[2] == "complete   no: corrupt: 1 damaged record(s) skipped, and cut (not closed); run ardoise repair to keep the intact chunks"
    report = repair(bad, tmp_path / "fixed.mcap")
    msgs, meta = indexed(report.output)
    assert msgs == [m for j, ms in enumerate(chunked.messages[:last]) if j != k for m in ms]
    assert meta["ardoise.summary"]["discarded_tail_bytes"] == "50"


def test_repair_drops_a_corrupt_first_chunk_and_keeps_the_channels_from_the_summary(chunked: Chunked, tmp_path: Path) -> None:
    """The first chunk defines the channels; damaged, the summary section's copies name the later chunks' messages."""
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(corrupt(chunked, 0, "crc"))
    report = repair(bad, tmp_path / "fixed.mcap")
    assert indexed(report.output)[0] == chunked.without(0) and report.orphaned == 0
    assert report.dropped[0].first_tick == 0 and report.dropped[0].last_tick == chunked.ticks(0)[-1]


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(k=st.integers(0, 100), how=st.sampled_from(["crc", "data", "length", "opcode"]), at=st.integers(0, 1 << 20))
def test_any_corrupt_chunk_costs_only_its_own_messages(chunked: Chunked, tmp_path: Path, k: int, how: str, at: int) -> None:
    """Whichever chunk is damaged, and however (CRC, data, length, opcode): it alone is named and dropped, at its offset."""
    k %= len(chunked.offsets)
    bad, out = tmp_path / "bad.mcap", tmp_path / "fixed.mcap"
    bad.write_bytes(corrupt(chunked, k, how, at))
    rec = read(bad)
    assert [d.start for d in rec.damage] == [chunked.offsets[k]] and not rec.cut, (how, rec.damage)
    assert [(r.topic, r.log_time_ns, r.payload) for r in rec.records] == chunked.without(k)
    assert info(rec).lines()[2].startswith("complete   no: corrupt: 1 damaged record(s) skipped;")
    assert f" at byte {chunked.offsets[k]}: expected " in info(rec).lines()[3]
    report = repair(bad, out)
    msgs, meta = indexed(out)
    assert msgs == chunked.without(k)
    ticks = chunked.ticks(k)
    assert json.loads(meta["ardoise.summary"]["ticks_lost"]) == [[ticks[0], ticks[-1]]]
    assert report.discarded_bytes == report.dropped[0].damage.size >= chunked.ends[k] - chunked.offsets[k]
