"""The robot IK agent on hand-built snapshots, and reaching in a world.

    world/joints + scene target ──▶ RobotIK ──joints/robot (q_1..q_6)──▶ world (clamped)
"""

from __future__ import annotations

import numpy as np

from ardoise.agents.base import Snapshot
from ardoise.agents.robot_ik import RobotIK
from ardoise.bus import keys
from ardoise.bus import messages as m
from ardoise.bus.tick import combine
from ardoise.sim.world import World

CONTROL = m.ControlState(tick=0, delta_pos=0.01, delta_or=0.02, agents={"ik": m.AgentControl()})


def scene(target: tuple[float, float, float]) -> m.Scene:
    robot = m.Body(name="robot", shape=m.Articulated(model="mobile_manipulator"), pose=m.Pose((0.0, 0.0, 0.0)), static=False)
    return m.Scene(tick=0, name="reach", leader="robot", bodies=[robot], target=m.Target(pose=m.Pose(target)))


def run(target: tuple[float, float, float], ticks: int) -> tuple[World, RobotIK, float]:
    sc = scene(target)
    world, agent = World(sc), RobotIK()
    for t in range(ticks):
        snap = Snapshot(t, {keys.SCENE: sc, keys.JOINTS: world.joints(t), keys.CONTROL: CONTROL}, CONTROL)
        world.apply(combine([agent.step(snap).to_message("ik", t)], CONTROL))
    q = np.asarray(world.joints(ticks).positions["robot"])
    return world, agent, float(np.linalg.norm(agent.error(q, np.asarray(target))))


def test_a_reachable_point_is_reached() -> None:
    """A point 30 cm from the neutral camera position is reached within 5 mm, the base unmoved."""
    world, _agent, err = run((0.5, 0.3, 0.6), 400)
    assert err < 5e-3
    assert world.pose("robot").position == (0.0, 0.0, 0.0)


def test_the_first_request_points_toward_the_target() -> None:
    """The first joint step moves the camera toward the target (the error shrinks)."""
    sc = scene((0.5, 0.3, 0.6))
    world, agent = World(sc), RobotIK()
    q0 = np.asarray(world.joints(0).positions["robot"])
    e0 = np.linalg.norm(agent.error(q0, np.array([0.5, 0.3, 0.6])))
    snap = Snapshot(0, {keys.SCENE: sc, keys.JOINTS: world.joints(0), keys.CONTROL: CONTROL}, CONTROL)
    world.apply(combine([agent.step(snap).to_message("ik", 0)], CONTROL))
    q1 = np.asarray(world.joints(1).positions["robot"])
    assert np.linalg.norm(agent.error(q1, np.array([0.5, 0.3, 0.6]))) < e0


def test_an_unreachable_point_stays_within_limits() -> None:
    """A point 5 m away: the arm stretches toward it, every joint within its limits, nothing NaN."""
    world, agent, err = run((5.0, 0.0, 0.8), 400)
    q = np.asarray(world.joints(400).positions["robot"])
    arm = agent.arm
    assert np.isfinite(q).all() and err > 3.0
    assert (q[arm] >= agent.model.lower[arm] - 1e-12).all() and (q[arm] <= agent.model.upper[arm] + 1e-12).all()
