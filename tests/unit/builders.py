"""Hand-built blackboard values for unit tests: a ball (the leader) beside a wall.

::

    wall: a unit box at the origin (faces at x, y, z = ±0.5)
    ball: a sphere of radius 0.1, the leading body, centred at (x, y, z)
    target: a pose two metres along +x

No bus, no files: every value is a message of ``bus/messages.py``.
"""

from __future__ import annotations

from collections.abc import Mapping

from ardoise.agents.base import Snapshot
from ardoise.bus import keys
from ardoise.bus import messages as m
from ardoise.bus.keys import Key

IDENTITY = (0.0, 0.0, 0.0, 1.0)
RADIUS = 0.1  # of the ball [m]
DELTA_POS = 0.01  # [m]
DELTA_OR = 0.02  # [rad]


def pose(x: float = 0.0, y: float = 0.0, z: float = 0.0, q: tuple = IDENTITY) -> m.Pose:
    return m.Pose(position=(float(x), float(y), float(z)), orientation=tuple(float(c) for c in q))


def scene(ball: m.Pose | None = None, target: m.Pose | None = None, with_wall: bool = True) -> m.Scene:
    """The wall and the ball; the ball starts at ``ball`` (default: 1 m along +x)."""
    bodies = [m.Body(name="wall", shape=m.Box(size=(1.0, 1.0, 1.0)), pose=pose())] if with_wall else []
    bodies.append(m.Body(name="ball", shape=m.Sphere(radius=RADIUS), pose=ball or pose(1.0), static=False))
    return m.Scene(tick=0, name="ball-and-wall", leader="ball", bodies=bodies, target=m.Target(pose=target or pose(2.0)))


def poses(tick: int, ball: m.Pose) -> m.Poses:
    return m.Poses(tick=tick, poses={"ball": ball})


def control(tick: int = 0, agents: Mapping[str, m.AgentControl] | None = None, delta_pos: float = DELTA_POS, delta_or: float = DELTA_OR) -> m.ControlState:
    return m.ControlState(tick=tick, delta_pos=delta_pos, delta_or=delta_or, agents=dict(agents or {}))


def device_input(tick: int, device: str, translation: tuple, rotation: tuple = (0.0, 0.0, 0.0)) -> m.Input:
    sample = m.DeviceSample(tick=tick, device=device, seq=tick + 1, device_time_ns=1000 * tick, received_ns=2000 * tick, translation=translation, rotation=rotation)
    return m.Input(tick=tick, sample=sample)


def snapshot(tick: int, ball: m.Pose, target: m.Pose | None = None, extra: Mapping[Key, m.Message] | None = None) -> Snapshot:
    """A snapshot holding the scene, the ball's pose and the control state (and ``extra``)."""
    ctl = control(tick)
    values: dict[Key, m.Message] = {keys.SCENE: scene(target=target), keys.POSES: poses(tick, ball), keys.CONTROL: ctl}
    values.update(extra or {})
    return Snapshot(tick, values, ctl)
