"""Built-in agents on hand-built snapshots (no bus): attraction, repulsion, operator, simple agents."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ardoise.agents.attraction import Attraction
from ardoise.agents.base import Contribution, Snapshot
from ardoise.agents.operator import Operator
from ardoise.agents.repulsion import Repulsion
from ardoise.agents.simple import Constant, Idle
from ardoise.bus import keys
from ardoise.bus import messages as m
from ardoise.errors import InvalidParameter, MissingKey, UndeclaredWrite
from ardoise.sim.geometry.collision import CollisionWorld
from ardoise.sim.model.rotations import angle_between_quats, quat_multiply, rotvec_to_quat
from ardoise.sim.tick import combine
from tests.unit.builders import DELTA_OR, DELTA_POS, RADIUS, control, device_input, pose, scene, snapshot

MARGIN = 0.03  # the repulsion's default margin [m]


def motion(contribution: Contribution) -> m.Motion:
    assert list(contribution) == [keys.LEADER_MOTION]
    return contribution[keys.LEADER_MOTION]


def about_z(angle: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(angle / 2), math.cos(angle / 2))


# --- Snapshot and Contribution -------------------------------------------------------------------------


def test_snapshot_missing_key_lists_present_keys() -> None:
    """Asking a snapshot for a key it lacks raises MissingKey naming the tick and the keys present."""
    snap = Snapshot(7, {keys.SCENE: scene(), keys.CONTROL: control()})
    with pytest.raises(MissingKey) as info:
        snap[keys.POSES]
    assert str(info.value) == "snapshot of tick 7 has no world/poses; keys present: control/state, world/scene"


def test_empty_snapshot_says_none_present() -> None:
    """An empty snapshot's missing-key error says no key is present."""
    with pytest.raises(MissingKey) as info:
        Snapshot(0, {})[keys.SCENE]
    assert str(info.value) == "snapshot of tick 0 has no world/scene; keys present: none"


def test_delta_pos_without_control_is_a_clear_error() -> None:
    """Δ_pos of a snapshot without the control state tells the agent to declare keys.CONTROL."""
    snap = Snapshot(3, {keys.SCENE: scene()})
    for attr in ("delta_pos", "delta_or"):
        with pytest.raises(MissingKey) as info:
            getattr(snap, attr)
        assert str(info.value) == "snapshot of tick 3 has no control/state: declare keys.CONTROL in reads to use Δ_pos / Δ_or"


def test_snapshot_is_a_read_only_mapping() -> None:
    """A snapshot is a Mapping of its keys, with its tick and Δs; it offers no item assignment."""
    snap = snapshot(4, pose(1.0))
    assert (snap.tick, len(snap), keys.POSES in snap, snap.delta_pos, snap.delta_or) == (4, 3, True, DELTA_POS, DELTA_OR)
    with pytest.raises(TypeError):
        snap[keys.POSES] = None  # type: ignore[index]


def test_contribution_check_refuses_undeclared_keys() -> None:
    """check raises UndeclaredWrite naming the key written and the keys declared."""
    c = Contribution({keys.MOTION("box"): m.Motion()})
    with pytest.raises(UndeclaredWrite) as info:
        c.check("pusher", (keys.LEADER_MOTION,))
    assert str(info.value) == "agent pusher wrote motion/box, which it did not declare; declared writes: motion/leader"


def test_contribution_check_refuses_wrong_value_types() -> None:
    """check raises TypeError when a value is not the key's message type."""
    c = Contribution({keys.LEADER_MOTION: pose()})  # type: ignore[dict-item]
    with pytest.raises(TypeError) as info:
        c.check("pusher", (keys.LEADER_MOTION,))
    assert str(info.value) == "agent pusher wrote Pose on motion/leader, expected Motion"


def test_contribution_to_message_sorts_keys() -> None:
    """to_message gives the bus Contribution of an agent at a tick, keys sorted by name."""
    c = Contribution({keys.MOTION("zeta"): m.Motion(), keys.MOTION("alpha"): m.Motion(rotation=(1.0, 0.0, 0.0))})
    msg = c.to_message("a", 9)
    assert (msg.tick, msg.agent, msg.error, list(msg.deltas)) == (9, "a", "", ["motion/alpha", "motion/zeta"])


# --- Attraction ---------------------------------------------------------------------------------------------


def test_attraction_translates_toward_the_target() -> None:
    """The request points from the leader to the target, whatever side the target is on."""
    for target, sign in ((pose(2.0), 1.0), (pose(-3.0), -1.0)):
        t = motion(Attraction().step(snapshot(0, pose(1.0), target=target))).translation
        assert np.sign(t[0]) == sign and t[1] == 0.0 and t[2] == 0.0


def test_attraction_near_the_target_asks_exactly_the_remaining_error() -> None:
    """Within one Δ of the target the request is the remaining error in Δ units."""
    here = pose(1.996, 0.003, 2.0)
    t = motion(Attraction().step(snapshot(0, here, target=pose(2.0, 0.0, 2.0)))).translation
    assert np.allclose(t, (0.4, -0.3, 0.0), rtol=0, atol=1e-9)
    step = combine([Contribution({keys.LEADER_MOTION: m.Motion(translation=t)}).to_message("attraction", 0)], control())
    assert np.allclose(np.asarray(here.position) + step["motion/leader"].translation, (2.0, 0.0, 2.0), rtol=0, atol=1e-12)


def test_attraction_far_away_is_clipped_to_a_unit_step() -> None:
    """Far from the target the request exceeds 1 and the master's clip makes it one Δ_pos step."""
    request = Attraction().step(snapshot(0, pose(1.0, 0.0, 0.0), target=pose(4.0, 4.0, 0.0)))
    t = motion(request).translation
    assert np.allclose(t, (300.0, 400.0, 0.0))
    step = combine([request.to_message("attraction", 0)], control())["motion/leader"].translation
    assert np.allclose(step, (0.6 * DELTA_POS, 0.8 * DELTA_POS, 0.0), rtol=0, atol=1e-15)


def test_attraction_rotates_toward_the_target_orientation() -> None:
    """A small orientation error is asked exactly: applying it reaches the target orientation."""
    current, target = about_z(0.3), about_z(0.3 + 0.5 * DELTA_OR)
    r = motion(Attraction().step(snapshot(0, pose(1.0, q=current), target=pose(2.0, q=target)))).rotation
    assert np.allclose(r, (0.0, 0.0, 0.5), rtol=0, atol=1e-9)
    reached = quat_multiply(rotvec_to_quat(np.asarray(r) * DELTA_OR), current)
    assert angle_between_quats(reached, target) < 1e-9


def test_attraction_large_rotation_points_the_right_way() -> None:
    """A quarter turn about -y is asked about -y, one Δ_or step once clipped."""
    target = (0.0, -math.sin(math.pi / 4), 0.0, math.cos(math.pi / 4))
    request = Attraction().step(snapshot(0, pose(2.0), target=pose(2.0, q=target)))
    assert np.allclose(motion(request).rotation, (0.0, -(math.pi / 2) / DELTA_OR, 0.0))
    assert np.allclose(combine([request.to_message("a", 0)], control())["motion/leader"].rotation, (0.0, -DELTA_OR, 0.0))


def test_attraction_at_the_target_asks_nothing() -> None:
    """At the target pose the request is zero."""
    m_ = motion(Attraction().step(snapshot(0, pose(2.0), target=pose(2.0))))
    assert m_.translation == (0.0, 0.0, 0.0) and m_.rotation == (0.0, 0.0, 0.0)


def test_attraction_gains_scale_the_request() -> None:
    """gain and orientation_gain multiply the translation and rotation requests."""
    snap = snapshot(0, pose(1.999, q=about_z(0.0)), target=pose(2.0, q=about_z(0.01)))
    full, half = motion(Attraction().step(snap)), motion(Attraction(gain=0.5, orientation_gain=0.0).step(snap))
    assert np.allclose(half.translation, np.asarray(full.translation) * 0.5)
    assert half.rotation == (0.0, 0.0, 0.0) and full.rotation != (0.0, 0.0, 0.0)


def test_attraction_uses_the_poses_over_the_scene_pose() -> None:
    """The leader's pose is taken from the Poses message when it is there."""
    snap = snapshot(5, pose(1.5))  # the scene says 1.0
    assert np.allclose(motion(Attraction().step(snap)).translation, (0.5 / DELTA_POS, 0.0, 0.0))


@pytest.mark.parametrize(
    ("params", "message"),
    [({"gain": 0.0}, "gain must be in (0, 10], got 0.0"), ({"orientation_gain": -1.0}, "orientation_gain must be in [0, 10], got -1.0")],
)
def test_attraction_refuses_bad_gains(params: dict, message: str) -> None:
    """Gains outside their range are refused with the range and the value."""
    with pytest.raises(InvalidParameter) as info:
        Attraction(**params)
    assert str(info.value) == message


# --- Repulsion ------------------------------------------------------------------------------------------------


def test_repulsion_is_silent_far_from_obstacles() -> None:
    """Beyond the margin the repulsion contributes nothing."""
    assert dict(Repulsion().step(snapshot(0, pose(0.5 + RADIUS + 2 * MARGIN)))) == {}


@pytest.mark.parametrize(
    ("where", "away"),
    [
        (pose(0.5 + RADIUS + 0.02), (1.0, 0.0, 0.0)),  # within the margin, +x face
        (pose(0.5 + RADIUS - 0.05), (1.0, 0.0, 0.0)),  # overlapping, +x face
        (pose(0.0, -(0.5 + RADIUS - 0.01), 0.1), (0.0, -1.0, 0.0)),  # overlapping, -y face
        (pose(0.2, 0.1, 0.5 + RADIUS + 0.01), (0.0, 0.0, 1.0)),  # within the margin, +z face
    ],
)
def test_repulsion_pushes_away_from_the_box(where: m.Pose, away: tuple) -> None:
    """Near or inside the wall the translation points out of the nearest face."""
    t = np.asarray(motion(Repulsion().step(snapshot(0, where))).translation)
    direction = t / np.linalg.norm(t)
    assert float(direction @ np.asarray(away)) > 1 - 1e-6


def test_repulsion_weight_grows_with_the_cost() -> None:
    """The request's size is c / margin: 1/3 at 2 cm clearance, more when deeper."""
    near = np.linalg.norm(motion(Repulsion().step(snapshot(0, pose(0.5 + RADIUS + 0.02)))).translation)
    deep = np.linalg.norm(motion(Repulsion().step(snapshot(0, pose(0.5 + RADIUS - 0.05)))).translation)
    assert near == pytest.approx(1 / 3, abs=1e-6)
    assert deep == pytest.approx((MARGIN + 0.05) / MARGIN, abs=1e-4)


def test_repulsion_gradient_matches_the_face_normal() -> None:
    """For a sphere near a box face, the finite-difference gradient of the cost is minus the face normal."""
    agent = Repulsion()
    world = CollisionWorld(scene())
    position = np.array([0.5 + RADIUS + 0.01, 0.13, -0.21])
    gt, gr = agent.gradient(world, position, np.eye(3))
    assert np.allclose(gt, (-1.0, 0.0, 0.0), rtol=0, atol=1e-6)
    assert np.allclose(gr, 0.0, rtol=0, atol=1e-6)  # a sphere's distance does not depend on its rotation


def test_repulsion_without_rotation_asks_no_rotation() -> None:
    """With rotate=False the rotation request is zero."""
    r = motion(Repulsion(rotate=False).step(snapshot(0, pose(0.5 + RADIUS - 0.05)))).rotation
    assert r == (0.0, 0.0, 0.0)


def test_repulsion_with_no_obstacle_is_silent() -> None:
    """A scene with only the leader gives no repulsion."""
    snap = Snapshot(0, {keys.SCENE: scene(with_wall=False), keys.POSES: m.Poses(tick=0, poses={})})
    assert dict(Repulsion().step(snap)) == {}


def test_repulsion_refuses_bad_parameters() -> None:
    """A non-positive margin, gain or step is refused, listing the values."""
    with pytest.raises(InvalidParameter) as info:
        Repulsion(margin_m=0.0)
    assert str(info.value) == "margin_m, gain, step_m and step_rad must be > 0, got 0.0, 1.0, 0.001, 0.002"


# --- Operator -----------------------------------------------------------------------------------------------------


def operator_snapshot(device: str, translation: tuple, rotation: tuple = (0.0, 0.0, 0.0)) -> Snapshot:
    return Snapshot(2, {keys.INPUT(device): device_input(2, device, translation, rotation)})


def test_operator_passes_device_axes_through_with_gains() -> None:
    """The request is the device's axes times the translation and rotation gains."""
    agent = Operator(device="pad", gain=0.5, rotation_gain=2.0)
    got = motion(agent.step(operator_snapshot("pad", (0.4, -0.2, 1.0), (0.0, 0.25, -0.5))))
    assert got == m.Motion(translation=(0.2, -0.1, 0.5), rotation=(0.0, 0.5, -1.0))


def test_operator_reads_its_own_device() -> None:
    """The operator reads input/<device> and nothing else."""
    assert Operator(device="pad").reads == (keys.INPUT("pad"),)


def test_operator_without_input_is_empty() -> None:
    """No input key in the snapshot (no sample latched yet) gives an empty contribution."""
    assert dict(Operator(device="pad").step(Snapshot(0, {}))) == {}
    assert dict(Operator(device="pad").step(operator_snapshot("other", (1.0, 0.0, 0.0)))) == {}


def test_operator_at_rest_is_empty() -> None:
    """A device at rest (all axes 0) gives an empty contribution."""
    assert dict(Operator(device="pad").step(operator_snapshot("pad", (0.0, 0.0, 0.0)))) == {}


def test_operator_refuses_negative_gains() -> None:
    """A negative gain is refused, naming both gains."""
    with pytest.raises(InvalidParameter) as info:
        Operator(gain=-1.0)
    assert str(info.value) == "gains must be >= 0, got gain=-1.0, rotation_gain=1.0"


# --- simple agents -------------------------------------------------------------------------------------------------


def test_idle_answers_with_nothing() -> None:
    """Idle's contribution is empty."""
    assert dict(Idle().step(Snapshot(0, {}))) == {}


def test_constant_pushes_with_its_motion() -> None:
    """Constant asks for its fixed motion on the leader every tick."""
    agent = Constant(translation=[0, 1, 0], rotation=[0.5, 0, 0])
    assert motion(agent.step(Snapshot(0, {}))) == m.Motion(translation=(0.0, 1.0, 0.0), rotation=(0.5, 0.0, 0.0))


def test_repulsion_moves_the_named_arm_joints_out_of_contact() -> None:
    """With `joints`, the repulsion of an articulated leader also moves those joints, in Δ_or units,
    and a small step along its request lowers the collision cost."""
    from ardoise.agents.repulsion import Repulsion
    from ardoise.sim.model.models import build as build_model

    model = build_model("manikin_bottle")
    arm = ["right_shoulder_Z", "right_shoulder_X", "right_shoulder_Y", "right_elbow_Z", "right_elbow_Y", "right_wrist_Z", "right_wrist_X"]
    frame = model.frame_pose(model.neutral(), "bottle")
    beside = frame.position + [0.06 + 0.05 - 0.01, 0.0, 0.0]  # a block touching the bottle's side, 1 cm deep
    sc = m.Scene(
        tick=0,
        name="arm",
        leader="manikin",
        bodies=[
            m.Body(name="manikin", shape=m.Articulated(model="manikin_bottle"), pose=m.Pose((0.0, 0.0, 0.0)), static=False),
            m.Body(name="block", shape=m.Box(size=(0.1, 0.1, 0.1)), pose=m.Pose(tuple(beside.tolist()))),
        ],
        target=m.Target(pose=m.Pose((1.0, 0.0, 1.0))),
    )
    q = model.neutral()
    agent = Repulsion(margin_m=0.03, joints=arm, body="manikin")
    snap = Snapshot(4, {keys.SCENE: sc, keys.POSES: m.Poses(tick=4, poses={}), keys.JOINTS: m.Joints(tick=4, positions={"manikin": q.tolist()}), keys.CONTROL: control(4)}, control(4))
    c = agent.step(snap)
    c.check("repulsion", tuple(agent.writes))
    deltas = c[keys.JOINT_MOTION("manikin")].deltas
    assert set(deltas) == set(arm) and any(abs(v) > 0 for v in deltas.values())
    from ardoise.sim.geometry.skin import SkinCollision

    skin = SkinCollision(sc, "manikin", model)
    moved = q.copy()
    for name, v in deltas.items():
        moved[model.names.index(name)] += 0.1 * v * DELTA_OR
    t = c[keys.LEADER_MOTION].translation
    moved[0] += 0.1 * t[0] * DELTA_POS
    moved[1] += 0.1 * t[1] * DELTA_POS
    assert skin.signed_distance(moved) > skin.signed_distance(q)


def test_repulsion_with_joints_needs_the_body() -> None:
    from ardoise.agents.repulsion import Repulsion

    with pytest.raises(InvalidParameter, match="needs body"):
        Repulsion(joints=["right_elbow_Z"])


def test_attraction_puts_the_target_ahead_and_to_the_side_for_a_frame_goal() -> None:
    """For an articulated leader with a frame goal, the trunk goes to standoff_m ahead of the target
    and lateral_m to its side; face: approach turns it along the target's z axis."""
    from ardoise.sim.model.rotations import rpy_to_quat

    along_x = tuple(float(v) for v in rpy_to_quat(0.0, math.pi / 2, 0.0))  # z axis along +x
    sc = m.Scene(
        tick=0,
        name="stance",
        leader="manikin",
        bodies=[m.Body(name="manikin", shape=m.Articulated(model="manikin"), pose=m.Pose((0.0, 0.0, 0.0)), static=False)],
        target=m.Target(pose=m.Pose((2.0, 1.0, 1.0), along_x), frame="eye"),
    )
    start = m.Pose((0.0, 0.0, 0.0), (0.0, 0.0, math.sin(0.2), math.cos(0.2)))
    snap = Snapshot(1, {keys.SCENE: sc, keys.POSES: m.Poses(tick=1, poses={"manikin": start}), keys.CONTROL: control(1)}, control(1))
    motion = Attraction(standoff_m=0.5, lateral_m=-0.2, face="approach").step(snap)[keys.LEADER_MOTION]
    # the stance: 0.5 m behind the target along +x and 0.2 m to its left (the target on the right), facing +x
    assert np.asarray(motion.translation) * DELTA_POS == pytest.approx([1.5, 1.2, 0.0])
    assert motion.rotation[2] * DELTA_OR == pytest.approx(-0.4)
    with pytest.raises(InvalidParameter, match="face must be"):
        Attraction(face="sideways")
