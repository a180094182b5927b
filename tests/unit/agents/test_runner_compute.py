"""agents/runner.compute: one step turned into a bus Contribution, failures included (no bus)."""

from __future__ import annotations

import math

import pytest

from ardoise.agents.base import Contribution, Snapshot
from ardoise.agents.runner import compute
from ardoise.bus import codec, keys
from ardoise.bus import messages as m

TICK = 41


class Scripted:
    """An agent whose step runs ``behaviour``."""

    reads: tuple = ()
    writes = (keys.LEADER_MOTION,)

    def __init__(self, behaviour) -> None:  # type: ignore[no-untyped-def]
        self.behaviour = behaviour

    def step(self, snapshot: Snapshot):  # type: ignore[no-untyped-def]
        return self.behaviour()


def run(behaviour, name: str = "scripted") -> m.Contribution:  # type: ignore[no-untyped-def]
    return compute(Scripted(behaviour), name, Snapshot(TICK, {}))


def assert_valid_answer(msg: m.Contribution, name: str = "scripted") -> None:
    """The message is a well-formed Contribution of ``name`` for TICK that the bus codec accepts."""
    assert (msg.tick, msg.agent) == (TICK, name)
    assert codec.decode(keys.CONTRIBUTION(name), codec.encode(msg)) == msg


def boom() -> Contribution:
    raise RuntimeError("boom at the wall")


@pytest.fixture(autouse=True)
def quiet_runner_log(caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level("CRITICAL", logger="ardoise.agents.runner")


def test_good_step_becomes_the_bus_message() -> None:
    """A good step gives the Contribution of that agent at the snapshot's tick, no error."""
    msg = run(lambda: Contribution({keys.LEADER_MOTION: m.Motion(translation=(0.5, 0.0, 0.0))}))
    assert msg == m.Contribution(tick=TICK, agent="scripted", deltas={"motion/leader": m.Motion(translation=(0.5, 0.0, 0.0))})


def test_raising_step_yields_an_empty_contribution_naming_the_exception() -> None:
    """A step that raises answers with no deltas and an error naming the exception and its text."""
    msg = run(boom)
    assert msg.deltas == {}
    assert msg.error == "RuntimeError: boom at the wall"
    assert_valid_answer(msg)


def test_undeclared_write_yields_an_error() -> None:
    """Writing a key not in ``writes`` answers with no deltas and an error saying it was not declared."""
    msg = run(lambda: Contribution({keys.MOTION("box"): m.Motion()}))
    assert msg.deltas == {}
    assert "did not declare" in msg.error
    assert msg.error == "UndeclaredWrite: agent scripted wrote motion/box, which it did not declare; declared writes: motion/leader"
    assert_valid_answer(msg)


def test_nan_motion_yields_an_error() -> None:
    """A NaN in a Motion is refused by Motion itself; the answer is an empty, valid Contribution with the error."""
    msg = run(lambda: Contribution({keys.LEADER_MOTION: m.Motion(translation=(math.nan, 0.0, 0.0))}))
    assert msg.deltas == {}
    assert msg.error == "ValueError: translation must be finite, got (nan, 0.0, 0.0)"
    assert_valid_answer(msg)


def test_step_returning_something_else_yields_an_error() -> None:
    """A step that does not return a Contribution answers with an error naming what it returned."""
    msg = run(lambda: {keys.LEADER_MOTION: m.Motion()})
    assert msg.error == "TypeError: step must return a Contribution, got dict"
    assert_valid_answer(msg)


def test_wrong_value_type_yields_an_error() -> None:
    """A value that is not the key's type answers with an error naming both types."""
    msg = run(lambda: Contribution({keys.LEADER_MOTION: m.Pose(position=(0.0, 0.0, 0.0))}))
    assert msg.error == "TypeError: agent scripted wrote Pose on motion/leader, expected Motion"


def test_long_error_text_is_cut() -> None:
    """The error text is cut to 1000 characters."""

    def long() -> Contribution:
        raise ValueError("x" * 5000)

    msg = run(long)
    assert len(msg.error) == 1000 and msg.error.startswith("ValueError: xxx")


def test_failure_is_logged_with_agent_and_tick(caplog: pytest.LogCaptureFixture) -> None:
    """A failed step is logged as an error naming the agent and the tick."""
    caplog.set_level("ERROR", logger="ardoise.agents.runner")
    run(boom, name="pusher")
    assert [r.getMessage() for r in caplog.records] == [f"agent pusher failed at tick {TICK}: RuntimeError: boom at the wall"]
