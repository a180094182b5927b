"""Articulated bodies in the world: the manikin moved by trunk and joint contributions.

motion/leader (x, y, yaw) ──▶ planar base      joints/manikin (head) ──▶ neck joints, clamped
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ardoise.bus import messages as m
from ardoise.sim.model.models import build
from ardoise.sim.tick import Displacement, JointDisplacement, combine
from ardoise.sim.world import World

WALL = m.Body(name="wall", shape=m.Box(size=(0.1, 4.0, 3.0)), pose=m.Pose((1.5, 0.0, 1.5)))


def scene(*extra: m.Body) -> m.Scene:
    manikin = m.Body(name="manikin", shape=m.Articulated(model="manikin"), pose=m.Pose((0.0, 0.0, 0.0)), static=False)
    return m.Scene(tick=0, name="room", leader="manikin", bodies=[manikin, *extra], target=m.Target(pose=m.Pose((1.0, 0.0, 0.0))))


def disp(t=(0.0, 0.0, 0.0), r=(0.0, 0.0, 0.0)) -> Displacement:
    return Displacement(np.array(t, float), np.array(r, float))


def test_trunk_contribution_moves_the_planar_base() -> None:
    """x, y and yaw of a leader motion move the manikin's base; roll and pitch are ignored."""
    w = World(scene())
    w.apply({"motion/leader": disp((0.1, -0.2, 0.5), (0.3, 0.3, 0.25))})
    pose = w.pose("manikin")
    assert pose.position == pytest.approx((0.1, -0.2, 0.0))
    assert 2 * math.atan2(pose.orientation[2], pose.orientation[3]) == pytest.approx(0.25)
    assert w.path_length_m == pytest.approx(math.hypot(0.1, 0.2))


def test_head_joint_contributions_respect_the_ergonomic_limits() -> None:
    """Pushing the head's axial rotation far past 70 degrees stops at 70 degrees."""
    model = build("manikin")
    yaw = model.names[model.head_index][2]
    w = World(scene())
    for _ in range(100):
        w.apply({"joints/manikin": JointDisplacement({yaw: 0.05})})
    q = w.joints(3).positions["manikin"]
    assert q[model.head_index.start + 2] == pytest.approx(math.radians(70))
    assert w.version > 0


def test_unknown_joint_is_a_clear_error() -> None:
    """A joint request naming no joint of the model says which joints there are."""
    w = World(scene())
    with pytest.raises(Exception, match="manikin has no joint 'tail'"):
        w.apply({"joints/manikin": JointDisplacement({"tail": 0.1})})


def test_skin_collision_against_the_scene() -> None:
    """The manikin's skin is free far from a wall and penetrates it once walked into it."""
    w = World(scene(WALL))
    free = w.collision_status(0)
    assert not free.in_collision and 0.5 < free.clearance_m < 1.6
    w.apply({"motion/leader": disp((1.4, 0.0, 0.0))})
    hit = w.collision_status(1)
    assert hit.in_collision and hit.contacts == ["wall"] and hit.penetration_m > 0.01


def test_combine_clips_joint_requests_to_delta_or() -> None:
    """A joint request vector of norm > 1 is scaled to norm Δ_or; requests of several agents add up."""
    control = m.ControlState(tick=0, delta_pos=0.01, delta_or=0.02, agents={})
    big = m.Contribution(tick=0, agent="a", deltas={"joints/manikin": m.JointMotion(deltas={"j1": 3.0, "j2": 4.0})})
    small = m.Contribution(tick=0, agent="b", deltas={"joints/manikin": m.JointMotion(deltas={"j1": 0.5})})
    out = combine([big, small], control)["joints/manikin"].deltas
    assert out["j1"] == pytest.approx(0.02 * 0.6 + 0.01)
    assert out["j2"] == pytest.approx(0.02 * 0.8)


def test_repulsion_pushes_the_manikin_away_from_a_wall() -> None:
    """Repulsion on an articulated leader: near a wall in front, it asks to move back (−x), and stepping it frees the skin."""
    from ardoise.agents.base import Snapshot
    from ardoise.agents.repulsion import Repulsion
    from ardoise.bus import keys

    sc = scene(WALL)
    w = World(sc)
    w.apply({"motion/leader": disp((1.3, 0.0, 0.0))})  # into the wall
    assert w.collision_status(0).in_collision
    agent = Repulsion(margin_m=0.03)
    control = m.ControlState(tick=0, delta_pos=0.01, delta_or=0.02, agents={})
    for t in range(60):
        snap = Snapshot(t, {keys.SCENE: sc, keys.POSES: w.poses(t), keys.JOINTS: w.joints(t)}, control)
        c = agent.step(snap)
        if t == 0:
            assert c[keys.LEADER_MOTION].translation[0] < -0.5
        w.apply(combine([c.to_message("repulsion", t)], control))
    assert not w.collision_status(60).in_collision
