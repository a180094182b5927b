"""The recorder process: every message of a run into one MCAP file.

Messages are buffered per tick and written tick by tick in a canonical order
(tick, topic, payload), so that two runs that published the same messages give
the same sequence in their files whatever the arrival order. A tick is written
once the next tick has started and every contribution it was due has arrived
(or, failing that, once it is ``horizon`` ticks old). After each written tick
the recorder acknowledges it; in lockstep the master never runs more than a
window ahead of that acknowledgement, so nothing is ever dropped. In realtime,
messages the writer cannot keep up with are dropped from a bounded queue,
counted per channel and the counts recorded.
"""

from __future__ import annotations

import json
import logging
import queue
import threading
from collections import defaultdict

from ardoise.bus import codec, keys
from ardoise.bus import messages as m
from ardoise.bus.blackboard import Bus
from ardoise.errors import DecodeError
from ardoise.recordings.mcapfile import McapSink

log = logging.getLogger(__name__)

ACK_EVERY = 8


class Recorder:
    def __init__(
        self,
        bus: Bus,
        sink: McapSink,
        dt_ns: int,
        lockstep: bool = True,
        horizon: int = 256,
        queue_size: int = 200_000,
    ) -> None:
        self.bus, self.sink, self.dt_ns, self.lockstep, self.horizon = bus, sink, dt_ns, lockstep, horizon
        self._queue: queue.Queue = queue.Queue(maxsize=queue_size)
        self._pending: dict[int, list[tuple[str, bytes]]] = defaultdict(list)
        self._due: dict[int, set[str]] = {}
        self._arrived: dict[int, set[str]] = defaultdict(set)
        self._written_up_to = -1
        self._newest = -1
        self._stop_tick: int | None = None
        self._outcome: m.Outcome | None = None
        self.drops: dict[str, int] = defaultdict(int)
        self.rejected = 0
        self.stalls = 0
        self.done = threading.Event()
        self._thread = threading.Thread(target=self._work, name="recorder-writer", daemon=True)

    def start(self) -> None:
        self._thread.start()
        self.bus.subscribe_all(self._on_sample)
        self.bus.declare_alive()

    # -- zenoh thread: enqueue only --------------------------------------------------------------
    def _on_sample(self, name: str, payload: bytes, writer: str) -> None:
        if name.startswith(keys.RECORDER_ACK.name) or name.startswith(keys.REJECTED.pattern.format("recorder")):
            return
        if self.lockstep:
            self._queue.put((name, payload, writer))
        else:
            try:
                self._queue.put_nowait((name, payload, writer))
            except queue.Full:
                self.drops[name] += 1

    # -- writer thread ----------------------------------------------------------------------------
    def _work(self) -> None:
        while True:
            item = self._queue.get()
            if item is None:
                break
            self._handle(*item)
        self._flush_all()

    def _handle(self, name: str, payload: bytes, writer: str) -> None:
        try:
            key = keys.lookup(name)
        except KeyError as exc:
            self._record_rejection(name, writer, "a registered ardoise key", str(exc))
            return
        try:
            msg = codec.decode(key, payload, writer)
        except DecodeError as exc:
            self._record_rejection(name, writer, exc.expected, exc.got)
            return
        tick = msg.tick if msg.tick >= 0 else max(self._newest, 0)
        if isinstance(msg, m.Rejection):
            self.rejected += 1
        elif isinstance(msg, m.Stall):
            self.stalls += 1
        elif isinstance(msg, m.Outcome):
            self._outcome = msg
        if tick <= self._written_up_to:
            self.sink.write(key, tick * self.dt_ns, payload)  # late: written at once, with its sim time
        else:
            self._pending[tick].append((name, payload))
        if isinstance(msg, m.Tick):
            self._due[msg.tick] = set(msg.due)
            self._newest = max(self._newest, msg.tick)
            if msg.stop:
                self._stop_tick = msg.tick
        elif isinstance(msg, m.Contribution):
            self._arrived[msg.tick].add(msg.agent)
        self._write_ready()
        if self._stop_tick is not None and self._outcome is not None:
            self._flush_all()
            self.done.set()

    def _record_rejection(self, name: str, writer: str, expected: str, got: str) -> None:
        self.rejected += 1
        rej = m.Rejection(tick=max(self._newest, 0), by="recorder", key=name, writer=writer, expected=expected, got=got[:500], count=self.rejected)
        key = keys.REJECTED("recorder")
        self._pending[rej.tick].append((key.name, codec.encode(rej)))

    def _complete(self, t: int) -> bool:
        if t not in self._due:
            return self._newest > t
        return self._newest > t and self._due[t] <= self._arrived[t]

    def _write_ready(self) -> None:
        t = self._written_up_to + 1
        acked = False
        while t <= self._newest and (self._complete(t) or self._newest - t >= self.horizon):
            self._write_tick(t)
            t += 1
            if t % ACK_EVERY == 0:
                acked = True
        if acked:
            self._ack()

    def _write_tick(self, t: int) -> None:
        for name, payload in sorted(self._pending.pop(t, [])):
            self.sink.write(keys.lookup(name), t * self.dt_ns, payload)
        self._due.pop(t, None)
        self._arrived.pop(t, None)
        self._written_up_to = t

    def _ack(self) -> None:
        try:
            self.bus.put(keys.RECORDER_ACK, m.RecorderAck(tick=self._written_up_to), express=True)
        except Exception:
            log.debug("ack not sent", exc_info=True)

    def _flush_all(self) -> None:
        for t in sorted(self._pending):
            if t > self._written_up_to:
                self._write_tick(t)
            else:
                for name, payload in sorted(self._pending.pop(t)):
                    self.sink.write(keys.lookup(name), t * self.dt_ns, payload)
        self._ack()

    # -- end ------------------------------------------------------------------------------------------
    def close(self) -> dict[str, str]:
        """Drain the queue, write everything, close the file; returns the summary."""
        self._queue.put(None)
        self._thread.join(timeout=30)
        summary = {
            "counts": json.dumps(dict(sorted(self.sink.counts.items()))),
            "drops": json.dumps(dict(sorted(self.drops.items()))),
            "dropped_total": str(sum(self.drops.values())),
            "rejected": str(self.rejected),
            "stalls": str(self.stalls),
            "stop_tick": str(self._stop_tick if self._stop_tick is not None else self._newest),
            "complete": "true" if self._stop_tick is not None else "false",
        }
        if self._outcome is not None:
            summary["outcome"] = codec.encode(self._outcome).decode()
        if self.drops:
            drops = m.Drops(tick=max(self._newest, 0), by_key=dict(self.drops))
            self.sink.write(keys.DROPS, drops.tick * self.dt_ns, codec.encode(drops))
        self.sink.close(summary)
        return summary
