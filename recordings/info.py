"""``ardoise info``: what a recording holds, and whether it is complete, cut, damaged or repaired."""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import dataclass

from ardoise.bus import codec, keys
from ardoise.bus.mcapfile import Recording


@dataclass(frozen=True)
class Info:
    run_id: str
    mode: str
    channels: dict[str, int]
    first_tick: int
    last_tick: int
    duration_s: float
    drops: dict[str, int]
    rejected: int
    stalls: int
    outcome: dict | None
    complete: bool
    cut: bool = False  # the file was never closed (a killed recorder): read up to the cut
    recovered: str = ""  # what ``ardoise repair`` discarded, when the file is a repaired one
    corrupt: tuple[str, ...] = ()  # the damaged records skipped (chunks failing their CRC), each named by its offset

    def lines(self) -> list[str]:
        if self.complete:
            state = "yes"
        elif self.corrupt:
            state = f"no: corrupt: {len(self.corrupt)} damaged record(s) skipped" + (", and cut (not closed)" if self.cut else "") + "; run ardoise repair to keep the intact chunks"
        elif self.cut:
            state = "no: cut (not closed): run ardoise repair; read up to the cut"
        elif self.recovered:
            state = f"no: recovered by ardoise repair {self.recovered}"
        else:
            state = "no (closed before the run's stop tick)"
        out = [
            f"run        {self.run_id} ({self.mode})",
            f"ticks      {self.first_tick}..{self.last_tick}  sim duration {self.duration_s:.3f} s",
            f"complete   {state}",
            *(f"damaged    {d}" for d in self.corrupt),
            f"drops      {sum(self.drops.values())}" + (f" {self.drops}" if self.drops else ""),
            f"errors     {self.rejected} rejected messages, {self.stalls} barrier stalls",
        ]
        if self.outcome:
            o = self.outcome
            out.append(f"outcome    reached={o['reached']} ticks={o['ticks']} min_clearance={o['min_clearance_m']:.4f} m max_penetration={o['max_penetration_m']:.4f} m")
        out.append("channels")
        width = max((len(c) for c in self.channels), default=0)
        for topic, n in sorted(self.channels.items()):
            out.append(f"  {topic:<{width}}  {n}")
        return out


def info(rec: Recording) -> Info:
    counts = Counter(r.topic for r in rec.records)
    ticks = [codec.decode(keys.TICK, r.payload, "recording").tick for r in rec.records if r.topic == keys.TICK.name]
    dt_ns = int(rec.run.get("dt_ns", "0") or 0)
    drops = json.loads(rec.summary.get("drops", "{}"))
    outcome = None
    for r in rec.records:
        if r.topic == keys.OUTCOME.name:
            outcome = json.loads(r.payload)
    return Info(
        run_id=rec.run.get("run_id", "?"),
        mode=rec.run.get("mode", "?"),
        channels=dict(counts),
        first_tick=min(ticks, default=0),
        last_tick=max(ticks, default=0),
        duration_s=max(ticks, default=0) * dt_ns / 1e9,
        drops=drops,
        rejected=sum(n for t, n in counts.items() if keys.REJECTED.owner(t) is not None),
        stalls=counts.get(keys.STALL.name, 0),
        outcome=outcome,
        complete=rec.complete and rec.summary.get("complete") == "true",
        cut=rec.cut,
        recovered=_recovered(rec.summary) if rec.summary.get("recovered") == "true" else "",
        corrupt=tuple(d.describe() for d in rec.damage) + ((rec.error,) if rec.error else ()),
    )


def _recovered(summary: dict[str, str]) -> str:
    """What ``ardoise repair`` left out, from the summary it wrote."""
    dropped = json.loads(summary.get("discarded_chunks", "[]"))
    if not dropped:
        return f"from a cut file ({summary.get('discarded_bytes', '?')} bytes of its tail discarded)"
    ranges = ", ".join(f"{d['record']} at bytes {d['start']}..{d['end']}" for d in dropped)
    lost = json.loads(summary.get("ticks_lost", "[]"))
    ticks = ", ".join(f"{a}..{'' if b is None else b}" for a, b in lost) or "none"
    return (
        f"from a corrupt file ({len(dropped)} damaged record(s) dropped: {ranges}; ticks lost: {ticks}; "
        f"{summary.get('discarded_bytes', '?')} bytes discarded, {summary.get('discarded_tail_bytes', '0')} of them the cut tail)"
    )
