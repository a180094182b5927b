"""A stalled tick sent again, at the agent runner and the device bridge (no bus): each answers it
with the same bytes, or fetches the state its snapshot still lacks.

    master ──Tick(t) again──▶ AgentRunner ──same Contribution bytes──▶ master (kept once)
                                          └─query latest state──▶ step ──▶ Contribution(t)
"""

from __future__ import annotations

from ardoise.agents.base import Contribution, Snapshot
from ardoise.agents.runner import AgentRunner
from ardoise.bus import codec, keys
from ardoise.bus import messages as m
from ardoise.devices.bridge import DeviceBridge
from tests.integration.conftest import wait_for


class FakeBus:
    """What a runner or bridge uses of ``Bus``; ``latest`` is what the master's store would answer."""

    run = "unit"

    def __init__(self) -> None:
        self.sent: list[tuple[str, bytes]] = []
        self.latest: dict[str, bytes] = {}
        self.queries: list[list[str]] = []
        self.rejected: list[str] = []

    def put(self, key: keys.Key, msg: m.Message, express: bool = False) -> bytes:
        payload = codec.encode(msg)
        self.sent.append((key.name, payload))
        return payload

    def put_raw(self, key: keys.Key, payload: bytes, express: bool = False) -> None:
        self.sent.append((key.name, payload))

    def query_latest(self, timeout_s: float = 2.0, names=None):  # type: ignore[no-untyped-def]
        self.queries.append(list(names or []))
        return {n: (self.latest[n], "sim") for n in names or [] if n in self.latest}

    def reject(self, exc: Exception) -> None:
        self.rejected.append(str(exc))

    def contributions(self, agent: str) -> list[bytes]:
        return [p for k, p in self.sent if k == keys.CONTRIBUTION(agent).name]


class Mover:
    """Moves the leader by the tick number, from the poses it reads."""

    reads = (keys.POSES,)
    writes = (keys.LEADER_MOTION,)

    def step(self, snapshot: Snapshot) -> Contribution:
        assert snapshot[keys.POSES].tick == snapshot.tick
        return Contribution({keys.LEADER_MOTION: m.Motion(translation=(float(snapshot.tick), 0.0, 0.0))})


def poses(t: int) -> m.Poses:
    return m.Poses(tick=t, poses={"body": m.Pose((0.0, 0.0, float(t)))})


def tick(t: int) -> m.Tick:
    return m.Tick(tick=t, sim_time_ns=t * 10_000_000, due=["mover"], versions={keys.POSES.name: t})


def test_a_tick_answered_and_sent_again_gets_the_same_bytes_again() -> None:
    bus = FakeBus()
    runner = AgentRunner(bus, "mover", Mover())  # type: ignore[arg-type]
    runner._on_state(keys.POSES, poses(3), "sim")
    runner._on_tick(keys.TICK, tick(3), "sim")
    first = bus.contributions("mover")
    assert len(first) == 1 and codec.decode(keys.CONTRIBUTION("mover"), first[0]).tick == 3
    runner._on_tick(keys.TICK, tick(3), "sim")  # the master's resend: the answer was lost in flight
    assert bus.contributions("mover") == first * 2
    assert runner.steps == 1  # not stepped again: the same bytes
    assert bus.rejected == []
    runner._on_tick(keys.TICK, tick(2), "sim")  # an older tick: a copy, refused and recorded
    assert bus.contributions("mover") == first * 2
    assert bus.rejected == ["on tick from sim: expected tick 3 or later (the last one seen), got tick 2 (an old copy)"]


def test_a_tick_sent_again_whose_state_was_lost_fetches_it_and_answers() -> None:
    bus = FakeBus()
    runner = AgentRunner(bus, "mover", Mover())  # type: ignore[arg-type]
    runner._on_tick(keys.TICK, tick(5), "sim")  # world/poses@5 was lost in the outage
    assert bus.contributions("mover") == [] and bus.queries == []
    bus.latest[keys.POSES.name] = codec.encode(poses(5))
    runner._on_tick(keys.TICK, tick(5), "sim")  # sent again: the runner asks the master's store
    wait_for(lambda: bus.contributions("mover"), 5.0, "the contribution of tick 5")
    assert keys.POSES.name in bus.queries[0]
    msg = codec.decode(keys.CONTRIBUTION("mover"), bus.contributions("mover")[0])
    assert msg.tick == 5 and msg.deltas["motion/leader"].translation == (5.0, 0.0, 0.0)


class Player:
    """A lockstep player: one sample per tick, the same for the same tick."""

    def for_tick(self, device: str, t: int, sim_time_ns: int) -> m.DeviceSample:
        return m.DeviceSample(tick=t, device=device, seq=t + 1, device_time_ns=sim_time_ns, received_ns=0, translation=(0.1 * t, 0.0, 0.0), rotation=(0.0, 0.0, 0.0))


def test_a_lockstep_device_answers_a_tick_sent_again_with_the_same_sample() -> None:
    bus = FakeBus()
    bridge = DeviceBridge(bus, "spacemouse", Player(), lockstep=True)  # type: ignore[arg-type]
    bridge._on_tick(keys.TICK, tick(4), "sim")
    bridge._on_tick(keys.TICK, tick(4), "sim")
    samples = [p for k, p in bus.sent if k == keys.DEVICE("spacemouse").name]
    assert len(samples) == 2 and samples[0] == samples[1]
    assert bridge.published == 1


def test_a_foreign_store_answer_is_refused_not_remembered() -> None:
    """A late join's or a refresh's answer from a writer that is not the key's (a foreign queryable) never enters a snapshot."""

    class ForgedStore(FakeBus):
        def query_latest(self, timeout_s: float = 2.0, names=None):  # type: ignore[no-untyped-def]  # FakeBus's signature
            self.queries.append(list(names or []))
            return {n: (self.latest[n], "sim (unauthenticated)") for n in names or [] if n in self.latest}

    bus = ForgedStore()
    runner = AgentRunner(bus, "mover", Mover())  # type: ignore[arg-type]
    runner._on_tick(keys.TICK, tick(5), "sim")  # world/poses@5 not here yet
    bus.latest[keys.POSES.name] = codec.encode(poses(5))
    runner._refresh()
    assert bus.contributions("mover") == []
    assert bus.rejected == ["on world/poses from sim (unauthenticated): expected a value written by sim, got one written by sim (unauthenticated)"]
