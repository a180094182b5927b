"""The agent runner: the only bus code an agent needs.

It subscribes to the keys the agent reads and to the tick, keeps a short history
of every version it has seen, and when a tick lists the agent as due it builds
the snapshot of exactly the versions the tick names (``Tick.versions``), calls
``step``, checks that the contribution writes only declared keys and holds only
finite values, and publishes it. A step that raises or breaks its declaration
still answers the tick, with an empty contribution carrying the error, so the
barrier closes and the run goes on; the error is logged and recorded.

A lockstep master whose barrier stalls sends the open tick again (an outage longer than
zenoh's lease loses what was in flight): the runner answers a tick it has answered with the
same contribution bytes again, and, for a tick it holds without all the state its snapshot
names, queries the master's store for the latest values (those the open tick names).
"""

from __future__ import annotations

import logging
import threading
from collections import deque
from collections.abc import Mapping
from typing import Any

from ardoise.agents.base import Agent, Contribution, Snapshot
from ardoise.bus import codec, keys, windows
from ardoise.bus import messages as m
from ardoise.bus.blackboard import Bus
from ardoise.bus.keys import Key
from ardoise.errors import DecodeError

log = logging.getLogger(__name__)

HISTORY = 512  # versions kept per key (realtime agents may lag a few ticks)


def reads_of(agent: Agent) -> tuple[Key, ...]:
    """The keys the agent's snapshots hold (declare CONTROL to see Δ_pos / Δ_or)."""
    return tuple(agent.reads)


def snapshot_keys(agent: Agent, name: str) -> tuple[Key, ...]:
    """What the runner keeps for agent ``name``: its reads, and its own memo."""
    memo = keys.AGENT_MEMO(name)
    reads = reads_of(agent)
    return reads if memo in reads else (*reads, memo)


def snapshot_at(tick: m.Tick, name: str, wanted: tuple[Key, ...], history: Mapping[str, Mapping[int, Any]]) -> Snapshot | None:
    """The snapshot of tick ``tick`` for agent ``name``: exactly the versions the tick names of
    the ``wanted`` keys, from ``history`` (key -> tick -> message); None while one has not arrived."""
    values: dict[Key, Any] = {}
    for key in wanted:
        version = tick.versions.get(key.name)
        if version is None:
            continue  # not on the blackboard yet at this tick
        msg = history[key.name].get(version)
        if msg is None:
            return None  # that version has not arrived yet
        values[key] = msg
    memo = values.pop(keys.AGENT_MEMO(name), None)
    return Snapshot(tick.tick, values, values.get(keys.CONTROL), memo.values if memo is not None else None)


def compute(agent: Agent, name: str, snapshot: Snapshot) -> m.Contribution:
    """Run one step and turn its result, or its failure, into a bus message."""
    try:
        contribution = agent.step(snapshot)
        if not isinstance(contribution, Contribution):
            raise TypeError(f"step must return a Contribution, got {type(contribution).__name__}")
        if contribution:
            contribution.check(name, tuple(agent.writes))
        return contribution.to_message(name, snapshot.tick)
    except Exception as exc:  # an agent's bug must not take the run down
        text = f"{type(exc).__name__}: {exc}"
        log.error("agent %s failed at tick %d: %s", name, snapshot.tick, text)
        return m.Contribution(tick=snapshot.tick, agent=name, error=text[:1000])


class AgentRunner:
    """Runs one agent against the bus until the master's stop tick."""

    def __init__(self, bus: Bus, name: str, agent: Agent, kind: str = "") -> None:
        self.bus = bus
        self.name = name
        self.agent = agent
        self.kind = kind or f"{type(agent).__module__}:{type(agent).__qualname__}"
        self._reads = snapshot_keys(agent, name)
        self._history: dict[str, dict[int, Any]] = {k.name: {} for k in self._reads}
        self._order: dict[str, deque[int]] = {k.name: deque() for k in self._reads}
        self._pending: deque[m.Tick] = deque()
        self._lock = threading.Lock()
        self._done = threading.Event()
        self._last_tick = -1
        self._announced = False
        self._answered: tuple[int, bytes] | None = None  # (tick, contribution bytes) of the last answer
        self._refreshing = False
        self.steps = 0

    # -- bus callbacks -----------------------------------------------------------------
    def _remember(self, key: Key, msg: Any) -> None:
        hist, order = self._history[key.name], self._order[key.name]
        if msg.tick in hist:
            return
        hist[msg.tick] = msg
        order.append(msg.tick)
        while len(order) > HISTORY:
            hist.pop(order.popleft(), None)

    def _believed(self, key: Key, writer: str) -> bool:
        """Whether ``writer`` may write ``key`` (bus/keys.py); if not, the value is refused and recorded."""
        if key.may_write(writer):
            return True
        self.bus.reject(DecodeError(key.name, f"a value written by {key.writer}", f"one written by {writer}", writer))
        return False

    def _on_state(self, key: Key, msg: Any, writer: str) -> None:
        if not self._believed(key, writer):  # only the sim writes the blackboard: a forgery would poison a snapshot
            return
        with self._lock:
            self._remember(key, msg)
            self._drain()

    def _on_tick(self, key: Key, tick: m.Tick, writer: str, joining: bool = False) -> None:
        with self._lock:
            refused = windows.tick_refusal(tick.tick, self._last_tick, writer)
            if refused is None:
                self._take_tick(tick)
        if refused is not None and not joining:  # the late-join query may return a tick older than one received
            self.bus.reject(DecodeError(key.name, *refused, writer))

    def _take_tick(self, tick: m.Tick) -> None:
        """A tick from the sim, inside the window (lock held)."""
        if tick.tick == self._last_tick:  # the master's resend of a stalled tick, or the late-join query's copy
            self._resend(tick.tick)
            return
        self._last_tick = tick.tick
        if not self._announced:
            self._announce(tick.tick)
        if tick.stop:
            self._done.set()
            return
        if self.name in tick.due:
            self._pending.append(tick)
            self._drain()

    # -- stepping ------------------------------------------------------------------------
    def _snapshot(self, tick: m.Tick) -> Snapshot | None:
        return snapshot_at(tick, self.name, self._reads, self._history)

    def _drain(self) -> None:
        while self._pending:
            snapshot = self._snapshot(self._pending[0])
            if snapshot is None:
                return
            self._pending.popleft()
            msg = compute(self.agent, self.name, snapshot)
            self._answered = (msg.tick, self.bus.put(keys.CONTRIBUTION(self.name), msg, express=True))
            self.steps += 1

    def _resend(self, t: int) -> None:
        """Tick ``t`` came again (lock held): answer it again, or fetch the state it waits for."""
        if self._answered is not None and self._answered[0] == t:
            self.bus.put_raw(keys.CONTRIBUTION(self.name), self._answered[1], express=True)  # the master keeps one per tick
        elif self._pending and not self._refreshing:
            self._refreshing = True
            threading.Thread(target=self._refresh, name=f"{self.name}-refresh", daemon=True).start()

    def _refresh(self) -> None:
        """Query the latest state (a zenoh query cannot block a callback) and step what it completes."""
        try:
            latest = self.bus.query_latest(names=[k.name for k in self._reads])
            with self._lock:
                self._remember_latest(latest)
                self._drain()
        finally:
            self._refreshing = False

    def _remember_latest(self, latest: Mapping[str, tuple[bytes, str]]) -> None:
        """Keep the queried values of the keys this agent reads (lock held); a bad one is rejected."""
        wanted = {k.name: k for k in self._reads}
        for name, (payload, writer) in latest.items():
            key = wanted.get(name)
            if key is None:
                continue
            if not self._believed(key, writer):  # a foreign store's answer: never part of a snapshot
                continue
            try:
                self._remember(key, codec.decode(key, payload, writer))
            except DecodeError as exc:
                self.bus.reject(exc)

    # -- life cycle --------------------------------------------------------------------------
    def _late_join(self) -> None:
        latest = self.bus.query_latest(names=[*(k.name for k in self._reads), keys.TICK.name])
        tick_payload = latest.pop(keys.TICK.name, None)
        with self._lock:
            self._remember_latest(latest)
        if tick_payload is not None:
            try:
                tick = codec.decode(keys.TICK, tick_payload[0], tick_payload[1])
            except DecodeError as exc:
                self.bus.reject(exc)
            else:
                self._on_tick(keys.TICK, tick, tick_payload[1], joining=True)

    def start(self) -> None:
        for key in self._reads:
            self.bus.subscribe(key, self._on_state)
        self.bus.subscribe(keys.TICK, self._on_tick)
        self._late_join()
        self.bus.declare_alive()

    def _announce(self, tick: int) -> None:
        """Publish what this agent reads and writes (once, at the first tick it sees,
        when the recorder is known to listen)."""
        self._announced = True
        self.bus.put(
            keys.AGENT_INFO(self.name),
            m.AgentInfo(
                tick=tick,
                agent=self.name,
                kind=self.kind,
                reads=[k.name for k in self.agent.reads],
                writes=[k.name for k in self.agent.writes],
            ),
        )

    def wait(self, timeout_s: float | None = None) -> bool:
        """Block until the run's stop tick; False if ``timeout_s`` passed first."""
        return self._done.wait(timeout_s)

    def stop(self) -> None:
        self._done.set()
