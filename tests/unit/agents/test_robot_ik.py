"""The robot IK agent on hand-built snapshots, and reaching in a world.

world/joints + scene target ──▶ RobotIK ──joints/<body> (the joints it was given)──▶ world (clamped)
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ardoise.agents.base import Snapshot
from ardoise.agents.robot_ik import RobotIK
from ardoise.bus import keys
from ardoise.bus import messages as m
from ardoise.errors import InvalidParameter
from ardoise.sim.model.rotations import rpy_to_quat
from ardoise.sim.tick import combine
from ardoise.sim.world import World

CONTROL = m.ControlState(tick=0, delta_pos=0.01, delta_or=0.02, agents={"ik": m.AgentControl()})
RIGHT_ARM = ["right_shoulder_Z", "right_shoulder_X", "right_shoulder_Y", "right_elbow_Z", "right_elbow_Y"]
# The camera at the neutral posture, turned 30° down and 20° to the left: the frame's axes in the world.
TILTED = tuple(float(v) for v in rpy_to_quat(math.radians(-30.0), 0.0, math.radians(-70.0)))


def scene(target: tuple[float, float, float], orientation: tuple = (0.0, 0.0, 0.0, 1.0), model: str = "mobile_manipulator", name: str = "robot") -> m.Scene:
    body = m.Body(name=name, shape=m.Articulated(model=model), pose=m.Pose((0.0, 0.0, 0.0)), static=False)
    return m.Scene(tick=0, name="reach", leader=name, bodies=[body], target=m.Target(pose=m.Pose(target, orientation)))


def run(target: tuple[float, float, float], ticks: int, agent: RobotIK | None = None, orientation: tuple = (0.0, 0.0, 0.0, 1.0)) -> tuple[World, RobotIK, float]:
    agent = agent or RobotIK()
    sc = scene(target, orientation, agent.model_name, agent.body)
    world = World(sc)
    for t in range(ticks):
        snap = Snapshot(t, {keys.SCENE: sc, keys.JOINTS: world.joints(t), keys.CONTROL: CONTROL}, CONTROL)
        world.apply(combine([agent.step(snap).to_message("ik", t)], CONTROL))
    q = np.asarray(world.joints(ticks).positions[agent.body])
    return world, agent, float(np.linalg.norm(agent.error(q, np.asarray(target))))


def final_q(world: World, agent: RobotIK) -> np.ndarray:
    return np.asarray(world.joints(0).positions[agent.body])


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


def test_orientation_mode_aligns_the_frame_too() -> None:
    """With ``orientation`` the camera reaches the point within 5 mm and turns to the target's
    orientation (30° down, 20° aside) within 1°; position-only IK leaves most of that error."""
    target = (0.55, 0.2, 0.7)
    world, agent, err = run(target, 600, RobotIK(orientation=True), TILTED)
    angle = float(np.linalg.norm(agent.orientation_error(final_q(world, agent), TILTED)))
    assert err < 5e-3 and angle < math.radians(1.0)
    world, agent, _err = run(target, 600, RobotIK(), TILTED)
    assert np.linalg.norm(agent.orientation_error(final_q(world, agent), TILTED)) > math.radians(15.0)


def test_only_the_listed_joints_move() -> None:
    """IK on (pan, lift, elbow) asks for those joints only; the wrist and the base stay where they were."""
    agent = RobotIK(joints=["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint"])
    sc = scene((0.5, 0.3, 0.6))
    snap = Snapshot(0, {keys.SCENE: sc, keys.JOINTS: World(sc).joints(0), keys.CONTROL: CONTROL}, CONTROL)
    request = agent.step(snap)[keys.JOINT_MOTION("robot")]
    assert sorted(request.deltas) == ["elbow_joint", "shoulder_lift_joint", "shoulder_pan_joint"]
    world, _agent, err = run((0.5, 0.3, 0.6), 400, agent)
    q, q0 = final_q(world, agent), agent.model.neutral()
    assert err < 2e-2  # three joints place the flange near the point; the wrist cannot help
    assert np.array_equal(q[6:], q0[6:]) and np.array_equal(q[:3], q0[:3])
    assert not np.allclose(q[3:6], q0[3:6])


def test_a_manikin_hand_reaches_through_its_right_arm() -> None:
    """The same agent on the manikin (no arm_index): its right hand reaches a point 25 cm ahead
    within 5 mm, only the right arm's joints move."""
    agent = RobotIK(body="manikin", model="manikin", frame="right_hand", joints=RIGHT_ARM)
    world, _agent, err = run((0.25, -0.3, 1.0), 600, agent)
    q, q0 = final_q(world, agent), agent.model.neutral()
    moved = {agent.model.names[i] for i in np.flatnonzero(q != q0)}
    assert err < 5e-3
    assert moved and moved <= set(RIGHT_ARM)


def test_target_offset_stops_short_along_the_approach() -> None:
    """``target_offset_m`` 5 cm: the camera stops 5 cm from the point, on the line it came along;
    with ``orientation``, 5 cm back along the target orientation's y axis (the optical axis)."""
    target = (0.55, 0.2, 0.7)
    _world, _agent, err = run(target, 600, RobotIK(target_offset_m=0.05))
    assert abs(err - 0.05) < 5e-3
    world, agent, _err = run(target, 600, RobotIK(target_offset_m=0.05, orientation=True), TILTED)
    q = final_q(world, agent)
    goal = agent.goal_point(q, m.Pose(target, TILTED))
    assert np.linalg.norm(agent.error(q, goal)) < 5e-3
    assert abs(np.linalg.norm(goal - np.asarray(target)) - 0.05) < 1e-12


def angle_to(agent: RobotIK, q: np.ndarray, target: tuple[float, float, float]) -> float:
    """Angle between the frame's +y axis and the direction to ``target`` [rad]."""
    f = agent.model.frame_pose(q, agent.frame)
    u = np.asarray(target) - f.position
    return float(np.arccos(np.clip(u @ f.rotation[:, 1] / np.linalg.norm(u), -1.0, 1.0)))


def test_aim_on_the_wrist_turns_the_camera_onto_the_target() -> None:
    """``aim`` without the position task, on wrist_1 (pitch) and wrist_2 (pan): the optical axis
    turns onto a point up and to the left within 1°, and nothing else moves."""
    agent = RobotIK(aim=True, position_weight=0.0, joints=["wrist_1_joint", "wrist_2_joint"])
    target = (1.5, 0.6, 1.6)
    world, _agent, _err = run(target, 300, agent)
    q, q0 = final_q(world, agent), agent.model.neutral()
    assert angle_to(agent, q0, target) > math.radians(30.0)
    assert angle_to(agent, q, target) < math.radians(1.0)
    assert {agent.model.names[i] for i in np.flatnonzero(q != q0)} == {"wrist_1_joint", "wrist_2_joint"}


def test_aim_with_an_offset_stands_off_and_looks() -> None:
    """``aim`` with ``target_offset_m`` 30 cm through the whole arm: the camera ends 30 cm from the
    point (within 5 mm), looking at it (within 1°)."""
    agent = RobotIK(aim=True, target_offset_m=0.3)
    target = (0.8, 0.3, 1.0)
    world, _agent, err = run(target, 600, agent)
    assert abs(err - 0.3) < 5e-3
    assert angle_to(agent, final_q(world, agent), target) < math.radians(1.0)


def test_parameters_are_checked_where_they_enter() -> None:
    """A joint the model lacks, a model without an arm and no joints, an unknown frame, tasks that
    exclude each other or none at all: each error says what was expected."""
    with pytest.raises(InvalidParameter, match=r"has no joint 'elbow'; joints: base_x, base_y"):
        RobotIK(joints=["elbow"])
    with pytest.raises(InvalidParameter, match=r"model 'manikin' has no arm: give robot_ik the joints"):
        RobotIK(body="manikin", model="manikin", frame="right_hand")
    with pytest.raises(InvalidParameter, match=r"has no frame 'tool'"):
        RobotIK(frame="tool")
    with pytest.raises(InvalidParameter, match=r"non-empty list of joint names"):
        RobotIK(joints="elbow_joint")  # type: ignore[arg-type]
    with pytest.raises(InvalidParameter, match=r"either orientation .* or aim .*, not both"):
        RobotIK(orientation=True, aim=True)
    with pytest.raises(InvalidParameter, match=r"0 only with orientation or aim \(else there is no task\)"):
        RobotIK(position_weight=0.0)


def test_far_from_the_target_the_arm_holds_its_carrying_posture() -> None:
    """With engage_m, a base farther than that from the target only pulls the arm to carry_deg;
    within it, the arm reaches (the request points the frame toward the target)."""
    arm = ["right_shoulder_Z", "right_elbow_Z"]
    agent = RobotIK(body="manikin", model="manikin_bottle", frame="bottle", joints=arm, engage_m=1.0, carry_deg={"right_shoulder_Z": 60})
    model = agent.model
    q = model.neutral()

    def request(target: tuple[float, float, float]) -> dict[str, float]:
        sc = scene(target, model="manikin_bottle", name="manikin")
        snap = Snapshot(1, {keys.SCENE: sc, keys.JOINTS: m.Joints(tick=1, positions={"manikin": q.tolist()}), keys.CONTROL: CONTROL}, CONTROL)
        return agent.step(snap)[keys.JOINT_MOTION("manikin")].deltas

    far = request((3.0, 0.0, 1.0))
    assert far["right_shoulder_Z"] == pytest.approx(math.radians(60) / CONTROL.delta_or) and far["right_elbow_Z"] == 0.0
    near = request((0.6, -0.2, 1.2))  # ahead and up: the shoulder lifts the arm
    assert near["right_shoulder_Z"] > 0 and near != far
    with pytest.raises(InvalidParameter, match="carry_deg names 'left_elbow_Z'"):
        RobotIK(body="manikin", model="manikin_bottle", frame="bottle", joints=arm, carry_deg={"left_elbow_Z": 10})
