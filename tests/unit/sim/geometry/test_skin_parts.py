"""Per-part skin distances (sim/geometry/skin.py) and which parts a joint moves (sim/model/kinematics.py),
which the repulsion agent's finite differences rely on to recompute only what moves."""

from __future__ import annotations

import numpy as np
import pytest

from ardoise.bus import messages as m
from ardoise.sim.geometry.skin import SkinCollision
from ardoise.sim.model.models import build

MODEL = build("manikin_bottle")


def scene() -> m.Scene:
    bodies = [
        m.Body(name="manikin", shape=m.Articulated(model="manikin_bottle"), pose=m.Pose((0.0, 0.0, 0.0)), static=False),
        m.Body(name="wall", shape=m.Box(size=(0.05, 2.0, 2.0)), pose=m.Pose((0.25, 0.0, 1.0))),
        m.Body(name="pipe", shape=m.Cylinder(radius=0.03, length=1.0), pose=m.Pose((0.1, -0.2, 0.4), (0.7071067811865476, 0.0, 0.0, 0.7071067811865476))),
    ]
    return m.Scene(tick=0, name="parts", leader="manikin", bodies=bodies, target=m.Target(pose=m.Pose((1.0, 0.0, 1.0))))


def test_the_bottle_is_part_of_the_skin_at_the_right_hand() -> None:
    """manikin_bottle carries a cylinder on its right hand: one more skin part and a `bottle` frame."""
    assert len(MODEL.part_geometries) == len(build("manikin").part_geometries) + 1
    q = MODEL.neutral()
    hand, bottle = MODEL.frame_pose(q, "right_hand"), MODEL.frame_pose(q, "bottle")
    assert np.linalg.norm(bottle.position - hand.position) < 0.4
    assert np.allclose(bottle.rotation[:, 2], [0.0, 0.0, -1.0], atol=1e-9)  # in line with the hanging arm


def test_a_joint_moves_only_its_subtree() -> None:
    """The right elbow moves the right forearm, hand and the bottle, nothing on the left or the legs."""
    names = [p for p in range(len(MODEL.part_geometries))]
    elbow = MODEL.names.index("right_elbow_Z")
    moved = MODEL.parts_moved_by(elbow)
    assert 0 < len(moved) < len(names)
    q = MODEL.neutral()
    dq = q.copy()
    dq[elbow] += 0.3
    before = [o.getTranslation() for o in MODEL.part_objects(q, names)]
    after = [o.getTranslation() for o in MODEL.part_objects(dq, names)]
    really = [i for i in names if not np.allclose(before[i], after[i])]
    assert set(really) <= set(moved) and len(MODEL.parts_moved_by(0)) == len(names)  # the trunk's x moves everything


@pytest.mark.parametrize("seed", range(5))
def test_part_distances_agree_with_the_measure(seed: int) -> None:
    """The smallest per-part distance is the skin's signed distance, exact below the horizon;
    near_pairs gives the same distances and lists the obstacles within reach."""
    rng = np.random.default_rng(seed)
    skin = SkinCollision(scene(), "manikin", MODEL)
    q = MODEL.clamp(MODEL.neutral() + rng.uniform(-0.4, 0.4, MODEL.nq) * (np.arange(MODEL.nq) >= 3))
    exact = skin.signed_distance(q)
    per_part = skin.part_distances(q, horizon_m=1.0)
    best, near = skin.near_pairs(q, 1.0, 0.05)
    assert float(per_part.min()) == pytest.approx(exact, abs=1e-9)
    assert np.allclose(best, per_part)
    for part, obstacles in near.items():
        assert per_part[part] <= 0.05 and obstacles
        again = skin.part_distances(q, 1.0, [part], near)
        assert again[0] == pytest.approx(per_part[part], abs=1e-9)


def test_a_moving_obstacle_is_where_the_poses_say() -> None:
    """A movable rigid body (a trolley rolling in) is measured at its current pose, and the
    manikin's repulsion pushes the trunk away from where it is now, not from where it started."""
    from ardoise.agents.base import Snapshot
    from ardoise.agents.repulsion import Repulsion
    from ardoise.bus import keys
    from tests.unit.builders import control

    trolley = m.Body(name="trolley", shape=m.Box(size=(0.4, 0.4, 1.0)), pose=m.Pose((2.0, 0.0, 0.5)), static=False)
    man = m.Body(name="manikin", shape=m.Articulated(model="manikin"), pose=m.Pose((0.0, 0.0, 0.0)), static=False)
    sc = m.Scene(tick=0, name="moving", leader="manikin", bodies=[man, trolley], target=m.Target(pose=m.Pose((5.0, 0.0, 0.0))))
    model = build("manikin")
    skin = SkinCollision(sc, "manikin", model)
    q = model.neutral()
    far = skin.signed_distance(q)
    near_pose = m.Pose((0.0, 0.32, 0.5))  # rolled up against its left side
    skin.set_poses({"trolley": near_pose})
    assert far > 1.0 and skin.signed_distance(q) < 0.03
    snap = Snapshot(
        2, {keys.SCENE: sc, keys.POSES: m.Poses(tick=2, poses={"trolley": near_pose}), keys.JOINTS: m.Joints(tick=2, positions={"manikin": q.tolist()}), keys.CONTROL: control(2)}, control(2)
    )
    push = Repulsion(margin_m=0.05).step(snap)[keys.LEADER_MOTION]
    assert push.translation[1] < 0 and abs(push.translation[1]) > abs(push.translation[0])  # away from the trolley, to the right
