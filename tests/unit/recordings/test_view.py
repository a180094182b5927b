"""The Rerun view's mapping, without a bus: hand-made messages -> an .rrd, read back.

SceneView(rec) <- Scene, Poses, Joints, Collision, ControlState, Contribution, AgentMemo
    └── rec.save(tmp/x.rrd) ──▶ read_rrd ──▶ entities, columns by tick
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("rerun")

from ardoise.bus import codec, keys
from ardoise.bus import messages as m
from ardoise.recordings.view import SEGMENT, SceneView, column_at, cone_rays, read_rrd, recording_stream
from ardoise.recordings.view_live import Conflator

IDENTITY = (0.0, 0.0, 0.0, 1.0)


def _scene() -> m.Scene:
    tri = m.Mesh(vertices=[(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)], triangles=[(0, 1, 2)])
    return m.Scene(
        tick=0,
        name="t",
        leader="ball",
        bodies=[
            m.Body("wall", m.Box((0.1, 2.0, 2.0)), m.Pose((2.0, 0.0, 1.0))),
            m.Body("pipe", m.Cylinder(0.05, 1.0), m.Pose((0.0, 1.0, 1.0))),
            m.Body("plate", tri, m.Pose((0.0, -1.0, 0.0))),
            m.Body("manikin", m.Articulated("manikin"), m.Pose((-1.0, 0.0, 0.0)), static=False),
            m.Body("ball", m.Sphere(0.1), m.Pose((0.0, 0.0, 1.0)), static=False),
        ],
        target=m.Target(pose=m.Pose((1.0, 0.0, 1.0))),
    )


def _write(tmp_path, messages) -> dict:
    rec = recording_stream("ardoise-test", "unit")
    rrd = tmp_path / "v.rrd"
    rec.save(str(rrd))
    view = SceneView(rec)
    for name, msg in messages:
        view.handle(name, msg)
    rec.flush()
    rec.disconnect()
    return read_rrd(rrd)


def _q(manikin) -> list[float]:
    q = manikin.neutral()
    q[0] = -1.0
    return q.tolist()


def test_scene_bodies_poses_skin_and_series(tmp_path) -> None:
    from ardoise.sim.model import models

    manikin = models.build("manikin")
    msgs: list[tuple[str, m.Message]] = [(keys.SCENE.name, _scene())]
    msgs.append((keys.CONTROL.name, m.ControlState(tick=0, delta_pos=0.01, delta_or=0.02, agents={"push": m.AgentControl(rate=3, paused=True)})))
    for t in range(3):
        msgs.append((keys.TICK.name, m.Tick(tick=t, sim_time_ns=t * 10_000_000, due=["push"], versions={})))
        msgs.append((keys.POSES.name, m.Poses(tick=t, poses={"ball": m.Pose((0.1 * t, 0.0, 1.0)), "manikin": m.Pose((-1.0, 0.0, 0.0))})))
        msgs.append((keys.JOINTS.name, m.Joints(tick=t, positions={"manikin": _q(manikin)})))
        msgs.append((keys.COLLISION.name, m.Collision(tick=t, in_collision=t == 2, penetration_m=0.01 * (t == 2), clearance_m=0.5 - 0.1 * t, contacts=["wall"] if t == 2 else [])))
        msgs.append((keys.CONTRIBUTION("push").name, m.Contribution(tick=t, agent="push", deltas={"motion/leader": m.Motion(translation=(3.0, 4.0, 0.0))})))
    msgs.append((keys.AGENT_MEMO("push").name, m.AgentMemo(tick=1, agent="push", values={"cone_rad": 0.05})))
    e = _write(tmp_path, msgs)

    for body, column in (("wall", "Boxes3D:half_sizes"), ("pipe", "Cylinders3D:radii"), ("plate", "Mesh3D:vertex_positions"), ("ball", "Ellipsoids3D:half_sizes")):
        assert any(column in c for c in e[f"/world/bodies/{body}"]), body
    ball = column_at(e["/world/bodies/ball"], "Transform3D:translation")
    assert sorted(ball) == [0, 1, 2]
    assert np.allclose(ball[2][0], (0.2, 0.0, 1.0), atol=1e-6)
    times = column_at(e["/world/bodies/ball"], "sim_time")
    assert times[2].total_seconds() == pytest.approx(0.02)
    assert column_at(e["/world/bodies/wall"], "Transform3D:translation") == {}  # static: no tick
    assert any(np.allclose(c.get("Transform3D:translation", [[0, 0, 0]])[0], (2.0, 0.0, 1.0)) for c in e["/world/bodies/wall"])

    # the skin: one capsule per capsule part, placed so that its centre is the fcl object's
    caps = e["/world/bodies/manikin/skin/capsules"]
    lengths = column_at(caps, "Capsules3D:lengths")[1]
    translations = column_at(caps, "Capsules3D:translations")[1]
    quats = column_at(caps, "Capsules3D:quaternions")[1]
    objects = [obj for (_f, obj), g in zip(manikin.collision_objects(np.asarray(_q(manikin))), manikin.part_geometries) if type(g).__name__ == "Capsule"]
    assert len(lengths) == len(objects) > 5
    from ardoise.sim.model.rotations import quat_to_matrix

    for obj, length, base, qq in zip(objects, lengths, translations, quats):
        centre = np.asarray(base) + quat_to_matrix(np.asarray(qq, float)) @ np.array([0.0, 0.0, length / 2])
        assert np.allclose(centre, obj.getTranslation(), atol=1e-5)
    sight = column_at(e["/world/bodies/manikin/sight"], "LineStrips3D:strips")[0][0]
    assert np.allclose(sight[0], manikin.sight(np.asarray(_q(manikin))).position, atol=1e-5)
    assert np.allclose(sight[-1], (1.0, 0.0, 1.0))
    assert "/world/bodies/manikin/sight/cone" in e  # after the memo gave cone_rad

    assert "/world/target" in e
    strip = column_at(e["/world/trajectory/0"], "LineStrips3D:strips")
    assert len(strip[2][0]) == 3  # the path grows one point a tick

    assert column_at(e["/collision/clearance_m"], "Scalars:scalars")[2] == pytest.approx([0.3])
    assert column_at(e["/collision/penetration_m"], "Scalars:scalars")[2] == pytest.approx([0.01])
    assert "wall" in column_at(e["/collision/contacts"], "TextLog:text")[2][0]
    assert column_at(e["/agents/push/translation"], "Scalars:scalars")[1] == pytest.approx([5.0])
    assert column_at(e["/agents/push/rate"], "Scalars:scalars")[0] == pytest.approx([3.0])
    assert column_at(e["/agents/push/paused"], "Scalars:scalars")[0] == pytest.approx([1.0])
    assert column_at(e["/agents/push/memo/cone_rad"], "Scalars:scalars")[1] == pytest.approx([0.05])


def test_trajectory_is_logged_in_bounded_segments(tmp_path) -> None:
    scene = _scene()
    msgs: list[tuple[str, m.Message]] = [(keys.SCENE.name, scene)]
    n = SEGMENT + 20
    msgs += [(keys.POSES.name, m.Poses(tick=t, poses={"ball": m.Pose((0.01 * t, 0.0, 1.0))})) for t in range(n)]
    e = _write(tmp_path, msgs)
    first = column_at(e["/world/trajectory/0"], "LineStrips3D:strips")
    second = column_at(e["/world/trajectory/1"], "LineStrips3D:strips")
    assert max(len(s[0]) for s in first.values()) == SEGMENT
    assert max(len(s[0]) for s in second.values()) == n - SEGMENT + 1  # starts where the first ended
    assert first[SEGMENT - 1][0][-1] == second[SEGMENT][0][0]


def test_cone_rays_make_the_half_angle_with_the_axis() -> None:
    axis = np.array([0.0, 1.0, 0.0])
    rays = cone_rays(np.zeros(3), axis, 0.1, 2.0)
    for a, b in rays[:-1]:
        d = np.asarray(b) - np.asarray(a)
        assert np.linalg.norm(d) == pytest.approx(2.0)
        assert math.acos(d @ axis / 2.0) == pytest.approx(0.1)


def test_payloads_of_keys_not_shown_are_counted_not_logged(tmp_path) -> None:
    rec = recording_stream("ardoise-test", "unit2")
    rec.save(str(tmp_path / "x.rrd"))
    view = SceneView(rec)
    view.handle_payload("agent/a/info", codec.encode(m.AgentInfo(tick=0, agent="a", kind="k", reads=[], writes=[])))
    view.handle_payload("no/such/key", b"{}")
    view.handle_payload(keys.SCENE.name, codec.encode(_scene()))
    rec.disconnect()
    assert (view.logged, view.skipped) == (1, 2)


def test_conflator_keeps_the_latest_per_key_and_counts_drops() -> None:
    c = Conflator(max_keys=3)
    for t in range(5):
        c.offer(keys.POSES.name, f"p{t}".encode())
    c.offer(keys.SCENE.name, b"s")
    c.offer(keys.TICK.name, b"t")
    c.offer("agent/x/contribution", b"over the bound")
    assert c.take() == [(keys.SCENE.name, b"s"), (keys.TICK.name, b"t"), (keys.POSES.name, b"p4")]
    assert (c.received, c.dropped) == (8, 5)
    assert c.take() == []
    assert not c.ended.is_set()
    c.offer(keys.OUTCOME.name, b"o")
    assert c.ended.is_set()


def test_conflator_skips_a_sample_identical_to_the_last_logged() -> None:
    """Sampling a paused run offers the same bytes again: they are not logged twice."""
    c = Conflator()
    c.offer(keys.TICK.name, b"t1")
    assert c.take() == [(keys.TICK.name, b"t1")]
    c.offer(keys.TICK.name, b"t1")
    assert c.take() == [] and c.unchanged == 1
    c.offer(keys.TICK.name, b"t2")
    assert c.take() == [(keys.TICK.name, b"t2")]
    assert (c.received, c.dropped, c.unchanged) == (3, 0, 1)


def _contribution(agent: str, tick: int) -> m.Contribution:
    return m.Contribution(tick=tick, agent=agent, deltas={"motion/leader": m.Motion(translation=(0.01 * tick, 0.0, 0.0))})


def test_sample_schedule_asks_for_the_slow_keys_twice_a_second_and_joints_only_when_needed() -> None:
    from ardoise.recordings.view_live import SampleSchedule

    now = [0.0]
    s = SampleSchedule("r", slow_s=0.5, clock=lambda: now[0])
    names = lambda exprs: [e.removeprefix(f"{keys.PREFIX}/r/") for e in exprs]  # noqa: E731
    every = [keys.TICK.name, keys.POSES.name, keys.COLLISION.name]
    slow = [keys.CONTROL.name, "agent/*/memo"]
    assert names(s.due(None)) == every + [keys.JOINTS.name] + slow  # no scene yet: joints too
    now[0] = 0.2
    assert names(s.due(False)) == every  # no articulated body; the slow keys not due
    now[0] = 0.5
    assert names(s.due(True)) == every + [keys.JOINTS.name] + slow
    assert sorted(names(s.all)) == sorted(every + [keys.JOINTS.name] + slow)


class _Payload:
    def __init__(self, data: bytes) -> None:
        self._data = data

    def to_bytes(self) -> bytes:
        return self._data


class _Sample:
    """Stands in for a zenoh sample: a key expression and a payload."""

    def __init__(self, key_expr: str, payload: bytes) -> None:
        self.key_expr, self.payload = key_expr, _Payload(payload)


class _Session:
    """Stands in for a bus's zenoh session: records the subscribers declared and undeclared."""

    def __init__(self) -> None:
        self.declared: list[tuple[str, object]] = []
        self.undeclared = 0

    def subscription(self, expr: str, callback):  # type: ignore[no-untyped-def]
        self.declared.append((expr, callback))
        session = self

        class Sub:
            def undeclare(self) -> None:
                session.undeclared += 1

        return Sub()


class _Bus:
    run = "r"

    def __init__(self) -> None:
        self.session = _Session()

    def subscription(self, expr: str, callback):  # type: ignore[no-untyped-def]
        return self.session.subscription(expr, callback)


def test_contribution_sampler_takes_one_of_each_agent_then_unsubscribes() -> None:
    """A window opens when due, keeps the first contribution of each expected agent, closes
    once it has them all (or at wait_s), and the next one opens a period later."""
    from ardoise.recordings.view_live import ContributionSampler

    now = [0.0]
    bus, buffer = _Bus(), Conflator()
    s = ContributionSampler(bus, buffer, hz=1.0, wait_s=0.5, clock=lambda: now[0])
    s.step(set())
    assert bus.session.declared == []  # no agent to wait for: no window
    s.step({"push", "pull"})
    ((expr, deliver),) = bus.session.declared
    assert expr == keys.CONTRIBUTION.wildcard("r")
    head = f"{keys.PREFIX}/r/"
    for agent, tick in (("push", 1), ("push", 2), ("idle", 2), ("pull", 3)):
        deliver(_Sample(head + keys.CONTRIBUTION(agent).name, codec.encode(_contribution(agent, tick))))
    assert [n for n, _p in buffer.take()] == [keys.CONTRIBUTION("push").name, keys.CONTRIBUTION("pull").name]
    now[0] = 0.05
    s.step({"push", "pull"})
    assert bus.session.undeclared == 1  # complete: closed at the next step
    now[0] = 0.5
    s.step({"push", "pull"})
    assert len(bus.session.declared) == 1  # not due before a period
    now[0] = 1.0
    s.step({"push", "pull"})
    assert len(bus.session.declared) == 2
    now[0] = 1.2
    s.step({"push", "pull"})
    assert bus.session.undeclared == 1  # still waiting, within wait_s
    now[0] = 1.5
    s.step({"push", "pull"})
    assert bus.session.undeclared == 2 and s.samples == 2  # late: closed without them
