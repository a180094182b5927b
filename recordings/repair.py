"""``ardoise repair``: a recording cut mid-write (a killed recorder) rewritten complete and indexed.

::

    cut.mcap ──scan (whole records only)──▶ schemas, channels, metadata, messages ──Writer──▶ cut.repaired.mcap
                                                                                  + ardoise.summary {recovered: "true", ...}

The messages keep their file order, channels, times and sequence numbers; the
bytes of the record the kill cut are discarded and counted.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

from mcap.records import Channel, Header, Message, Metadata, Schema
from mcap.writer import CompressionType, Writer

from ardoise.bus import codec, keys
from ardoise.recordings.mcapfile import PROFILE, RUN_METADATA, SUMMARY_METADATA, RecordingError, Scan, scan


@dataclass(frozen=True)
class RepairReport:
    """What :func:`repair` recovered from ``source`` into ``output``."""

    source: Path
    output: Path
    messages: int
    counts: dict[str, int]  # messages per topic
    ticks: int  # tick messages recovered
    last_tick: int  # the last tick recovered, -1 when none
    kept_bytes: int  # [bytes] of the source read as whole records
    discarded_bytes: int  # [bytes] of the cut tail
    was_complete: bool  # the source was closed already (repaired with force)
    error: str  # why reading stopped before the cut, when a whole record was damaged

    def lines(self) -> list[str]:
        out = [
            f"repaired   {self.source} -> {self.output}",
            f"ticks      {self.ticks} recovered" + (f", the last {self.last_tick}" if self.last_tick >= 0 else ""),
            f"messages   {self.messages} on {len(self.counts)} channels",
            f"discarded  {self.discarded_bytes} bytes of the cut tail (kept {self.kept_bytes} of {self.kept_bytes + self.discarded_bytes})",
        ]
        if self.was_complete:
            out.append("note       the source was complete already (--force)")
        if self.error:
            out.append(f"stopped    at a damaged record: {self.error}")
        return out


def default_output(src: Path) -> Path:
    """``FILE.repaired.mcap`` beside ``FILE.mcap``."""
    return src.with_name(f"{src.stem if src.suffix == '.mcap' else src.name}.repaired.mcap")


def repair(src: str | Path, dst: str | Path | None = None, force: bool = False) -> RepairReport:
    """Rewrite the cut recording ``src`` into ``dst`` (default :func:`default_output`): complete and indexed.

    Raises :class:`RecordingError` for a missing file, a file that is not MCAP,
    an MCAP file that is not an ardoise recording, a file that is complete
    already (unless ``force``), and a ``dst`` that is ``src``.
    """
    src = Path(src)
    out = Path(dst) if dst is not None else default_output(src)
    found = scan(src)  # raises for a missing or non-MCAP file
    if out.resolve() == src.resolve():
        raise RecordingError(f"{src}: the repaired file must go elsewhere (expected an output path other than the input, got {out})")
    if found.complete and not force:
        raise RecordingError(
            f"{src}: complete already (expected a file cut mid-write, got one closed with its footer and index): nothing to repair; --force rewrites it anyway"
        )
    meta = [r for r in found.records if isinstance(r, Metadata)]
    if not any(r.name == RUN_METADATA for r in meta):
        raise RecordingError(f"{src}: not an ardoise recording (expected {RUN_METADATA} metadata, got {[r.name for r in meta] or 'none'})")

    part = out.with_name(out.name + ".part")
    try:
        counts, ticks, last_tick = _rewrite(found, part)
        os.replace(part, out)
    except OSError as exc:
        part.unlink(missing_ok=True)
        raise RecordingError(f"{out}: cannot write the repaired file ({exc.strerror or exc})") from None
    except BaseException:
        part.unlink(missing_ok=True)
        raise
    return RepairReport(src, out, sum(counts.values()), counts, ticks, last_tick, found.kept, found.discarded, found.complete, found.error)


def _rewrite(found: Scan, part: Path) -> tuple[dict[str, int], int, int]:
    """Write the records of ``found`` into ``part``, with the recovered summary; (counts per topic, ticks, last tick)."""
    header = next((r for r in found.records if isinstance(r, Header)), None)
    counts: dict[str, int] = {}
    ticks, last_tick = 0, -1
    summary: dict[str, str] = {"complete": "false"}
    with open(part, "wb") as f:
        w = Writer(f, chunk_size=1024 * 1024, compression=CompressionType.ZSTD)
        w.start(profile=header.profile if header else PROFILE, library=header.library if header else "ardoise")
        schema_ids: dict[int, int] = {0: 0}
        channels: dict[int, tuple[int, Channel]] = {}
        for r in found.records:
            if isinstance(r, Schema):
                schema_ids[r.id] = w.register_schema(r.name, r.encoding, r.data)
            elif isinstance(r, Channel):
                channels[r.id] = (w.register_channel(r.topic, r.message_encoding, schema_ids[r.schema_id], dict(r.metadata)), r)
            elif isinstance(r, Message):
                cid, ch = channels[r.channel_id]
                w.add_message(cid, log_time=r.log_time, data=r.data, publish_time=r.publish_time, sequence=r.sequence)
                counts[ch.topic] = counts.get(ch.topic, 0) + 1
                if ch.topic == keys.TICK.topic:
                    ticks += 1
                    last_tick = max(last_tick, codec.decode(keys.TICK, bytes(r.data), "recording").tick)
            elif isinstance(r, Metadata):
                if r.name == SUMMARY_METADATA:
                    summary.update(r.metadata)  # cut after the recorder's own summary: keep its findings
                else:
                    w.add_metadata(r.name, dict(r.metadata))
        summary.update(
            recovered="true",
            recovered_from=str(found.path),
            counts=json.dumps(dict(sorted(counts.items()))),
            messages=str(sum(counts.values())),
            ticks=str(ticks),
            last_tick=str(last_tick),
            discarded_bytes=str(found.discarded),
        )
        summary.setdefault("stop_tick", str(last_tick))
        w.add_metadata(SUMMARY_METADATA, summary)
        w.finish()
    return counts, ticks, last_tick
