"""The visibility agent on hand-built snapshots: the cone, its width memo, its push away from what hides the target."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ardoise.agents.base import Snapshot
from ardoise.agents.visibility import MEMO, Visibility, cone_transform
from ardoise.bus import keys
from ardoise.bus import messages as m
from ardoise.errors import InvalidParameter
from ardoise.sim.model.models import build
from tests.unit.builders import control

MANIKIN = build("manikin")
EYE_HEIGHT = float(MANIKIN.sight(MANIKIN.neutral()).position[2])
TARGET = (2.0, 0.0, EYE_HEIGHT)  # straight ahead of the neutral manikin at the origin


def scene(obstacle_y: float | None) -> m.Scene:
    bodies = [m.Body(name="manikin", shape=m.Articulated(model="manikin"), pose=m.Pose((0.0, 0.0, 0.0)), static=False)]
    if obstacle_y is not None:  # a post between the eye and the target, a little to one side
        bodies.append(m.Body(name="post", shape=m.Box(size=(0.1, 0.1, 3.0)), pose=m.Pose((1.0, obstacle_y, 1.5))))
    return m.Scene(tick=0, name="sight", leader="manikin", bodies=bodies, target=m.Target(pose=m.Pose(TARGET), goal="sight"))


def snapshot(obstacle_y: float | None, q: np.ndarray | None = None, memo: dict | None = None) -> Snapshot:
    q = MANIKIN.neutral() if q is None else q
    values = {
        keys.SCENE: scene(obstacle_y),
        keys.POSES: m.Poses(tick=3, poses={}),
        keys.JOINTS: m.Joints(tick=3, positions={"manikin": q.tolist()}),
        keys.CONTROL: control(3),
    }
    return Snapshot(3, values, values[keys.CONTROL], memo)


def test_cone_points_from_the_eye_to_the_target() -> None:
    """The fcl cone has its apex at the eye and its axis along u (fcl's apex is at +z/2)."""
    eye, target = np.array([0.1, 0.2, 1.6]), np.array([1.1, -0.3, 2.0])
    length, tf = cone_transform(eye, target, 0.05)
    u = (target - eye) / np.linalg.norm(target - eye)
    rot = tf.getRotation()
    assert length == pytest.approx(np.linalg.norm(target - eye) - 0.05)
    assert np.allclose(rot[:, 2], -u) and np.allclose(rot.T @ rot, np.eye(3)) and np.linalg.det(rot) == pytest.approx(1.0)
    assert np.allclose(tf.getTranslation() + rot[:, 2] * length / 2, eye)  # the apex


def test_clear_view_gives_no_motion_and_widens_the_cone() -> None:
    """Nothing near the line of sight: no request, and the cone (y_s inside it) widens from its minimum."""
    agent = Visibility(min_deg=2.0, max_deg=8.0, widen_deg=0.5)
    c = agent.step(snapshot(None))
    assert len(c) == 0
    assert c.memo[MEMO] == pytest.approx(math.radians(2.5))


def test_cone_width_stays_between_its_limits() -> None:
    """Widening stops at max_deg; with y_s outside the cone it narrows, down to min_deg."""
    agent = Visibility(min_deg=2.0, max_deg=8.0, widen_deg=0.5, narrow_deg=1.0)
    assert agent.step(snapshot(None, memo={MEMO: math.radians(7.9)})).memo[MEMO] == pytest.approx(math.radians(8.0))
    q = MANIKIN.neutral()
    q[MANIKIN.head_index.start + 2] = math.radians(30)  # the head turned 30° away: y_s outside the cone
    narrowed = [agent.step(snapshot(None, q, memo={MEMO: math.radians(w)})).memo[MEMO] for w in (6.0, 2.5)]
    assert narrowed == pytest.approx([math.radians(5.0), math.radians(2.0)])
    assert agent.next_width(math.radians(5), math.radians(4)) == pytest.approx(math.radians(5.5))


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_a_post_beside_the_line_of_sight_pushes_the_trunk_away(side: float) -> None:
    """A post just off the line of sight on one side: the trunk moves to the other side, in Δ units."""
    agent = Visibility(margin_m=0.05)
    c = agent.step(snapshot(0.09 * side))
    motion = c[keys.MOTION("manikin")]
    assert motion.translation[1] * side < 0, f"moves toward the post: {motion}"
    assert math.isfinite(sum(motion.translation)) and np.linalg.norm([*motion.translation, *motion.rotation]) <= 4.0 + 1e-9
    head = c[keys.JOINT_MOTION("manikin")]
    assert set(head.deltas) == {"middle_cervical_Z", "middle_cervical_Y"}  # α_b and θ_b, as in the paper


def test_a_wider_cone_feels_the_post_sooner() -> None:
    """The same post, a wider cone: a larger collision measure and a stronger push."""
    agent = Visibility(margin_m=0.02, max_deg=10.0)
    narrow = agent.step(snapshot(0.2, memo={MEMO: math.radians(2.0)}))
    wide = agent.step(snapshot(0.2, memo={MEMO: math.radians(9.0)}))
    assert len(narrow) == 0 and len(wide) > 0


def test_the_robot_camera_uses_its_wrist() -> None:
    """For the mobile manipulator the head contributions go to its wrist joints (the camera's orientation)."""
    agent = Visibility(body="robot", model="mobile_manipulator")
    assert agent.writes == (keys.MOTION("robot"), keys.JOINT_MOTION("robot"))
    assert agent._head_names == ["wrist_1_joint", "wrist_2_joint"]  # tilt and pan; wrist_3 spins about the axis


def test_bad_parameters_name_what_was_expected() -> None:
    with pytest.raises(InvalidParameter, match="0 < min_deg <= max_deg < 45"):
        Visibility(min_deg=10, max_deg=5)
    with pytest.raises(InvalidParameter, match="widen_deg and narrow_deg must be >= 0"):
        Visibility(widen_deg=-1)
