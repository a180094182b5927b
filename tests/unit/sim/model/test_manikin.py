"""Manikin: degrees of freedom, limits, eye frame, collision skin, Jacobians, timing."""

from __future__ import annotations

import math

import fcl
import numpy as np
import pinocchio as pin
import pytest

from ardoise.errors import InvalidParameter
from ardoise.sim.model.manikin import HeadLimits, Manikin
from ardoise.sim.model.robot import FrameNotFound
from tests.unit.sim.model.test_robot import DEG, SEED, fd_axis_jacobian, fd_frame_jacobian, random_q, rz, time_fk_eye


@pytest.fixture(scope="module")
def man() -> Manikin:
    return Manikin()


def test_dof_count(man: Manikin) -> None:
    """The manikin has 3 trunk, 3 head and 33 other joints: 39 DOF, one name each."""
    print(f"\nmanikin: {man.nq} DOF = 3 trunk + 3 head + {man.nq - 6} limb/spine: {', '.join(man.names)}")
    assert man.nq == len(man.names) == man.model.nv == 39
    assert man.names[man.trunk_index] == ("trunk_x", "trunk_y", "trunk_theta")
    assert man.names[man.head_index] == ("middle_cervical_Z", "middle_cervical_X", "middle_cervical_Y")
    assert sum("arm" in n or "elbow" in n or "wrist" in n or "shoulder" in n for n in man.names) == 14


def test_optional_z_dof_lifts_the_eye() -> None:
    """With z_limits_m the trunk has (x, y, θ, z) and z lifts the eye by the same amount."""
    man = Manikin(z_limits_m=(0.0, 0.5))
    assert man.nq == 40 and man.trunk_index == slice(0, 4) and man.names[3] == "trunk_z"
    q = man.neutral()
    q[3] = 0.3
    np.testing.assert_allclose(man.eye(q).position - man.eye(man.neutral()).position, [0, 0, 0.3], atol=1e-12)
    assert man.clamp(np.full(40, 9.0))[3] == 0.5


def test_neutral_within_limits_and_standing(man: Manikin) -> None:
    """The neutral posture is within every limit, upright, facing +x, eyes 1.66 m up."""
    q = man.neutral()
    assert np.all(man.lower <= q) and np.all(q <= man.upper)
    eye = man.eye(q)
    np.testing.assert_allclose(eye.axis, [1, 0, 0], atol=1e-12)
    assert eye.position[2] == pytest.approx(1.659, abs=1e-9)
    np.testing.assert_allclose(man.frame_pose(q, "trunk").rotation[:, 1], [1, 0, 0], atol=1e-12)


def test_default_head_limits_in_degrees(man: Manikin) -> None:
    """Flexion 50°, extension 60°, lateral bending ±40°, axial rotation ±70° bound q_b."""
    np.testing.assert_allclose(man.lower[man.head_index] / DEG, [-60, -40, -70])
    np.testing.assert_allclose(man.upper[man.head_index] / DEG, [50, 40, 70])
    assert man.head_limits.flexion == pytest.approx(50 * DEG)


def test_clamp_enforces_all_limits(man: Manikin) -> None:
    """clamp clips every coordinate into its limits and leaves valid ones alone."""
    rng = np.random.default_rng(SEED)
    wild = rng.uniform(-10, 10, man.nq)
    c = man.clamp(wild)
    assert np.all(man.lower <= c) and np.all(c <= man.upper)
    np.testing.assert_array_equal(c[man.trunk_index], wild[man.trunk_index])
    q = man.neutral()
    q[man.head_index] = np.array([80, -55, 100]) * DEG
    np.testing.assert_allclose(man.clamp(q)[man.head_index] / DEG, [50, -40, 70])
    q[man.head_index] = np.array([-80, 55, -100]) * DEG
    np.testing.assert_allclose(man.clamp(q)[man.head_index] / DEG, [-60, 40, -70])
    inside = random_q(man, rng)
    np.testing.assert_array_equal(man.clamp(inside), inside)


def test_head_limits_configurable() -> None:
    """HeadLimits given in degrees replace the defaults in the model's limits."""
    man = Manikin(HeadLimits.from_degrees(flexion=30, extension=20, lateral_bending=10, axial_rotation=45))
    np.testing.assert_allclose(man.lower[man.head_index] / DEG, [-20, -10, -45])
    np.testing.assert_allclose(man.upper[man.head_index] / DEG, [30, 10, 45])


def test_head_limits_rejects_bad_values() -> None:
    """A limit outside (0, π) names the field and the value."""
    with pytest.raises(InvalidParameter, match=r"head limit axial_rotation must be in \(0, π\) rad, got -0.1"):
        HeadLimits(0.5, 0.5, 0.5, -0.1)


def test_vision_axis_unit_and_turns_with_head_yaw(man: Manikin) -> None:
    """The vision axis is a unit vector; θ_b += 30° turns it by +30° about the vertical."""
    rng = np.random.default_rng(SEED)
    for trunk_theta in (0.0, 1.2, -2.5):
        q = man.neutral()
        q[man.trunk_index] = (rng.uniform(-2, 2), rng.uniform(-2, 2), trunk_theta)
        before = man.eye(q)
        q[man.head_index.start + 2] = 30 * DEG
        after = man.eye(q)
        assert np.linalg.norm(after.axis) == pytest.approx(1.0, abs=1e-12)
        np.testing.assert_allclose(after.axis, rz(30 * DEG) @ before.axis, atol=1e-12)
    q = man.clamp(random_q(man, rng))
    assert np.linalg.norm(man.eye(q).axis) == pytest.approx(1.0, abs=1e-12)


def test_flexion_lowers_and_lateral_bending_keeps_the_axis(man: Manikin) -> None:
    """α_b > 0 (flexion) points the vision axis down; β_b rolls the head about it."""
    q = man.neutral()
    q[man.head_index] = (20 * DEG, 0.0, 0.0)
    np.testing.assert_allclose(man.eye(q).axis, [math.cos(20 * DEG), 0, -math.sin(20 * DEG)], atol=1e-12)
    q[man.head_index] = (0.0, 20 * DEG, 0.0)
    np.testing.assert_allclose(man.eye(q).axis, [1, 0, 0], atol=1e-12)
    assert man.frame_pose(q, "eye").rotation[1, 2] < 0  # the head's top tilts to the right (-y)


def test_head_rotation_is_flexion_then_bending_then_axial(man: Manikin) -> None:
    """At trunk θ_m = 0 the head turns by Ry(α_b) Rx(β_b) Rz(θ_b) (left, forward, up axes)."""
    rng = np.random.default_rng(SEED)
    q = man.neutral()
    rest = man.frame_pose(q, "eye").rotation
    for _ in range(5):
        a, b, t = q[man.head_index] = rng.uniform(man.lower[man.head_index], man.upper[man.head_index])
        expected = pin.utils.rotate("y", a) @ pin.utils.rotate("x", b) @ pin.utils.rotate("z", t) @ rest
        np.testing.assert_allclose(man.frame_pose(q, "eye").rotation, expected, atol=1e-12)


def test_trunk_translation_moves_eye_by_same_amount(man: Manikin) -> None:
    """Moving the trunk by (dx, dy) moves the eye by (dx, dy, 0) and keeps the axis."""
    rng = np.random.default_rng(SEED)
    q = man.clamp(random_q(man, rng))
    moved = q.copy()
    moved[:2] += (0.7, -1.3)
    np.testing.assert_allclose(man.eye(moved).position - man.eye(q).position, [0.7, -1.3, 0], atol=1e-12)
    np.testing.assert_allclose(man.eye(moved).axis, man.eye(q).axis, atol=1e-12)


def test_trunk_rotation_turns_eye_about_trunk(man: Manikin) -> None:
    """θ_m rotates the eye position and axis about the vertical through (x_m, y_m)."""
    q = man.neutral()
    q[:3] = (1.0, 2.0, 0.0)
    base = man.eye(q)
    q[2] = 0.8
    turned = man.eye(q)
    np.testing.assert_allclose(turned.position - [1, 2, 0], rz(0.8) @ (base.position - [1, 2, 0]), atol=1e-12)
    np.testing.assert_allclose(turned.axis, rz(0.8) @ base.axis, atol=1e-12)


def test_fk_cache_follows_q(man: Manikin) -> None:
    """fk is cached per q, and a q changed in place after a call is seen as new."""
    q = man.neutral()
    first = man.eye(q).position
    q[0] += 1.0
    np.testing.assert_allclose(man.eye(q).position - first, [1, 0, 0], atol=1e-12)
    assert man.fk(q) is man.fk(q.copy())


def test_collision_skin_moves_with_body(man: Manikin) -> None:
    """One capsule per main link, standing on the floor, moving with trunk and head."""
    q = man.neutral()
    objects = man.collision_objects(q)
    names = [n for n, _ in objects]
    assert len(objects) == 16 and len(set(names)) == 16 and "middle_head" in names
    assert all(isinstance(o, fcl.CollisionObject) for _, o in objects)
    floor = fcl.CollisionObject(fcl.Box(10, 10, 1), fcl.Transform(np.array([0.0, 0.0, -0.5])))
    gaps = [fcl.distance(o, floor, fcl.DistanceRequest(), fcl.DistanceResult()) for _, o in objects]
    assert min(gaps) == pytest.approx(0.002, abs=1e-6)  # soles 2 mm above the floor
    moved = q.copy()
    moved[:2] = (0.5, -0.25)
    for (_, a), (_, b) in zip(objects, man.collision_objects(moved), strict=True):
        np.testing.assert_allclose(b.getTranslation() - a.getTranslation(), [0.5, -0.25, 0], atol=1e-12)
    bent = q.copy()
    bent[man.head_index.start] = 40 * DEG
    shift = {n: np.linalg.norm(b.getTranslation() - a.getTranslation()) for (n, a), (_, b) in zip(objects, man.collision_objects(bent), strict=True)}
    assert shift["middle_head"] > 0.05 and max(v for n, v in shift.items() if n != "middle_head") == 0.0


def test_collision_objects_detect_an_obstacle_at_the_head(man: Manikin) -> None:
    """A box at the eye collides with the skin; after the trunk steps away it does not."""
    q = man.neutral()
    obstacle = fcl.CollisionObject(fcl.Box(0.05, 0.05, 0.05), fcl.Transform(man.eye(q).position))

    def hits(q: np.ndarray) -> list[str]:
        return [n for n, o in man.collision_objects(q) if fcl.collide(o, obstacle, fcl.CollisionRequest(), fcl.CollisionResult())]

    assert hits(q) == ["middle_head"]
    q[1] = 1.0
    assert hits(q) == []


def test_frame_jacobians_match_finite_differences(man: Manikin) -> None:
    """frame_jacobian and sight_jacobian agree with central differences (fixed seed)."""
    rng = np.random.default_rng(SEED)
    for _ in range(3):
        q = random_q(man, rng)
        for frame in ("eye", "left_hand", "trunk", "right_foot"):
            np.testing.assert_allclose(man.frame_jacobian(q, frame), fd_frame_jacobian(man, q, frame), atol=1e-6)
        j_pos, j_axis = man.sight_jacobian(q)
        np.testing.assert_allclose(j_pos, fd_frame_jacobian(man, q, "eye")[:3], atol=1e-6)
        np.testing.assert_allclose(j_axis, fd_axis_jacobian(man, q), atol=1e-6)


def test_bad_q_and_unknown_frame_messages(man: Manikin) -> None:
    """A q of the wrong shape or not finite, or an unknown frame, says what was expected."""
    with pytest.raises(InvalidParameter, match=r"expected q of shape \(39,\), got shape \(3,\)"):
        man.eye(np.zeros(3))
    with pytest.raises(InvalidParameter, match="q must be finite"):
        man.fk(np.full(39, np.nan))
    with pytest.raises(FrameNotFound, match=r"no frame 'nose'; valid frames: .*eye.*middle_head"):
        man.frame_pose(man.neutral(), "nose")


def test_timing_fk_and_eye(man: Manikin) -> None:
    """Prints the cost of fk + eye on fresh configurations (no assertion)."""
    print(f"\nmanikin fk + eye: {time_fk_eye(man, man.eye):.1f} µs ({man.nq} DOF, {len(man.frames)} frames)")
