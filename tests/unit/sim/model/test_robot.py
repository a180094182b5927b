"""MobileManipulator: DOF, limits, camera frame, collision skin, Jacobians, timing.

The helpers above the tests (finite differences, timing) are shared with test_manikin.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import fcl
import numpy as np
import pinocchio as pin
import pytest

from ardoise.errors import InvalidParameter
from ardoise.sim.model import kinematics as rb
from ardoise.sim.model.robot import ARM_NEUTRAL, KinematicBody, MobileManipulator, RobotDataNotFound

SEED = 20240607
DEG = math.pi / 180


def rz(angle: float) -> np.ndarray:
    return pin.utils.rotate("z", angle)


def random_q(body: KinematicBody, rng: np.random.Generator) -> np.ndarray:
    """A configuration drawn uniformly within the limits (the base within ±1 m, ±π)."""
    lo = np.where(np.isfinite(body.lower), body.lower, -1.0)
    hi = np.where(np.isfinite(body.upper), body.upper, 1.0)
    return rng.uniform(lo, hi)


def fd_frame_jacobian(body: KinematicBody, q: np.ndarray, frame: str, h: float = 1e-6) -> np.ndarray:
    """(6, nq) central differences: origin velocity and angular velocity, world axes."""
    j = np.zeros((6, body.nq))
    for i in range(body.nq):
        dq = np.zeros(body.nq)
        dq[i] = h
        plus, minus = body.frame_pose(q + dq, frame), body.frame_pose(q - dq, frame)
        j[:3, i] = (plus.position - minus.position) / (2 * h)
        j[3:, i] = pin.log3(plus.rotation @ minus.rotation.T) / (2 * h)
    return j


def fd_axis_jacobian(body: KinematicBody, q: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """(3, nq) central differences of the vision axis."""
    cols = []
    for i in range(body.nq):
        dq = np.zeros(body.nq)
        dq[i] = h
        cols.append((body.sight(q + dq).axis - body.sight(q - dq).axis) / (2 * h))
    return np.array(cols).T


def time_fk_eye(body: KinematicBody, view: Callable[[np.ndarray], object], n: int = 2000) -> float:
    """Mean wall time [µs] of fk + viewpoint on configurations that defeat the cache."""
    qs = [body.neutral() + 1e-4 * k for k in range(n)]
    start = time.perf_counter()
    for q in qs:
        body.fk(q)
        view(q)
    return (time.perf_counter() - start) / n * 1e6


@pytest.fixture(scope="module")
def robot() -> MobileManipulator:
    return MobileManipulator()


def test_dof_count(robot: MobileManipulator) -> None:
    """The robot has 3 base and 6 arm joints, the last three of them the wrist."""
    print(f"\nrobot: {robot.nq} DOF = 3 base + 6 UR5: {', '.join(robot.names)}")
    assert robot.nq == len(robot.names) == robot.model.nv == 9
    assert robot.names[robot.base_index] == ("base_x", "base_y", "base_theta")
    assert robot.names[robot.wrist_index] == ("wrist_1_joint", "wrist_2_joint", "wrist_3_joint")
    assert robot.trunk_index == robot.base_index and robot.head_index == robot.wrist_index
    assert MobileManipulator(z_limits_m=(0.0, 0.3)).names[3] == "base_z"


def test_neutral_within_limits_and_looking_forward(robot: MobileManipulator) -> None:
    """The neutral posture is within the UR5 limits; the camera looks along +x, 82 cm up."""
    q = robot.neutral()
    assert np.all(robot.lower <= q) and np.all(q <= robot.upper)
    np.testing.assert_array_equal(q[robot.arm_index], ARM_NEUTRAL)
    cam = robot.camera(q)
    np.testing.assert_allclose(cam.axis, [1, 0, 0], atol=1e-9)
    assert cam.position[2] == pytest.approx(0.4 + 0.419509, abs=1e-6)
    np.testing.assert_allclose(robot.frame_pose(q, "camera").rotation, [[0, 1, 0], [-1, 0, 0], [0, 0, 1]], atol=1e-9)


def test_clamp_enforces_urdf_limits(robot: MobileManipulator) -> None:
    """clamp holds the arm in ±2π (elbow ±π) and leaves the base free."""
    wild = np.full(robot.nq, 10.0)
    c = robot.clamp(wild)
    np.testing.assert_allclose(c[robot.arm_index], [2 * math.pi] * 2 + [math.pi] + [2 * math.pi] * 3)
    np.testing.assert_array_equal(c[robot.base_index], wild[robot.base_index])
    np.testing.assert_allclose(robot.clamp(-wild)[robot.arm_index.start + 2], -math.pi)


def test_camera_axis_unit_and_turns_with_pan_and_base(robot: MobileManipulator) -> None:
    """The optical axis is unit; base θ, shoulder pan +30° turn it +30° about Z, wrist 2 -30°."""
    rng = np.random.default_rng(SEED)
    for joint, turn in ((robot.base_index.start + 2, 30), (robot.arm_index.start, 30), (robot.wrist_index.start + 1, -30)):
        q = robot.neutral()
        q[:2] = rng.uniform(-2, 2, 2)
        before = robot.camera(q)
        q[joint] += 30 * DEG
        after = robot.camera(q)
        assert np.linalg.norm(after.axis) == pytest.approx(1.0, abs=1e-12)
        np.testing.assert_allclose(after.axis, rz(turn * DEG) @ before.axis, atol=1e-9)
    q = random_q(robot, rng)
    assert np.linalg.norm(robot.camera(q).axis) == pytest.approx(1.0, abs=1e-12)


def test_base_translation_moves_camera_by_same_amount(robot: MobileManipulator) -> None:
    """Moving the base by (dx, dy) moves the camera by (dx, dy, 0) and keeps the axis."""
    q = random_q(robot, np.random.default_rng(SEED))
    moved = q.copy()
    moved[:2] += (-0.4, 0.9)
    np.testing.assert_allclose(robot.camera(moved).position - robot.camera(q).position, [-0.4, 0.9, 0], atol=1e-12)
    np.testing.assert_allclose(robot.camera(moved).axis, robot.camera(q).axis, atol=1e-12)


def test_collision_skin_moves_with_body(robot: MobileManipulator) -> None:
    """A box for the platform and a capsule per arm link, moving with base and arm."""
    q = robot.neutral()
    objects = robot.collision_objects(q)
    names = [n for n, _ in objects]
    assert names == ["platform", "shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link", "wrist_3_link"]
    floor = fcl.CollisionObject(fcl.Box(10, 10, 1), fcl.Transform(np.array([0.0, 0.0, -0.5])))
    request = fcl.CollisionRequest()
    assert fcl.collide(objects[0][1], floor, request, fcl.CollisionResult())  # the platform stands on it
    assert not any(fcl.collide(o, floor, request, fcl.CollisionResult()) for _, o in objects[1:])
    moved = q.copy()
    moved[:2] = (1.5, 0.5)
    for (_, a), (_, b) in zip(objects, robot.collision_objects(moved), strict=True):
        np.testing.assert_allclose(b.getTranslation() - a.getTranslation(), [1.5, 0.5, 0], atol=1e-12)
    bent = q.copy()
    bent[robot.arm_index.start + 2] -= 0.5  # elbow
    shift = {n: np.linalg.norm(b.getTranslation() - a.getTranslation()) for (n, a), (_, b) in zip(objects, robot.collision_objects(bent), strict=True)}
    assert shift["platform"] == shift["shoulder_link"] == shift["upper_arm_link"] == 0.0
    assert min(shift["forearm_link"], shift["wrist_3_link"]) > 0.05


def test_frame_jacobians_match_finite_differences(robot: MobileManipulator) -> None:
    """frame_jacobian and sight_jacobian agree with central differences (fixed seed)."""
    rng = np.random.default_rng(SEED)
    for _ in range(5):
        q = random_q(robot, rng)
        for frame in ("camera", "tool0", "platform", "forearm_link"):
            np.testing.assert_allclose(robot.frame_jacobian(q, frame), fd_frame_jacobian(robot, q, frame), atol=1e-6)
        j_pos, j_axis = robot.sight_jacobian(q)
        np.testing.assert_allclose(j_pos, fd_frame_jacobian(robot, q, "camera")[:3], atol=1e-6)
        np.testing.assert_allclose(j_axis, fd_axis_jacobian(robot, q), atol=1e-6)


def test_camera_sits_on_tool0_looking_along_its_z(robot: MobileManipulator) -> None:
    """The camera centre is tool0's origin and its optical axis is tool0's +z, anywhere."""
    q = random_q(robot, np.random.default_rng(SEED + 1))
    tool = robot.frame_pose(q, "tool0")
    cam = robot.camera(q)
    np.testing.assert_allclose(cam.position, tool.position, atol=1e-12)
    np.testing.assert_allclose(cam.axis, tool.rotation[:, 2], atol=1e-12)


def test_invalid_platform_messages() -> None:
    """A platform size that is not positive, or a mount off the platform, is refused."""
    with pytest.raises(InvalidParameter, match=r"platform_size_m must be three positive lengths \[m\], got \(0.6, 0.0, 0.4\)"):
        MobileManipulator(platform_size_m=(0.6, 0.0, 0.4))
    with pytest.raises(InvalidParameter, match=r"mount_xy_m \(0.5, 0.0\) is off the platform's top"):
        MobileManipulator(mount_xy_m=(0.5, 0.0))


def test_missing_robot_data_lists_where_it_looked(monkeypatch: pytest.MonkeyPatch) -> None:
    """Without example-robot-data the error lists every folder it looked in."""
    monkeypatch.setattr(rb.pin, "__file__", "/nowhere/pinocchio/__init__.py")
    monkeypatch.setattr(rb.sysconfig, "get_paths", lambda: {"purelib": "/nope", "platlib": "/nope2", "data": "/nope3"})
    with pytest.raises(RobotDataNotFound, match=r"looked in /nope/cmeel.prefix/share/example-robot-data/robots, /nope2/.*, /nope3/share"):
        rb.robots_dir()


def test_timing_fk_and_camera(robot: MobileManipulator) -> None:
    """Prints the cost of fk + camera on fresh configurations (no assertion)."""
    print(f"\nrobot fk + camera: {time_fk_eye(robot, robot.camera):.1f} µs ({robot.nq} DOF, {len(robot.frames)} frames)")
