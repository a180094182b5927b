"""The Agent contract, checked on every built-in agent kind.

::

    snapshot of the agent's reads --step--> Contribution --to_message--> bus bytes
    (scene, poses, control, input/spacemouse)

The ball sits inside the repulsion's margin, off the target and rotated away
from it, and the device is deflected, so that every agent has something to say.
"""

from __future__ import annotations

import math

import pytest

from ardoise.agents.base import Snapshot
from ardoise.agents.registry import BUILTIN, build
from ardoise.bus import codec, keys
from ardoise.bus import messages as m
from ardoise.bus.keys import Key
from ardoise.sim.model.models import build as build_model
from tests.unit.builders import RADIUS, control, device_input, pose, poses, scene

PARAMS: dict[str, dict] = {"operator": {"device": "spacemouse"}}
TICK = 12
BALL = pose(0.5 + RADIUS + 0.01, 0.1, 0.0, q=(0.0, 0.0, math.sin(0.2), math.cos(0.2)))
BLACKBOARD: dict[Key, m.Message] = {
    keys.SCENE: scene(),
    keys.POSES: poses(TICK, BALL),
    keys.CONTROL: control(TICK),
    keys.INPUT("spacemouse"): device_input(TICK, "spacemouse", (0.5, -0.25, 0.0), (0.0, 0.0, 0.1)),
    keys.JOINTS: m.Joints(tick=TICK, positions={"manikin": [0.1] * build_model("manikin").nq, "robot": [0.1] * build_model("mobile_manipulator").nq}),
}


def snapshot_for(agent: object) -> Snapshot:
    """What the runner builds: exactly the agent's reads, with the control state if it reads it."""
    values = {key: BLACKBOARD[key] for key in agent.reads}  # type: ignore[attr-defined]
    return Snapshot(TICK, values, values.get(keys.CONTROL))


def encoded(snapshot: Snapshot) -> dict[str, bytes]:
    return {key.name: codec.encode(value) for key, value in snapshot.items()}


@pytest.mark.parametrize("kind", sorted(BUILTIN))
def test_agent_contract(kind: str) -> None:
    """Every built-in agent writes only declared keys, leaves its snapshot untouched and is a pure function of it."""
    agent = build(kind, PARAMS.get(kind, {}))
    snap = snapshot_for(agent)
    before = encoded(snap)

    first = agent.step(snap)
    first.check(kind, tuple(agent.writes))  # writes only declared keys, with the declared types
    assert encoded(snap) == before and snap.tick == TICK, "step changed its snapshot"

    again = codec.encode(agent.step(snap).to_message(kind, TICK))
    other = codec.encode(build(kind, PARAMS.get(kind, {})).step(snapshot_for(agent)).to_message(kind, TICK))
    once = codec.encode(first.to_message(kind, TICK))
    assert again == once, "same snapshot, different output"
    assert other == once, "a second instance gives a different output"
    if kind != "idle":
        assert len(first) > 0 or first.memo, "the contract snapshot should make every non-idle agent contribute"
