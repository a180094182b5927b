"""The sink's flush bound, and ``ardoise repair`` of a recording cut anywhere.

::

    McapSink (fake clock, flush_s) --file as the OS holds it--> cut at byte k --repair--> r.mcap --make_reader (indexed)--> a prefix of the messages

A recording of ``TICKS`` ticks, three messages each (a collision report, the
poses, the tick), the clock moving 0.125 s per tick.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.writer import Writer

from ardoise.bus import codec, keys
from ardoise.bus import messages as m
from ardoise.bus.mcapfile import McapSink, RecordingError, read
from ardoise.cli import main
from ardoise.errors import InvalidParameter
from ardoise.recordings.info import info
from ardoise.recordings.repair import repair

DT_NS = 10_000_000
TICKS = 40
STEP_S = 0.125  # [s] of the fake clock per tick (exact in binary)
RUN = {"run_id": "repair-1", "mode": "lockstep", "dt_ns": str(DT_NS)}

Msg = tuple[str, int, bytes]  # (topic, log time [ns], payload)


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def tick_messages(t: int) -> list[tuple[keys.Key, bytes]]:
    """One tick's messages in canonical order (by topic)."""
    return [
        (keys.COLLISION, codec.encode(m.Collision(tick=t, in_collision=False, penetration_m=0.0, clearance_m=0.5 - 0.01 * t, contacts=[]))),
        (keys.TICK, codec.encode(m.Tick(tick=t, sim_time_ns=t * DT_NS, due=[], versions={"world/poses": t}, stop=False))),
        (keys.POSES, codec.encode(m.Poses(tick=t, poses={"ball": m.Pose(position=(0.001 * t, 0.0, 0.0))}))),
    ]


def write_ticks(sink: McapSink, clock: Clock, ticks: range) -> list[Msg]:
    written: list[Msg] = []
    for t in ticks:
        for key, payload in tick_messages(t):
            sink.write(key, t * DT_NS, payload)
            written.append((key.topic, t * DT_NS, payload))
        clock.now += STEP_S
    return written


def indexed(path: Path) -> tuple[list[Msg], dict[str, dict[str, str]]]:
    """Messages and metadata through mcap's indexed reader (it needs the footer and the summary)."""
    with open(path, "rb") as f:
        reader = make_reader(f)
        msgs = [(ch.topic, msg.log_time, bytes(msg.data)) for _s, ch, msg in reader.iter_messages(log_time_order=False)]
        meta = {md.name: dict(md.metadata) for md in reader.iter_metadata()}
    return msgs, meta


def first_chunk_offset(path: Path) -> int:
    """The byte where the first chunk starts: before it the file holds the header and the run metadata only."""
    with open(path, "rb") as f:
        return make_reader(f).get_summary().chunk_indexes[0].chunk_start_offset


@pytest.fixture
def closed(tmp_path: Path) -> tuple[Path, list[Msg]]:
    """A recording closed normally, flushed every 0.5 s of the fake clock (chunks of 4 ticks)."""
    clock = Clock()
    sink = McapSink(tmp_path / "closed.mcap", RUN, flush_s=0.5, clock=clock)
    written = write_ticks(sink, clock, range(TICKS))
    sink.close({"complete": "true", "counts": "{}"})
    return sink.path, written


# --- the flush bound ---------------------------------------------------------------------------------------------


def test_open_file_holds_every_tick_written_flush_s_ago(tmp_path: Path) -> None:
    """Without close, the file as the OS has it holds every tick written at least flush_s before the last write."""
    clock = Clock()
    sink = McapSink(tmp_path / "open.mcap", RUN, flush_s=0.5, clock=clock)
    for t in range(TICKS):
        write_ticks(sink, clock, range(t, t + 1))
        on_disk = {codec.decode(keys.TICK, r.payload).tick for r in read(sink.path).topic(keys.TICK.topic)}
        written_long_ago = {k for k in range(t + 1) if (t - k) * STEP_S >= 0.5}
        assert written_long_ago <= on_disk, f"after tick {t}: missing {sorted(written_long_ago - on_disk)}"
    assert sink.flushes >= TICKS * STEP_S / 0.5 - 1


def test_chunks_end_between_ticks(tmp_path: Path) -> None:
    """A flush on write happens at the first message of a new sim time: a tick is in the file whole or not at all."""
    clock = Clock()
    sink = McapSink(tmp_path / "open.mcap", RUN, flush_s=0.25, clock=clock)
    write_ticks(sink, clock, range(TICKS))
    per_tick: dict[int, int] = {}
    for r in read(sink.path).records:
        per_tick[r.log_time_ns // DT_NS] = per_tick.get(r.log_time_ns // DT_NS, 0) + 1
    assert per_tick and set(per_tick.values()) == {len(tick_messages(0))}


def test_idle_flush_waits_for_flush_s_and_for_something_to_write(tmp_path: Path) -> None:
    """flush() writes only once flush_s has passed since the last flush and messages are waiting; force skips the wait."""
    clock = Clock()
    sink = McapSink(tmp_path / "idle.mcap", RUN, flush_s=0.5, clock=clock)
    assert read(sink.path).run == RUN  # header and run metadata are on the OS from the start
    sink.write(keys.POSES, 0, tick_messages(0)[2][1])
    assert not sink.flush() and not read(sink.path).records
    clock.now = 0.5
    assert sink.flush() and len(read(sink.path).records) == 1
    assert not sink.flush()  # nothing new
    sink.write(keys.POSES, DT_NS, tick_messages(1)[2][1])
    assert sink.flush(force=True) and len(read(sink.path).records) == 2
    sink.close({})
    assert not sink.flush(force=True)


def test_flush_without_the_public_writer_flush(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """With an mcap that has no public Writer.flush (older releases), the sink flushes through the same steps."""
    monkeypatch.delattr(Writer, "flush")
    clock = Clock()
    sink = McapSink(tmp_path / "old.mcap", RUN, flush_s=0.5, clock=clock)
    written = write_ticks(sink, clock, range(8))
    assert [(r.topic, r.log_time_ns, r.payload) for r in read(sink.path).records] == written[: len(read(sink.path).records)]
    assert sink.flush(force=True) and [(r.topic, r.log_time_ns, r.payload) for r in read(sink.path).records] == written


def test_flush_s_must_be_positive(tmp_path: Path) -> None:
    """A flush bound of zero or less is refused, naming what arrived."""
    with pytest.raises(InvalidParameter, match=r"^flush_s must be > 0 s, got 0.0$"):
        McapSink(tmp_path / "x.mcap", RUN, flush_s=0.0)


# --- repair --------------------------------------------------------------------------------------------------------


def test_every_cut_repairs_to_an_indexed_prefix(closed: tuple[Path, list[Msg]], tmp_path: Path) -> None:
    """Cut at any byte after the run metadata, the repaired file opens indexed and holds a prefix of the messages,
    every whole chunk of them, with the recovered summary."""
    path, written = closed
    data = path.read_bytes()
    first_chunk = first_chunk_offset(path)
    offsets = sorted({*range(first_chunk - 40, len(data), 71), *range(len(data) - 32, len(data))})
    cut, out = tmp_path / "cut.mcap", tmp_path / "fixed.mcap"
    lengths = []
    for k in offsets:
        cut.write_bytes(data[:k])
        try:
            report = repair(cut, out)
        except RecordingError as exc:
            assert k < first_chunk and "not an ardoise recording" in str(exc), (k, str(exc))
            continue
        msgs, meta = indexed(out)
        assert msgs == written[: len(msgs)], f"cut at {k}: not a prefix"
        assert meta["ardoise.run"] == RUN
        summary = meta["ardoise.summary"]
        ticks = [codec.decode(keys.TICK, p).tick for t, _, p in msgs if t == keys.TICK.topic]
        assert ticks == list(range(len(ticks)))
        assert summary["recovered"] == "true" and summary["messages"] == str(len(msgs)) == str(report.messages)
        assert summary["last_tick"] == str(ticks[-1] if ticks else -1) == str(report.last_tick)
        assert int(summary["discarded_bytes"]) == report.discarded_bytes == k - report.kept_bytes >= 0
        assert json.loads(summary["counts"]) == report.counts
        lengths.append(len(msgs))
    assert lengths == sorted(lengths)  # a later cut never recovers less
    assert lengths[-1] == len(written)  # cut in the summary or the closing magic: every message


def test_repaired_file_reads_complete_and_says_it_was_recovered(closed: tuple[Path, list[Msg]], tmp_path: Path) -> None:
    """``read`` opens the repaired file indexed; ``info`` says the cut file is cut and the repaired one recovered."""
    path, written = closed
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    assert info(read(cut)).lines()[2] == "complete   no: cut (not closed): run ardoise repair; read up to the cut"
    report = repair(cut)
    assert report.output == tmp_path / "cut.repaired.mcap" and cut.read_bytes() == data[: len(data) // 2]
    rec = read(report.output)
    assert rec.complete and rec.summary["recovered"] == "true"
    assert [(r.topic, r.log_time_ns, r.payload) for r in rec.records] == written[: report.messages]
    assert info(rec).lines()[2] == f"complete   no: recovered by ardoise repair from a cut file ({report.discarded_bytes} bytes of its tail discarded)"


def test_repair_refuses_a_missing_file(tmp_path: Path) -> None:
    with pytest.raises(RecordingError) as exc:
        repair(tmp_path / "none.mcap")
    assert str(exc.value) == f"{tmp_path / 'none.mcap'}: no such recording (expected an .mcap file written by ardoise)"


def test_repair_refuses_a_file_that_is_not_mcap(tmp_path: Path) -> None:
    """A text file and an empty file are named as not MCAP, with the magic expected and the bytes found."""
    text, empty = tmp_path / "notes.mcap", tmp_path / "empty.mcap"
    text.write_bytes(b"hello, world")
    empty.write_bytes(b"")
    with pytest.raises(RecordingError) as exc:
        repair(text)
    assert str(exc.value) == f"{text}: not an MCAP file (expected the MCAP magic 89 4d 43 41 50 30 0d 0a, got 68 65 6c 6c 6f 2c 20 77)"
    with pytest.raises(RecordingError, match=r"not an MCAP file \(expected the MCAP magic .*, got an empty file\)$"):
        repair(empty)
    assert not (tmp_path / "notes.repaired.mcap").exists()


def test_repair_refuses_a_complete_file_unless_forced(closed: tuple[Path, list[Msg]], tmp_path: Path) -> None:
    """A closed recording has nothing to repair; --force rewrites it with every message."""
    path, written = closed
    with pytest.raises(RecordingError) as exc:
        repair(path)
    assert str(exc.value) == (f"{path}: complete already (expected a file cut mid-write, got one closed with its footer and index): nothing to repair; --force rewrites it anyway")
    report = repair(path, tmp_path / "again.mcap", force=True)
    msgs, meta = indexed(report.output)
    assert msgs == written and report.was_complete and report.discarded_bytes == 0
    assert meta["ardoise.summary"]["complete"] == "true"  # the recorder's own summary is kept, marked recovered
    assert meta["ardoise.summary"]["recovered"] == "true"


def test_repair_never_overwrites_its_input(closed: tuple[Path, list[Msg]]) -> None:
    path, _ = closed
    with pytest.raises(RecordingError, match="expected an output path other than the input"):
        repair(path, path, force=True)


def test_repair_refuses_an_mcap_that_is_not_ardoise(tmp_path: Path) -> None:
    path = tmp_path / "foreign.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        w.add_metadata("other", {"a": "b"})
        f.flush()
        cut = path.read_bytes()
        w.finish()
    path.write_bytes(cut)
    with pytest.raises(RecordingError) as exc:
        repair(path)
    assert str(exc.value) == f"{path}: not an ardoise recording (expected ardoise.run metadata, got ['other'])"


def test_cli_repair_prints_what_was_recovered(closed: tuple[Path, list[Msg]], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`ardoise repair FILE -o OUT` prints ticks, messages and discarded bytes; a complete file exits 2 with the reason."""
    path, _ = closed
    data = path.read_bytes()
    cut, out = tmp_path / "cut.mcap", tmp_path / "out.mcap"
    cut.write_bytes(data[: len(data) - 300])
    assert main(["repair", str(cut), "-o", str(out)]) == 0
    lines = capsys.readouterr().out.splitlines()
    report = repair(cut, tmp_path / "check.mcap")
    assert lines[0] == f"repaired   {cut} -> {out}"
    assert lines[1] == f"ticks      {report.ticks} recovered, the last {report.last_tick}"
    assert lines[2] == f"messages   {report.messages} on 3 channels"
    assert lines[3].startswith(f"discarded  {report.discarded_bytes} bytes of the cut tail")
    assert main(["repair", str(path)]) == 2
    assert "complete already" in capsys.readouterr().err
