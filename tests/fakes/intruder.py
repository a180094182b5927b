"""A foreign zenoh client on a run's bus: it listens to everything and sends what it should not.

    run's processes ──every message──▶ intruder ──copies, forgeries, garbage, floods──▶ run's processes

It holds no run key, so it cannot seal a message (``bus/seal.py``); what it can do is what
any client on an unsecured bus can: claim any writer's name, re-publish real messages with
their real seals, and send out-of-window ticks, journals, sequence numbers and contributions.
"""

from __future__ import annotations

import threading
from collections import defaultdict, deque

import msgspec
import zenoh

from ardoise.bus import codec, keys
from ardoise.bus import messages as m
from ardoise.bus.session import BusConfig, zenoh_config

GARBAGE = (b"\x00garbage", b'{"schema":"Tick/9","tick":1}', b"[1,2,3]", b'{"schema":"Poses/1","tick":5,"poses":{"b":{"position":[1e999,0,0]}}}')


class Intruder:
    """Connects to ``endpoint`` and records every message of run ``run_id`` (the last few per key)."""

    def __init__(self, endpoint: str, run_id: str) -> None:
        self.head = f"{keys.PREFIX}/{run_id}/"
        self.session = zenoh.open(zenoh_config(BusConfig(connect=[endpoint])))
        self._lock = threading.Lock()
        self._seen = threading.Condition(self._lock)
        self.captured: dict[str, deque[tuple[bytes, bytes | None]]] = defaultdict(lambda: deque(maxlen=4))
        self.last_tick = -1
        self.last_journal_seq = -1
        self.sent = 0
        self._sub = self.session.declare_subscriber(self.head + "**", self._on_sample, allowed_origin=zenoh.Locality.REMOTE)

    def close(self) -> None:
        self._sub.undeclare()
        self.session.close()

    def _on_sample(self, sample: zenoh.Sample) -> None:
        if sample.kind != zenoh.SampleKind.PUT:
            return
        name = str(sample.key_expr)[len(self.head) :]
        payload = sample.payload.to_bytes()
        att = sample.attachment.to_bytes() if sample.attachment is not None else None
        with self._seen:
            self.captured[name].append((payload, att))
            if name == keys.TICK.name:
                self.last_tick = max(self.last_tick, codec.decode(keys.TICK, payload).tick)
            elif name == keys.JOURNAL.name:
                self.last_journal_seq = max(self.last_journal_seq, codec.decode(keys.JOURNAL, payload).seq)
            self._seen.notify_all()

    def wait_tick(self, t: int, deadline_s: float) -> bool:
        with self._seen:
            return self._seen.wait_for(lambda: self.last_tick >= t, deadline_s)

    def put(self, name: str, payload: bytes, writer: bytes | None) -> None:
        self.session.put(self.head + name, payload, attachment=writer)
        self.sent += 1

    # -- what it sends ----------------------------------------------------------------------------
    def copies(self) -> int:
        """Re-publish every message captured so far, seal and all (a replay attack)."""
        with self._lock:
            items = [(name, p, a) for name, q in self.captured.items() for p, a in q]
        for name, payload, att in items:
            self.put(name, payload, att)
        return len(items)

    def garbage(self, names: list[str], writers: list[str]) -> None:
        """Malformed payloads on every key, claimed by every writer."""
        for name in names:
            for w in writers:
                for junk in GARBAGE:
                    self.put(name, junk, w.encode())

    def forgeries(self, agents: list[str], devices: list[str]) -> None:
        """Schema-valid messages claiming a writer they are not from, inside and outside the windows."""
        t = self.last_tick
        sim, rec = b"sim", b"recorder"
        tick = m.Tick(tick=t + 1, sim_time_ns=0, due=[], versions={}, stop=True)
        for forged in (tick, msgspec.structs.replace(tick, tick=10**9), msgspec.structs.replace(tick, tick=t, stop=True)):
            self.put(keys.TICK.name, codec.encode(forged), sim)
        for seq in range(self.last_journal_seq + 1, self.last_journal_seq + 301):  # empty journals, ahead of the real ones
            self.put(keys.JOURNAL.name, codec.encode(m.Journal(tick=t, entries=[], seq=seq)), sim)
        self.put(keys.JOURNAL.name, codec.encode(m.Journal(tick=t, entries=[], seq=10**12)), sim)
        self.put(keys.RECORDER_ACK.name, codec.encode(m.RecorderAck(tick=10**9)), rec)
        self.put(keys.RECORDER_ACK.name, codec.encode(m.RecorderAck(tick=t + 5)), rec)
        self.put(keys.OUTCOME.name, codec.encode(m.Outcome(tick=t, reached=True, ticks=t, path_length_m=0.0, min_clearance_m=1.0, max_penetration_m=0.0, final_distance_m=0.0)), sim)
        self.put(keys.CONTROL.name, codec.encode(m.ControlState(tick=t + 1, delta_pos=0.5, delta_or=0.5, agents={a: m.AgentControl(rate=7, paused=True) for a in agents})), sim)
        self.put(keys.POSES.name, codec.encode(m.Poses(tick=t + 1, poses={"body": m.Pose((9.0, 9.0, 9.0))})), sim)
        for a in agents:
            for at in (t + 1, t + 2, 10**9, -5):
                self.put(keys.CONTRIBUTION(a).name, codec.encode(m.Contribution(tick=at, agent=a)), a.encode())
        for d in devices:
            sample = m.DeviceSample(tick=t, device=d, seq=2**62, device_time_ns=0, received_ns=0, translation=(1.0, 0.0, 0.0), rotation=(0.0, 0.0, 0.0))
            self.put(keys.DEVICE(d).name, codec.encode(sample), d.encode())
            self.put(keys.DEVICE(d).name, codec.encode(msgspec.structs.replace(sample, seq=1, tick=10**9)), d.encode())
        # control requests are open to operators, but out-of-range ones are refused
        for req in (m.ControlRequest(tick=t, sender="x", delta_pos=1e308, delta_or=1e308), m.ControlRequest(tick=t, sender="x", agent="nobody", rate=2)):
            self.put(keys.CONTROL_REQUEST.name, codec.encode(req), b"x")

    def flood(self, n: int) -> None:
        """``n`` copies of the latest real tick and ``n`` garbage messages on it."""
        with self._lock:
            real = list(self.captured.get(keys.TICK.name, ()))
        for i in range(n):
            if real:
                payload, att = real[i % len(real)]
                self.put(keys.TICK.name, payload, att)
            self.put(keys.TICK.name, GARBAGE[0], b"sim")
