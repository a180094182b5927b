"""The master agent without a bus: a fake bus answers each tick at once, in an order the test picks.

    Master ──Tick──▶ FakeBus ──contributions (any order)──▶ Master._on_contribution
"""

from __future__ import annotations

import random
import threading

import msgspec
import pytest

from ardoise.bus import codec, keys
from ardoise.bus import messages as m
from ardoise.sim.master import Master, MasterConfig
from ardoise.sim.world import World

SCENE = m.Scene(
    tick=0,
    name="unit",
    leader="body",
    bodies=[m.Body(name="body", shape=m.Sphere(radius=0.1), pose=m.Pose((0.0, 0.0, 0.0)), static=False)],
    target=m.Target(pose=m.Pose((10.0, 0.0, 0.0))),
)

PUSH = {"a": (0.9, 0.3, 0.0), "b": (3e-7, 1.0, 0.2), "c": (-0.9, 0.2, 1.0)}  # sums that floating point makes order-dependent


class FakeBus:
    """Records what the master publishes; answers each tick with the due agents' contributions."""

    run = "unit"
    process = "sim"
    rejections = 0

    class session:  # noqa: N801 - mimics zenoh.Session's one method the Store needs
        @staticmethod
        def declare_queryable(*args: object, **kwargs: object) -> None:
            return None

    def __init__(self, order: str = "forward", seed: int = 0) -> None:
        self.master: Master | None = None
        self.order = order
        self.rng = random.Random(seed)
        self.published: list[tuple[str, bytes]] = []
        self.rejected: list[str] = []

    def _publish(self, key: keys.Key, payload: bytes) -> None:
        self.published.append((key.name, payload))
        if key is keys.JOURNAL and self.master is not None:  # the recorder: has it all (acknowledged as it would be)
            self.master._ack = max(self.master._ack, codec.decode(keys.JOURNAL, payload).tick)
        if key is keys.TICK and self.master is not None:
            tick = codec.decode(keys.TICK, payload)
            due = list(tick.due)
            if self.order == "reverse":
                due.reverse()
            elif self.order == "shuffle":
                self.rng.shuffle(due)
            for agent in due:
                c = m.Contribution(tick=tick.tick, agent=agent, deltas={"motion/leader": m.Motion(translation=PUSH[agent])})
                self.master._on_contribution(keys.CONTRIBUTION(agent), c, agent, codec.encode(c))

    def put(self, key: keys.Key, msg: m.Message, express: bool = False) -> bytes:
        payload = codec.encode(msg)
        self._publish(key, payload)
        return payload

    def put_raw(self, key: keys.Key, payload: bytes, express: bool = False) -> None:
        self._publish(key, payload)

    def reject(self, exc: Exception) -> None:
        self.rejected.append(str(exc))


def run_master(order: str, ticks: int = 30, seed: int = 0, rates: dict[str, int] | None = None) -> FakeBus:
    rates = rates or {"a": 1, "b": 2, "c": 3}
    bus = FakeBus(order, seed)
    cfg = MasterConfig(max_ticks=ticks, agents=[(n, r, False) for n, r in rates.items()], stop_on_goal=False, delta_pos=0.01, recorder=True)
    master = Master(bus, cfg, World(SCENE))  # type: ignore[arg-type]
    bus.master = master
    master.run()
    return bus


def world_bytes(bus: FakeBus) -> list[bytes]:
    return [p for k, p in bus.published if k in ("world/poses", "tick", "tick/journal")]


def test_application_order_never_depends_on_arrival_order() -> None:
    """Contributions arriving in reverse or shuffled order give the same ticks, ledgers and poses, byte for byte."""
    reference = world_bytes(run_master("forward"))
    assert world_bytes(run_master("reverse")) == reference
    for seed in range(5):
        assert world_bytes(run_master("shuffle", seed=seed)) == reference


def test_ledger_lists_contributions_in_launch_order() -> None:
    """Each Tick's ledger follows the launch file's order, whatever the arrival order."""
    bus = run_master("reverse", ticks=7)
    ticks = [codec.decode(keys.TICK, p) for k, p in bus.published if k == "tick"]
    assert [a.agent for a in ticks[1].applied] == ["a", "b", "c"]  # tick 0: all due
    assert [a.agent for a in ticks[2].applied] == ["a"]  # tick 1: only a (rate 1)
    assert [a.agent for a in ticks[3].applied] == ["a", "b"]  # tick 2: a and b (rate 2)


def test_journal_holds_every_tick_and_ledger_once_in_order() -> None:
    """The recorder's journal carries the exact tick bytes published and each step's ledger, in order, a few ticks per message."""
    bus = run_master("shuffle", ticks=20)
    journals = [codec.decode(keys.JOURNAL, p) for k, p in bus.published if k == "tick/journal"]
    assert 2 <= len(journals) < 20  # batched: fewer messages than ticks
    entries = [(topic, bytes(raw)) for j in journals for topic, raw in j.entries]
    assert [p for t, p in entries if t == "tick"] == [p for k, p in bus.published if k == "tick"]
    assert [t for t, _ in entries] == ["tick", *["tick/ledger", "tick"] * 20]  # tick 0, then each step's ledger and the next tick
    ledgers = [codec.decode(keys.LEDGER, p) for t, p in entries if t == "tick/ledger"]
    assert [lg.tick for lg in ledgers] == list(range(20))
    first = [codec.decode(keys.CONTRIBUTION("a"), bytes(r)).agent for r in ledgers[0].contributions]
    assert first == ["a", "b", "c"]  # launch order, whatever the arrival order
    assert journals[-1].tick == 20  # flushed at the stop tick


def test_rates_are_periods_in_ticks() -> None:
    """An agent with rate λ is due on the ticks t with t % λ == 0."""
    bus = run_master("forward", ticks=7)
    due = [codec.decode(keys.TICK, p).due for k, p in bus.published if k == "tick"]
    assert due[:7] == [["a", "b", "c"], ["a"], ["a", "b"], ["a", "c"], ["a", "b"], ["a"], ["a", "b", "c"]]
    assert due[7] == []  # the stop tick


def test_contributions_are_normalised_by_delta_pos() -> None:
    """A request of norm > 1 moves the body by exactly Δ_pos."""
    bus = run_master("forward", ticks=1, rates={"b": 1})  # b asks for a norm of 1.02
    poses = [codec.decode(keys.POSES, p) for k, p in bus.published if k == "world/poses"]
    x, y, z = poses[-1].poses["body"].position
    assert (x * x + y * y + z * z) ** 0.5 == pytest.approx(0.01)


def test_foreign_and_stale_inputs_are_rejected() -> None:
    """A contribution written by someone else, one for an unknown agent, and a device sample out of sequence are rejected."""
    bus = FakeBus()
    cfg = MasterConfig(max_ticks=3, agents=[("a", 1, False)], devices=[("dev", False)], stop_on_goal=False)
    master = Master(bus, cfg, World(SCENE))  # type: ignore[arg-type]
    c = m.Contribution(tick=0, agent="a")
    master._on_contribution(keys.CONTRIBUTION("a"), c, "intruder", codec.encode(c))
    z = m.Contribution(tick=0, agent="z")
    master._on_contribution(keys.CONTRIBUTION("z"), z, "z", codec.encode(z))
    s = m.DeviceSample(tick=0, device="dev", seq=5, device_time_ns=0, received_ns=0, translation=(0.0, 0.0, 0.0), rotation=(0.0, 0.0, 0.0))
    master._on_device(keys.DEVICE("dev"), s, "dev")
    master._on_device(keys.DEVICE("dev"), msgspec.structs.replace(s, seq=4), "dev")
    text = " | ".join(bus.rejected)
    assert "expected a contribution written by a, got agent='a' written by 'intruder'" in text
    assert "one for agent 'z'" in text
    assert "expected seq > 5 (strictly increasing), got seq 4" in text
    assert len(bus.rejected) == 3


class MemoBus(FakeBus):
    """Answers each tick with a contribution whose memo counts the ticks it has seen."""

    def _publish(self, key: keys.Key, payload: bytes) -> None:
        self.published.append((key.name, payload))
        if key is keys.TICK and self.master is not None:
            tick = codec.decode(keys.TICK, payload)
            for agent in tick.due:
                c = m.Contribution(tick=tick.tick, agent=agent, memo={"seen": float(tick.tick)})
                self.master._on_contribution(keys.CONTRIBUTION(agent), c, agent, codec.encode(c))


def test_an_agent_memo_goes_on_the_blackboard_at_the_next_tick() -> None:
    """A contribution's memo becomes agent/<name>/memo, versioned at the tick after it was applied."""
    bus = MemoBus()
    cfg = MasterConfig(max_ticks=5, agents=[("a", 1, False)], stop_on_goal=False)
    master = Master(bus, cfg, World(SCENE))  # type: ignore[arg-type]
    bus.master = master
    master.run()
    memos = [codec.decode(keys.AGENT_MEMO("a"), p) for k, p in bus.published if k == "agent/a/memo"]
    assert [(x.tick, x.values["seen"]) for x in memos] == [(t, float(t - 1)) for t in range(1, 6)]
    ticks = [codec.decode(keys.TICK, p) for k, p in bus.published if k == "tick"]
    assert "agent/a/memo" not in ticks[0].versions and ticks[3].versions["agent/a/memo"] == 3


class LossyBus(FakeBus):
    """An outage past zenoh's lease: the answers to tick ``lose_tick`` and journal ``lose_journal`` (and
    the acknowledgements after it) are lost in flight; the master's resends after its stall deadline
    get them through, as the agents and the recorder answer what comes again."""

    def __init__(self, lose_tick: int, lose_journal: int) -> None:
        super().__init__()
        self.lose_tick, self.lose_journal = lose_tick, lose_journal
        self.ticks_seen: dict[int, int] = {}
        self.journals: dict[int, m.Journal] = {}  # what the recorder has, by seq
        self.acking = True

    def _publish(self, key: keys.Key, payload: bytes) -> None:
        self.published.append((key.name, payload))
        master = self.master
        if master is None:
            return
        if key is keys.JOURNAL:
            j = codec.decode(keys.JOURNAL, payload)
            again = j.seq in self.journals
            if j.seq == self.lose_journal and not again:
                self.acking = False  # lost: the recorder holds every later one, unacknowledged
                self.journals[j.seq] = j
                return
            self.journals[j.seq] = j
            if again and j.seq == self.lose_journal:
                self.acking = True
            if self.acking:
                ack = m.RecorderAck(tick=max(x.tick for x in self.journals.values()))
                threading.Thread(target=master._on_ack, args=(keys.RECORDER_ACK, ack, "recorder")).start()
        if key is keys.TICK:
            tick = codec.decode(keys.TICK, payload)
            n = self.ticks_seen[tick.tick] = self.ticks_seen.get(tick.tick, 0) + 1
            if tick.tick == self.lose_tick and n == 1:
                return  # the answers are lost in flight
            for agent in tick.due:
                c = m.Contribution(tick=tick.tick, agent=agent, deltas={"motion/leader": m.Motion(translation=PUSH[agent])})
                master._on_contribution(keys.CONTRIBUTION(agent), c, agent, codec.encode(c))
            if tick.tick == self.lose_tick + 1 and n == 1:  # a late copy of an answer already applied
                c = m.Contribution(tick=self.lose_tick, agent="a", deltas={"motion/leader": m.Motion(translation=PUSH["a"])})
                master._on_contribution(keys.CONTRIBUTION("a"), c, "a", codec.encode(c))


def _protocol(bus: FakeBus) -> tuple[list[bytes], list[tuple[str, bytes]], list[bytes]]:
    """The ticks, the journals' entries (each journal once) and the poses: what a recording holds."""
    ticks = list(dict.fromkeys(p for k, p in bus.published if k == "tick"))
    journals = {j.seq: j for j in (codec.decode(keys.JOURNAL, p) for k, p in bus.published if k == "tick/journal")}
    entries = [(t, bytes(raw)) for seq in sorted(journals) for t, raw in journals[seq].entries]
    return ticks, entries, [p for k, p in bus.published if k == "world/poses"]


def test_a_stalled_tick_and_unacknowledged_journals_are_sent_again_and_the_run_is_unchanged() -> None:
    """Past the stall deadline the master sends the open tick and the journals the recorder has
    not acknowledged again (same bytes); answers that come twice, or after their tick closed, are
    applied once; the run's ticks, ledgers and poses are those of a run without the loss."""
    rates = {"a": 1, "b": 2, "c": 3}
    clean = run_master("forward", ticks=20, rates=rates)
    bus = LossyBus(lose_tick=7, lose_journal=1)
    cfg = MasterConfig(max_ticks=20, agents=[(n, r, False) for n, r in rates.items()], stop_on_goal=False, delta_pos=0.01, recorder=True, deadline_s=0.05, window=4)
    master = Master(bus, cfg, World(SCENE))  # type: ignore[arg-type]
    bus.master = master
    outcome = master.run()
    assert not master.aborted and outcome.ticks == 20
    assert bus.ticks_seen[7] >= 2  # tick 7 was sent again
    sent = [codec.decode(keys.JOURNAL, p).seq for k, p in bus.published if k == "tick/journal"]
    assert sent.count(1) >= 2  # and the lost journal
    stalls = [codec.decode(keys.STALL, p) for k, p in bus.published if k == "diag/stall"]
    assert {7} <= {s.tick for s in stalls}
    assert _protocol(bus) == _protocol(clean)
    assert master._inbox == {} and bus.rejected == []  # the late copy was dropped, not kept or rejected
