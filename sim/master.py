"""The master agent: owns the world, runs the ticks, applies contributions.

One loop per tick t:

1. apply pending live control requests (or, in replay, the recorded control);
2. latch device samples into ``input/<device>`` (or the recorded inputs);
3. publish every blackboard key that changed, with version t;
4. publish ``Tick(t)``: the due agents, the version of every key, and the
   ledger of the previous step (which contributions were applied, in order);
5. wait: ``lockstep`` for every due contribution (a deadline logs and records a
   :class:`~ardoise.bus.messages.Stall` naming who holds the barrier);
   ``realtime`` until the tick's wall-clock end, late contributions being
   applied at the first later tick they are in for (recorded in the ledger);
   ``replay`` for exactly the contributions the recording's ledger lists;
6. combine the contributions in fixed order, normalised by Δ_pos / Δ_or, and
   step the world.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import msgspec

from ardoise.bus import codec, keys
from ardoise.bus import messages as m
from ardoise.bus.blackboard import Bus, Store
from ardoise.bus.tick import Barrier, ReplaySchedule, apply_request, combine, due_agents
from ardoise.errors import DecodeError
from ardoise.sim.world import World

log = logging.getLogger(__name__)

Mode = Literal["lockstep", "realtime"]


@dataclass
class MasterConfig:
    mode: Mode = "lockstep"
    tick_hz: float = 100.0  # sim ticks per sim second (and per wall second in realtime)
    max_ticks: int = 1000
    deadline_s: float = 2.0  # lockstep: warn and record a stall after this wait
    stall_timeout_s: float = 30.0  # lockstep: abort the run after this wait (0: never)
    delta_pos: float = 0.01
    delta_or: float = 0.02
    agents: list[tuple[str, int, bool]] = field(default_factory=list)  # (name, rate, paused) in order
    devices: list[tuple[str, bool]] = field(default_factory=list)  # (name, lockstep)
    recorder: bool = False
    window: int = 64  # lockstep: ticks the recorder may lag before the master waits
    stop_on_goal: bool = True

    @property
    def dt_ns(self) -> int:
        return round(1e9 / self.tick_hz)


class Master:
    def __init__(
        self,
        bus: Bus,
        config: MasterConfig,
        world: World,
        schedule: ReplaySchedule | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.bus, self.config, self.world, self.schedule = bus, config, world, schedule
        self.clock = clock
        self.store = Store(bus)
        self.order = [a[0] for a in config.agents]
        self.control = m.ControlState(
            tick=0,
            delta_pos=config.delta_pos,
            delta_or=config.delta_or,
            agents={name: m.AgentControl(rate=rate, paused=paused) for name, rate, paused in config.agents},
        )
        self.versions: dict[str, int] = {}
        self._last_payload: dict[str, bytes] = {}
        self._lock = threading.Lock()
        self._inbox: dict[tuple[int, str], m.Contribution] = {}
        self._payloads: dict[tuple[int, str], bytes] = {}
        self._requests: list[m.ControlRequest] = []
        self._samples: dict[str, m.DeviceSample] = {}
        self._since_latch: dict[str, int] = {}
        self._latched_seq: dict[str, int] = {}
        self._ack = -1
        self._alive: set[str] = set()
        self._tick = 0
        self._stop = threading.Event()
        self.barrier = Barrier(clock)
        self.barrier.extra = self._recorder_caught_up
        self.aborted = ""

    # -- callbacks (zenoh threads) ---------------------------------------------------------------
    def _reject(self, key: str, writer: str, expected: str, got: str) -> None:
        self.bus.reject(DecodeError(key, expected, got, writer))

    def _on_contribution(self, key: keys.Key, msg: m.Contribution, writer: str, payload: bytes) -> None:
        owner = keys.CONTRIBUTION.owner(key.name)
        if owner not in self.control.agents:
            self._reject(key.name, writer, f"a contribution of one of {self.order}", f"one for agent {owner!r}")
            return
        if writer != owner or msg.agent != owner:
            self._reject(key.name, writer, f"a contribution written by {owner}", f"agent={msg.agent!r} written by {writer!r}")
            return
        with self._lock:
            slot = (msg.tick, owner)
            if slot in self._inbox:
                return  # a duplicate
            self._inbox[slot] = msg
            self._payloads[slot] = payload
        self.barrier.arrive(f"{owner}@{msg.tick}")

    def _on_request(self, key: keys.Key, msg: m.ControlRequest, writer: str) -> None:
        with self._lock:
            self._requests.append(msg)

    def _on_device(self, key: keys.Key, msg: m.DeviceSample | m.MocapFrame, writer: str) -> None:
        device = keys.DEVICE.owner(key.name) or keys.MOCAP.owner(key.name) or ""
        if writer != device or msg.device != device:
            self._reject(key.name, writer, f"a sample of device {device} written by it", f"device={msg.device!r} written by {writer!r}")
            return
        with self._lock:
            last = self._samples.get(device)
            if last is not None and msg.seq <= last.seq:
                self._reject(key.name, writer, f"seq > {last.seq} (strictly increasing)", f"seq {msg.seq}")
                return
            self._samples[device] = msg
            self._since_latch[device] = self._since_latch.get(device, 0) + 1
        self.barrier.arrive(f"device:{device}@{msg.tick}")

    def _on_ack(self, key: keys.Key, msg: m.RecorderAck, writer: str) -> None:
        self._ack = max(self._ack, msg.tick)
        self.barrier.poke()

    def _on_alive(self, name: str, up: bool) -> None:
        with self._lock:
            (self._alive.add if up else self._alive.discard)(name)

    def _recorder_caught_up(self) -> bool:
        if not self.config.recorder or self.config.mode != "lockstep":
            return True
        return self._ack >= self._tick - self.config.window

    # -- publishing -------------------------------------------------------------------------
    def _publish(self, key: keys.Key, msg: m.Message | None = None, payload: bytes | None = None) -> None:
        """Publish a blackboard value if its bytes changed; it becomes version ``msg.tick``."""
        if payload is None:
            payload = codec.encode(msg)
        if self._last_payload.get(key.name) == _strip_tick(payload):
            return
        self._last_payload[key.name] = _strip_tick(payload)
        self.bus.put_raw(key, payload, express=True)
        self.store.remember(key, payload)
        self.versions[key.name] = self._tick

    # -- the loop -------------------------------------------------------------------------------
    def start(self, wait_for: list[str], deadline_s: float = 60.0) -> list[str]:
        """Subscribe, then wait for the processes in ``wait_for``; returns those missing."""
        self.bus.subscribe(keys.CONTRIBUTION, self._on_contribution, with_payload=True)
        self.bus.subscribe(keys.CONTROL_REQUEST, self._on_request)
        self.bus.subscribe(keys.DEVICE, self._on_device)
        self.bus.subscribe(keys.MOCAP, self._on_device)
        self.bus.subscribe(keys.RECORDER_ACK, self._on_ack)
        self.bus.watch_alive(self._on_alive)
        self.bus.declare_alive()
        return sorted(self.bus.wait_alive(wait_for, deadline_s))

    def stop(self, reason: str) -> None:
        self.aborted = reason
        self._stop.set()
        self.barrier.poke()

    def _latch(self, t: int) -> None:
        if self.schedule is not None:
            for topic, payload in self.schedule.inputs.get(t, []):
                self._publish(keys.lookup(topic), payload=payload)
            return
        if not self.config.devices:
            return
        with self._lock:
            samples = dict(self._samples)
            counts, self._since_latch = self._since_latch, {}
        now = time.monotonic_ns()
        for device, _lockstep in self.config.devices:
            s = samples.get(device)
            if s is None or self._latched_seq.get(device) == s.seq:
                continue
            self._latched_seq[device] = s.seq
            if isinstance(s, m.MocapFrame):
                self._publish(keys.MOCAP_INPUT(device), m.MocapInput(tick=t, frame=s))
            else:
                self._publish(keys.INPUT(device), m.Input(tick=t, sample=s))
            latency = m.Latency(tick=t, device=device, seq=s.seq, latency_ns=now - s.received_ns, skipped=counts.get(device, 1) - 1)
            self.bus.put(keys.LATENCY(device), latency)

    def _apply_control(self, t: int) -> None:
        if self.schedule is not None:
            payload = self.schedule.control.get(t)
            if payload is not None:
                self.control = codec.decode(keys.CONTROL, payload, "recording")
                self._publish(keys.CONTROL, payload=payload)
            elif t == 0:
                self._publish(keys.CONTROL, self.control)
            return
        with self._lock:
            requests, self._requests = self._requests, []
        control = self.control
        for req in requests:
            control, refused = apply_request(control, req, t)
            if refused:
                self._reject(keys.CONTROL_REQUEST.name, req.sender, "a valid control request", refused)
        if control is not self.control or t == 0:
            self.control = m.ControlState(tick=t, delta_pos=control.delta_pos, delta_or=control.delta_or, agents=control.agents)
            self._publish(keys.CONTROL, self.control)

    def _wait_lockstep(self, t: int, due: list[str]) -> list[str]:
        items = [f"{name}@{t}" for name in due] + [f"device:{d}@{t}" for d, lockstep in self.config.devices if lockstep]
        self.barrier.arm(items)
        with self._lock:
            for name in due:
                if (t, name) in self._inbox:
                    self.barrier.arrive(f"{name}@{t}")
            for d, lockstep in self.config.devices:
                s = self._samples.get(d)
                if lockstep and s is not None and s.tick == t:
                    self.barrier.arrive(f"device:{d}@{t}")
        start = self.clock()
        while not self.barrier.wait(self.config.deadline_s):
            if self._stop.is_set():
                return []
            waited = self.clock() - start
            waiting = [w.rpartition("@")[0] for w in self.barrier.waiting] or ["recorder (back-pressure)"]
            with self._lock:
                lost = [w for w in waiting if w in self.order and w not in self._alive]
            log.warning("tick %d: barrier held by %s after %.1f s%s", t, ", ".join(waiting), waited, f" (lost: {', '.join(lost)})" if lost else "")
            self.bus.put(keys.STALL, m.Stall(tick=t, waiting_for=waiting, waited_s=round(waited, 3), lost=lost))
            if self.config.stall_timeout_s and waited >= self.config.stall_timeout_s:
                self.stop(f"tick {t}: barrier held by {', '.join(waiting)} for {waited:.1f} s")
                return []
        return due

    def _collect(self, t: int, due: list[str], tick_end: float) -> tuple[list[m.Contribution], list[m.Applied], list[str]]:
        """The contributions to apply after tick t, in order, with the ledger and the late agents."""
        if self.schedule is not None:
            wanted = self.schedule.applied.get(t, [])
            self.barrier.arm([f"{a.agent}@{a.tick}" for a in wanted])
            with self._lock:
                for a in wanted:
                    if (a.tick, a.agent) in self._inbox:
                        self.barrier.arrive(f"{a.agent}@{a.tick}")
            while not self.barrier.wait(self.config.deadline_s):
                if self._stop.is_set():
                    return [], [], []
                log.warning("replay tick %d: waiting for %s", t, ", ".join(self.barrier.waiting))
            with self._lock:
                got = [self._inbox.pop((a.tick, a.agent)) for a in wanted]
            return got, list(wanted), list(self.schedule.late.get(t, []))
        if self.config.mode == "lockstep":
            due = self._wait_lockstep(t, due)
            with self._lock:
                got = [self._inbox.pop((t, name)) for name in due if (t, name) in self._inbox]
            return got, [m.Applied(c.agent, c.tick) for c in got], []
        # realtime: whatever has arrived by the end of the tick, oldest tick first, then fixed order
        left = tick_end - self.clock()
        if left > 0:
            self._stop.wait(left)
        rank = {name: i for i, name in enumerate(self.order)}
        with self._lock:
            slots = sorted((s for s in self._inbox if s[0] <= t), key=lambda s: (s[0], rank.get(s[1], 1 << 30)))
            got = [self._inbox.pop(s) for s in slots]
        late = [name for name in due if (t, name) not in {(c.tick, c.agent) for c in got}]
        if late:
            self.bus.put(keys.LATE, m.Late(tick=t, agents=late))
        return got, [m.Applied(c.agent, c.tick) for c in got], late

    def run(self) -> m.Outcome:
        cfg = self.config
        last_tick = self.schedule.last_tick if self.schedule is not None else cfg.max_ticks
        applied: list[m.Applied] = []
        late: list[str] = []
        period = 1.0 / cfg.tick_hz
        next_end = self.clock() + period
        world_version = -1
        reached = False
        t = 0
        while True:
            self._tick = t
            self._apply_control(t)
            if t == 0:
                scene = self.schedule.scene if self.schedule is not None else codec.encode(self.world.scene)
                self._publish(keys.SCENE, payload=scene)
            self._latch(t)
            if self.world.version != world_version:
                world_version = self.world.version
                self._publish(keys.POSES, self.world.poses(t))
                self._publish(keys.COLLISION, self.world.collision_status(t))
                reached = self.world.reached()
            finished = t >= last_tick or self._stop.is_set() or (self.schedule is None and cfg.stop_on_goal and reached)
            due = [] if finished else due_agents(t, self.order, self.control)
            tick = m.Tick(
                tick=t,
                sim_time_ns=t * cfg.dt_ns,
                due=due,
                versions=dict(self.versions),
                applied=applied,
                late=late,
                stop=finished,
            )
            self.store.put(keys.TICK, tick, express=True)
            if finished:
                break
            got, applied, late = self._collect(t, due, next_end)
            with self._lock:
                raws = [msgspec.Raw(self._payloads.pop((a.tick, a.agent))) for a in applied]
            self.bus.put(keys.LEDGER, m.Ledger(tick=t, contributions=raws), express=True)
            self.world.apply(combine(got, self.control))
            next_end = max(next_end + period, self.clock()) if cfg.mode == "realtime" else next_end
            t += 1
        outcome = self.world.outcome(t)
        self.store.put(keys.OUTCOME, outcome)
        return outcome


def _strip_tick(payload: bytes) -> bytes:
    """The payload without its trailing ``"tick":N`` (msgspec puts ``tick`` last).

    Used to publish a value only when something other than its tick changed.
    """
    i = payload.rfind(b',"tick":')
    return payload[:i] if i >= 0 and payload[i + 8 : -1].lstrip(b"-").isdigit() else payload
