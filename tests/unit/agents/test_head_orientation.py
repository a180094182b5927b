"""The head orientation agent on hand-built snapshots, and driving the manikin's head in a world.

world/joints + scene target ──▶ HeadOrientation ──joints/manikin (α_b, β_b, θ_b)──▶ world (clamped)
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ardoise.agents.base import Snapshot
from ardoise.agents.head_orientation import HeadOrientation
from ardoise.bus import keys
from ardoise.bus import messages as m
from ardoise.sim.tick import combine
from ardoise.sim.world import World

CONTROL = m.ControlState(tick=0, delta_pos=0.01, delta_or=0.02, agents={"head": m.AgentControl()})


def scene(target: tuple[float, float, float]) -> m.Scene:
    manikin = m.Body(name="manikin", shape=m.Articulated(model="manikin"), pose=m.Pose((0.0, 0.0, 0.0)), static=False)
    return m.Scene(tick=0, name="look", leader="manikin", bodies=[manikin], target=m.Target(pose=m.Pose(target)))


def snapshot(world: World, sc: m.Scene, tick: int = 0) -> Snapshot:
    values = {keys.SCENE: sc, keys.JOINTS: world.joints(tick), keys.CONTROL: CONTROL}
    return Snapshot(tick, values, CONTROL)


def request(target: tuple[float, float, float]) -> dict[str, float]:
    sc = scene(target)
    agent = HeadOrientation()
    c = agent.step(snapshot(World(sc), sc))
    return dict(c[keys.JOINT_MOTION("manikin")].deltas)


def test_a_target_to_the_left_turns_the_head_left() -> None:
    """A target at eye height to the manikin's left asks for positive axial rotation θ_b and little flexion."""
    agent = HeadOrientation()
    alpha, beta, theta = agent.names
    d = request((1.0, 1.0, 1.66))
    assert d[theta] > 0.5 and abs(d[alpha]) < 0.1 * d[theta] and d[beta] == 0.0


def test_a_target_below_flexes_the_head() -> None:
    """A target on the floor in front asks for flexion (α_b > 0, chin down) and no rotation."""
    agent = HeadOrientation()
    alpha, _beta, theta = agent.names
    d = request((1.0, 0.0, 0.0))
    assert d[alpha] > 0.5 and abs(d[theta]) < 1e-6


def test_looking_at_a_target_in_front_asks_nothing() -> None:
    """When the vision axis already points at the target, the request is zero."""
    d = request((3.0, 0.0, 1.659))
    assert max(abs(v) for v in d.values()) < 1e-6


def test_the_head_converges_on_a_target_within_reach() -> None:
    """Stepped through the world, the vision axis ends within 1° of a target 40° to the left and 20° down."""
    target = (2.0 * math.cos(math.radians(40)), 2.0 * math.sin(math.radians(40)), 1.659 - 2.0 * math.tan(math.radians(20)))
    sc = scene(target)
    world, agent = World(sc), HeadOrientation()
    for t in range(300):
        world.apply(combine([agent.step(snapshot(world, sc, t)).to_message("head", t)], CONTROL))
    q = np.asarray(world.joints(300).positions["manikin"])
    _e, angle = agent.look_error(q, np.asarray(target))
    assert math.degrees(angle) < 1.0


def test_a_target_behind_stops_at_the_ergonomic_limit() -> None:
    """A target behind and to the left turns the head to its 70° axial limit, no further."""
    sc = scene((-1.0, 0.3, 1.66))
    world, agent = World(sc), HeadOrientation()
    for t in range(300):
        world.apply(combine([agent.step(snapshot(world, sc, t)).to_message("head", t)], CONTROL))
    q = world.joints(300).positions["manikin"]
    assert q[agent.head.start + 2] == pytest.approx(math.radians(70))


def test_no_joints_on_the_blackboard_means_no_request() -> None:
    """Without the manikin's joints (not yet published) the agent asks nothing."""
    sc = scene((1.0, 0.0, 1.0))
    assert len(HeadOrientation().step(Snapshot(0, {keys.SCENE: sc, keys.CONTROL: CONTROL}, CONTROL))) == 0


def test_the_robot_camera_turns_toward_the_target_with_its_wrist() -> None:
    """On the mobile manipulator the agent turns wrist_1 and wrist_2 (tilt, pan) and the camera axis
    comes closer to the target (the robot has no `eye`: the shared `sight` is used)."""
    from ardoise.agents.base import Snapshot
    from ardoise.bus import keys
    from ardoise.bus import messages as m
    from ardoise.sim.model.models import build
    from tests.unit.builders import DELTA_OR, control

    robot = build("mobile_manipulator")
    agent = HeadOrientation(body="robot", model="mobile_manipulator")
    q = robot.neutral()
    cam = robot.sight(q)
    target = cam.position + np.array([1.0, 0.6, 0.4])  # ahead, to the left and up
    sc = m.Scene(
        tick=0,
        name="r",
        leader="robot",
        bodies=[m.Body(name="robot", shape=m.Articulated(model="mobile_manipulator"), pose=m.Pose((0.0, 0.0, 0.0)), static=False)],
        target=m.Target(pose=m.Pose(tuple(target.tolist()))),
    )
    _e, before = agent.look_error(q, target)
    for tick in range(200):
        snap = Snapshot(tick, {keys.SCENE: sc, keys.JOINTS: m.Joints(tick=tick, positions={"robot": q.tolist()}), keys.CONTROL: control(tick)}, control(tick))
        deltas = agent.step(snap)[keys.JOINT_MOTION("robot")].deltas
        assert set(deltas) == {"wrist_1_joint", "wrist_2_joint", "wrist_3_joint"}
        step = np.array([deltas[n] for n in ("wrist_1_joint", "wrist_2_joint", "wrist_3_joint")])
        step = step / max(1.0, float(np.linalg.norm(step)))  # the master's clip
        q[robot.wrist_index] += step * DELTA_OR
        q = robot.clamp(q)
    _e, after = agent.look_error(q, target)
    assert after < 0.1 * before and after < np.radians(2)
