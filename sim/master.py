"""The master agent: owns the world, runs the ticks, applies contributions.

One loop per tick t:

1. apply pending live control requests (or, in replay, the recorded control);
2. latch device samples into ``input/<device>`` (or the recorded inputs);
3. publish every blackboard key that changed, with version t;
4. publish ``Tick(t)``: the due agents, the version of every key, and the
   ledger of the previous step (which contributions were applied, in order);
5. wait: ``lockstep`` for every due contribution (a deadline logs and records a
   :class:`~ardoise.bus.messages.Stall` naming who holds the barrier, and sends the
   tick again, and the journals the recorder has not acknowledged, so that a link
   outage longer than zenoh's lease, which loses what was in flight, only delays the run);
   ``realtime`` until the tick's wall-clock end, late contributions being
   applied at the first later tick they are in for (recorded in the ledger);
   ``replay`` for exactly the contributions the recording's ledger lists;
6. combine the contributions in fixed order, normalised by Δ_pos / Δ_or, and
   step the world.

The recorder gets everything deterministic from the master's journal
(``tick/journal``): the ticks, the ledgers, every blackboard value published and the
outcome, in the order produced, one bus message per ``journal_every`` ticks in
lockstep and replay (and whenever the master waits for the recorder or a barrier
stalls), one per tick in realtime. The run ends once the recorder has acknowledged
the stop tick (or is gone). What comes in is checked first: its writer (sealed with
the run's key, ``bus/seal.py``) and its tick or sequence window (``bus/windows.py``).
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal

import msgspec

from ardoise.bus import codec, keys
from ardoise.bus import messages as m
from ardoise.bus import windows
from ardoise.bus.blackboard import Bus, Store
from ardoise.bus.tick import Barrier, ReplaySchedule, apply_request, combine, due_agents
from ardoise.errors import ArdoiseError, DecodeError
from ardoise.sim.world import World

if TYPE_CHECKING:
    from ardoise.sim.fmu_plant import Plant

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
    journal_every: int = 8  # lockstep and replay: ticks per journal message to the recorder (realtime: 1)
    stop_on_goal: bool = True
    guides: dict[str, bool] = field(default_factory=dict)  # physics mode: virtual guides, on at the start or not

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
        plant: Plant | None = None,
    ) -> None:
        self.bus, self.config, self.world, self.schedule = bus, config, world, schedule
        self.plant = plant  # FMUs: sent their step when a tick opens, collected when it closes (sim/fmu_plant.py)
        self._plant_out: list[m.FmuOutputs] = list(plant.initial) if plant is not None else []
        self.clock = clock
        self.store = Store(bus)
        self.order = [a[0] for a in config.agents]
        self.control = m.ControlState(
            tick=0,
            delta_pos=config.delta_pos,
            delta_or=config.delta_or,
            agents={name: m.AgentControl(rate=rate, paused=paused) for name, rate, paused in config.agents},
            guides=dict(config.guides),
        )
        self.versions: dict[str, int] = {}
        self._versions_cache: dict[str, int] | None = None
        self._wanted_now: list[tuple[int, str]] = []
        self._last_payload: dict[str, bytes] = {}
        self._lock = threading.Lock()
        self._inbox: dict[tuple[int, str], tuple[m.Contribution, bytes]] = {}  # (tick, agent) -> (message, its bytes)
        self._requests: list[m.ControlRequest] = []
        self._samples: dict[str, m.DeviceSample] = {}
        self._since_latch: dict[str, int] = {}
        self._latched_seq: dict[str, int] = {}
        self._ack = -1
        self._alive: set[str] = set()
        self._tick = 0
        self._stop = threading.Event()
        self.barrier = Barrier()
        self._step = threading.RLock()  # the tick state machine
        self._finished = threading.Event()
        self._kick = threading.Event()  # wakes the watchdog: a stop request, or the end
        self._open: int | None = None  # the tick whose barrier is armed
        self._closed = -1  # lockstep and replay: the last tick closed
        self._next = 0
        self._due: list[str] = []
        self._applied: list[m.Applied] = []
        self._late: list[str] = []
        self._memos: dict[str, dict[str, float]] = {}  # agent -> memo of its last applied contribution, not yet published
        self._journal: list[tuple[str, msgspec.Raw]] = []  # TICK and LEDGER messages not yet sent to the recorder
        self._journal_ticks = 0
        self._journal_every = max(1, config.journal_every)
        self._unacked: list[tuple[int, bytes]] = []  # journals sent and not yet acknowledged: (open tick, bytes)
        self._journal_seq = 0
        self._opened_at = clock()
        self._last_tick = config.max_ticks
        self._world_version = -1
        self._reached = False
        self.aborted = ""
        self._event_driven = False  # lockstep and replay: callbacks advance the ticks
        self._inbox_max = max(64, windows.INBOX_PER_AGENT * len(self.order))
        self._failed = False  # the sim's own code raised: the world is not stepped again
        self._acked = threading.Event()  # a recorder acknowledgement arrived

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
        now = self._tick
        if not now - windows.LATE_TICKS <= msg.tick <= now + 1:
            self._reject(key.name, writer, f"a contribution for a tick in {now - windows.LATE_TICKS}..{now + 1} (the open tick is {now})", f"one for tick {msg.tick}")
            return
        with self._lock:
            slot = (msg.tick, owner)
            if slot in self._inbox:
                return  # a duplicate
            if self.schedule is None and self._event_driven and msg.tick <= self._closed:
                return  # lockstep: a copy of an answer already applied (sent again after a stalled tick)
            if len(self._inbox) >= self._inbox_max:
                full = True
            else:
                full = False
                self._inbox[slot] = (msg, payload)
        if full:
            self._reject(key.name, writer, f"room in the sim's inbox (at most {self._inbox_max} contributions held)", f"one for tick {msg.tick} with the inbox full")
            return
        if self.barrier.arrive((owner, msg.tick)):
            self._on_progress()

    def _on_request(self, key: keys.Key, msg: m.ControlRequest, writer: str) -> None:
        with self._lock:
            self._requests.append(msg)

    def _on_device(self, key: keys.Key, msg: m.DeviceSample | m.MocapFrame, writer: str) -> None:
        device = keys.DEVICE.owner(key.name) or keys.MOCAP.owner(key.name) or ""
        if writer != device or msg.device != device:
            self._reject(key.name, writer, f"a sample of device {device} written by it", f"device={msg.device!r} written by {writer!r}")
            return
        now = self._tick
        if not now - windows.LATE_TICKS <= msg.tick <= now + 1:
            self._reject(key.name, writer, f"a sample stamped with a tick in {now - windows.LATE_TICKS}..{now + 1} (the open tick is {now})", f"tick {msg.tick}")
            return
        with self._lock:
            last = self._samples.get(device)
            if last is not None and msg == last:
                return  # the same sample again: its device's answer to a tick sent again
            bad_seq = last is not None and not last.seq < msg.seq <= last.seq + windows.SEQ_JUMP
            if not bad_seq:
                self._samples[device] = msg
                self._since_latch[device] = self._since_latch.get(device, 0) + 1
        if bad_seq:
            assert last is not None
            self._reject(key.name, writer, f"seq in {last.seq + 1}..{last.seq + windows.SEQ_JUMP} (strictly increasing, bounded jumps)", f"seq {msg.seq}")
            return
        if self.barrier.arrive((f"device:{device}", msg.tick)):
            self._on_progress()

    def _on_ack(self, key: keys.Key, msg: m.RecorderAck, writer: str) -> None:
        if writer != keys.RECORDER:
            self._reject(key.name, writer, f"an acknowledgement written by {keys.RECORDER}", f"one written by {writer}")
            return
        if msg.tick > self._tick:
            self._reject(key.name, writer, f"an acknowledgement of a tick ≤ {self._tick} (the last tick opened)", f"tick {msg.tick}")
            return
        self._ack = max(self._ack, msg.tick)
        self._acked.set()
        with self._lock:
            self._unacked = [j for j in self._unacked if j[0] > self._ack]
        if self._event_driven and self._open is None:
            self._advance()  # the master was waiting for the recorder

    def _on_run_stop(self, key: keys.Key, msg: m.RunStop, writer: str) -> None:
        """A launcher says a process it started is lost for good: the run ends at the next tick boundary."""
        if not key.may_write(writer):
            self._reject(key.name, writer, "a stop written by the run's launcher", f"one written by {writer}")
            return
        log.error("%s", msg.reason)
        self.stop(msg.reason)

    def _on_alive(self, name: str, up: bool) -> None:
        with self._lock:
            (self._alive.add if up else self._alive.discard)(name)

    def _recorder_caught_up(self, t: int) -> bool:
        if not self.config.recorder or self.config.mode != "lockstep" or self.schedule is not None:
            return True
        return self._ack >= t - self.config.window

    # -- publishing -------------------------------------------------------------------------
    def _publish(self, key: keys.Key, msg: m.Message | None = None, payload: bytes | None = None) -> None:
        """Publish a blackboard value if its bytes changed; it becomes version ``msg.tick``."""
        if payload is None:
            payload = codec.encode(msg)
        if self._last_payload.get(key.name) == _strip_tick(payload):
            return
        self._last_payload[key.name] = _strip_tick(payload)
        self.store.remember(key, payload)  # stored first: whoever has seen it can query it
        self.bus.put_raw(key, payload, express=True)
        self._journal_add(key, payload)  # the recorder's copy: in the master's order, never a foreign one
        self.versions[key.name] = self._tick
        self._versions_cache = None

    # -- the loop -------------------------------------------------------------------------------
    def start(self, wait_for: list[str], deadline_s: float = 60.0) -> list[str]:
        """Subscribe, then wait for the processes in ``wait_for``; returns those missing."""
        self.bus.subscribe(keys.CONTRIBUTION, self._on_contribution, with_payload=True)
        self.bus.subscribe(keys.CONTROL_REQUEST, self._on_request)
        self.bus.subscribe(keys.DEVICE, self._on_device)
        self.bus.subscribe(keys.MOCAP, self._on_device)
        self.bus.subscribe(keys.RECORDER_ACK, self._on_ack)
        self.bus.subscribe(keys.RUN_STOP, self._on_run_stop)
        self.bus.watch_alive(self._on_alive)
        self.bus.declare_alive()
        return sorted(self.bus.wait_alive(wait_for, deadline_s, cancel=self._stop))

    def stop(self, reason: str) -> None:
        """End the run at the next tick boundary (lockstep: at once, at the open tick); the first
        reason given is the run's."""
        self.aborted = self.aborted or reason
        self._stop.set()
        self._kick.set()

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
            # the blackboard's copy carries no wall clock (received_ns stays on device/<name>, diag/latency)
            if isinstance(s, m.MocapFrame):
                self._publish(keys.MOCAP_INPUT(device), m.MocapInput(tick=t, frame=msgspec.structs.replace(s, received_ns=0)))
            else:
                self._publish(keys.INPUT(device), m.Input(tick=t, sample=msgspec.structs.replace(s, received_ns=0)))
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
            self.control = m.ControlState(tick=t, delta_pos=control.delta_pos, delta_or=control.delta_or, agents=control.agents, guides=control.guides)
            self._publish(keys.CONTROL, self.control)

    # -- one tick: open it, then close it ---------------------------------------------------------
    def _open_tick(self, t: int) -> bool:
        """Steps 1-4 for tick t; returns True when t is the stop tick."""
        cfg = self.config
        self._tick = t
        self._apply_control(t)
        if t == 0:
            scene = self.schedule.scene if self.schedule is not None else codec.encode(self.world.scene)
            self._publish(keys.SCENE, payload=scene)
        self._latch(t)
        for agent in sorted(self._memos):  # agents' own state, as of the step that applied it
            self._publish(keys.AGENT_MEMO(agent), m.AgentMemo(tick=t, agent=agent, values=self._memos[agent]))
        self._memos = {}
        for out in self._plant_out:  # the FMUs' outputs after the step to t (tick 0: after their initialisation)
            self._publish(keys.PLANT(out.fmu), out)
        self._plant_out = []
        if self.world.version != self._world_version:
            self._world_version = self.world.version
            self._publish(keys.POSES, self.world.poses(t))
            joints = self.world.joints(t)
            if joints is not None:
                self._publish(keys.JOINTS, joints)
            self._publish(keys.COLLISION, self.world.collision_status(t))
            for key, msg in getattr(self.world, "extra_state", lambda _t: ())(t):  # physics mode: world/physics, world/feasibility
                self._publish(key, msg)
            self._reached = self.world.reached()
        finished = t >= self._last_tick or self._stop.is_set() or (
            self.schedule is None and cfg.stop_on_goal and self._reached
        )
        self._due = [] if finished else due_agents(t, self.order, self.control)
        if self.plant is not None and not finished:
            self._plant_call(t, lambda: self.plant.send(t, self.store.latest))  # on the state of tick t, all published
        tick = m.Tick(
            tick=t, sim_time_ns=t * cfg.dt_ns, due=self._due, versions=self._sorted_versions(),
            applied=self._applied, late=self._late, stop=finished,
        )
        self._opened_at = self.clock()
        self._journal_add(keys.TICK, self.store.put(keys.TICK, tick, express=True))
        self._journal_ticks += 1
        if finished or self._journal_ticks >= self._journal_every:
            self._flush_journal()
        return finished

    # -- the journal: what the recorder gets of the tick protocol -------------------------------------
    def _journal_add(self, key: keys.Key, payload: bytes) -> None:
        if self.config.recorder:
            self._journal.append((key.name, msgspec.Raw(payload)))

    def _flush_journal(self) -> None:
        """Send the recorder the TICK and LEDGER messages it has not had yet (one bus message)."""
        self._journal_ticks = 0
        if self._journal:
            entries, self._journal = self._journal, []
            payload = self.bus.put(keys.JOURNAL, m.Journal(tick=self._tick, entries=entries, seq=self._journal_seq), express=True)
            self._journal_seq += 1
            with self._lock:
                self._unacked.append((self._tick, payload))

    def _close_tick(self, t: int, got: list[tuple[m.Contribution, bytes]], late: list[str]) -> None:
        """Step 6: file the ledger (the contributions in the order applied, as received), combine, step the world."""
        self._journal_add(keys.LEDGER, codec.encode(m.Ledger(tick=t, contributions=[msgspec.Raw(p) for _c, p in got])))
        contributions = [c for c, _p in got]
        self.world.apply(combine(contributions, self.control))
        advance = getattr(self.world, "advance", None)  # physics mode: the tick's physics steps (sim/physics_world.py)
        if advance is not None:
            try:
                advance(t, self.control, self.store.latest)
            except ArdoiseError as exc:
                log.error("physics step from tick %d failed: %s", t, exc)
                self.stop(f"physics step from tick {t} failed: {exc}")
        for c in contributions:
            if c.memo:
                self._memos[c.agent] = c.memo
        if self.plant is not None and self.plant.pending == t:
            self._plant_out = self._plant_call(t, lambda: self.plant.collect(t)) or []
        self._applied, self._late = [m.Applied(c.agent, c.tick) for c in contributions], late

    def _plant_call(self, t: int, call: Callable[[], list[m.FmuOutputs] | None]) -> list[m.FmuOutputs] | None:
        """A step of the FMUs (from t to t + 1); a failure is recorded and ends the run at the next tick."""
        from ardoise.sim.fmu_plant import FmuFailure

        try:
            return call()
        except FmuFailure as exc:
            log.error("%s", exc)
            self.bus.put(keys.FMU_ERROR(exc.fmu), m.FmuError(tick=t, fmu=exc.fmu, cause=exc.cause))
            self.stop(str(exc))
            return None

    def _sorted_versions(self) -> dict[str, int]:
        """The versions, sorted by key (so their order never depends on publication order)."""
        if self._versions_cache is None:
            self._versions_cache = dict(sorted(self.versions.items()))
        return self._versions_cache

    def _wanted(self, t: int) -> list[tuple[int, str]]:
        """(tick, agent) of the contributions the step after t needs, in application order."""
        if self.schedule is not None:
            return [(a.tick, a.agent) for a in self.schedule.applied.get(t, [])]
        return [(t, name) for name in self._due]

    def _arm(self, t: int) -> None:
        """Arm the barrier of tick t: items are (agent, tick) and ("device:<name>", tick)."""
        wanted = self._wanted(t)
        self._wanted_now = wanted
        items = [(agent, tick) for tick, agent in wanted]
        if self.schedule is None:
            items += [(f"device:{d}", t) for d, lockstep in self.config.devices if lockstep]
        self.barrier.arm(items)
        with self._lock:
            present = [(agent, tick) for tick, agent in wanted if (tick, agent) in self._inbox]
            present += [(f"device:{d}", t) for d, s in self._samples.items() if s.tick == t]
        for item in present:
            self.barrier.arrive(item)

    # -- lockstep and replay: the barrier drives the ticks --------------------------------------------
    def _advance(self) -> None:
        """Close every complete tick and open the next ones, in the thread that completed
        the barrier (no hand-over to another thread between ticks). Holds ``_step``.
        A failure of the sim's own code ends the run, named, at once (never a stall)."""
        with self._step:
            try:
                self._advance_locked()
            except Exception as exc:  # a bug or a world that cannot go on: the run ends, and says why
                self._fail(exc)

    def _fail(self, exc: Exception) -> None:
        log.exception("the sim failed at tick %d", self._tick)
        self.stop(f"the sim failed at tick {self._tick}: {type(exc).__name__}: {exc}")
        self._failed = True

    def _prune_inbox(self, t: int) -> None:
        """Drop what can no longer be applied after tick ``t`` (replay: answers its ledger never lists)."""
        if len(self._inbox) > 2 * len(self.order) + 2:
            with self._lock:
                for slot in [s for s in self._inbox if s[0] < t - windows.LATE_TICKS]:
                    del self._inbox[slot]

    def _advance_locked(self) -> None:
        while not self._finished.is_set():
            if self._open is not None:
                if not self.barrier.complete():
                    return
                t = self._open
                with self._lock:
                    got = [self._inbox.pop(slot) for slot in self._wanted_now if slot in self._inbox]
                    self._closed = t
                late = list(self.schedule.late.get(t, [])) if self.schedule is not None else []
                self._close_tick(t, got, late)
                self._prune_inbox(t)
                self._open = None
                self._next = t + 1
            if not self._recorder_caught_up(self._next):
                self._flush_journal()  # the recorder needs what it has not had to catch up
                return  # resumed by the recorder's acknowledgement
            if self._open_tick(self._next):
                self._finished.set()
                self._kick.set()
                return
            self._open = self._next
            self._arm(self._open)

    def _end_now(self) -> None:
        """Close the open tick with nothing applied and publish the stop tick (``_step`` held)."""
        try:
            if self._open is not None and not self._failed:
                self._close_tick(self._open, [], [])
            if self._open is not None:
                self._next, self._open = self._open + 1, None
            self._open_tick(self._next)  # the stop tick
        except Exception:  # the world cannot even stop cleanly: the run still ends, with its reason
            log.exception("the sim failed while stopping at tick %d", self._next)
        finally:
            self._finished.set()

    def _on_progress(self) -> None:
        if self._open is None or self.barrier.complete():
            self._advance()

    def _watch(self) -> None:
        """The main thread: record stalls past the deadline, abort past the stall timeout."""
        cfg = self.config
        while not self._finished.is_set():
            self._kick.wait(cfg.deadline_s)
            self._kick.clear()
            with self._step:
                if self._finished.is_set():
                    break
                waited = self.clock() - self._opened_at
                if self._stop.is_set():
                    self._end_now()
                    break
                if waited < cfg.deadline_s:
                    continue
                with self._lock:
                    unacked = [payload for _t, payload in self._unacked]
                self._flush_journal()  # a stalled run: the recorder gets every tick up to the stall
                t = self._tick
                with self._lock:
                    recorder_up = keys.RECORDER in self._alive
                waiting = [name for name, _tick in self.barrier.waiting] or [
                    "recorder (back-pressure)" if recorder_up else "recorder (lost: its process is not alive)"
                ]
                with self._lock:
                    lost = [w for w in waiting if w in self.order and w not in self._alive]
                tick_bytes = self.store.latest(keys.TICK.name) if self.barrier.waiting else None
            # Sent again: what an outage past zenoh's lease lost in flight. The agents and devices
            # answer a tick they have answered with the same bytes (the master keeps one per tick);
            # the recorder skips the journals it has and acknowledges again.
            if tick_bytes is not None:
                self.bus.put_raw(keys.TICK, tick_bytes, express=True)
            for payload in unacked:
                self.bus.put_raw(keys.JOURNAL, payload, express=True)
            label = "replay tick" if self.schedule is not None else "tick"
            log.warning("%s %d: barrier held by %s after %.1f s%s", label, t, ", ".join(waiting), waited, f" (lost: {', '.join(lost)})" if lost else "")
            self.bus.put(keys.STALL, m.Stall(tick=t, waiting_for=waiting, waited_s=round(waited, 3), lost=lost))
            if cfg.stall_timeout_s and waited >= cfg.stall_timeout_s:
                self.stop(f"tick {t}: barrier held by {', '.join(waiting)} for {waited:.1f} s")

    # -- realtime: the wall clock drives the ticks ---------------------------------------------------------
    def _run_realtime(self) -> None:
        period = 1.0 / self.config.tick_hz
        rank = {name: i for i, name in enumerate(self.order)}
        next_end = self.clock() + period
        t = 0
        while not self._open_tick(t):
            left = next_end - self.clock()
            if left > 0:
                self._stop.wait(left)
            with self._lock:  # whatever has arrived: oldest tick first, then the fixed order
                slots = sorted((s for s in self._inbox if s[0] <= t), key=lambda s: (s[0], rank.get(s[1], 1 << 30)))
                got = [self._inbox.pop(s) for s in slots]
            late = [name for name in self._due if (t, name) not in slots]
            if late:
                self.bus.put(keys.LATE, m.Late(tick=t, agents=late))
            self._close_tick(t, got, late)
            self._prune_inbox(t)
            next_end = max(next_end + period, self.clock())
            t += 1

    def run(self) -> m.Outcome:
        self._last_tick = self.schedule.last_tick if self.schedule is not None else self.config.max_ticks
        if self.schedule is None and self.config.mode == "realtime":
            self._journal_every = 1  # a human is watching: the recorder gets each tick at once
            try:
                self._run_realtime()
            except Exception as exc:  # the sim's own failure: named, and the stop tick still sent
                self._fail(exc)
                with self._step:
                    self._open, self._next = None, self._tick + 1
                    self._end_now()
        else:
            self._event_driven = True
            self._advance()
            self._watch()
        outcome = self.world.outcome(self._tick)
        self._journal_add(keys.OUTCOME, self.store.put(keys.OUTCOME, outcome))
        with self._step:
            self._flush_journal()
        self._wait_recorded()
        return outcome

    def _wait_recorded(self, deadline_s: float = 10.0) -> None:
        """Return once the recorder has acknowledged the stop tick (it has the whole run), sending
        what it has not acknowledged again every half second; a recorder that is gone is not waited for."""
        if not self.config.recorder:
            return
        end = self.clock() + deadline_s
        while self._ack < self._tick and self.clock() < end:
            with self._lock:
                gone = keys.RECORDER not in self._alive
                unacked = [payload for _t, payload in self._unacked]
            if gone:  # its last acknowledgement may still be on its way
                self._acked.wait(1.0)
                if self._ack < self._tick:
                    log.error("the recorder is gone before acknowledging the stop tick %d (last: %d)", self._tick, self._ack)
                return
            for payload in unacked:
                self.bus.put_raw(keys.JOURNAL, payload, express=True)
            self._acked.wait(0.5)
            self._acked.clear()
        if self._ack < self._tick:
            log.error("the recorder did not acknowledge the stop tick %d within %.0f s (last: %d)", self._tick, deadline_s, self._ack)


def _strip_tick(payload: bytes) -> bytes:
    """The payload without its trailing ``"tick":N`` (msgspec puts ``tick`` last).

    Used to publish a value only when something other than its tick changed.
    """
    i = payload.rfind(b',"tick":')
    return payload[:i] if i >= 0 and payload[i + 8 : -1].lstrip(b"-").isdigit() else payload
