"""The outcome report, on a hand-built recording (no bus, no processes).

::

    manikin (leader, at the origin, facing +x)        eye ─────[screen]─────▶ target, 2 m ahead at eye height
    ticks 0..9: the neck goes through known angles;   the screen (movable) leaves the sight line at tick 3
    one agent, "look", due every tick but the last; its contribution at tick 5 carries an error

Written with ``McapSink`` as the recorder writes a run: one message per change, at its tick.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from ardoise.bus import codec, keys
from ardoise.bus import messages as m
from ardoise.bus.mcapfile import McapSink, RecordingError
from ardoise.errors import InvalidParameter
from ardoise.recordings.report.measures import RULA_NECK_HIGH
from ardoise.recordings.report.scenario import load, report, rula_neck_score, write
from ardoise.sim.model.models import build

DT_NS = 10_000_000
LAST = 9
# tick: (α_b, β_b, θ_b) [deg] from that tick on
NECK = {0: (0.0, 0.0, 0.0), 2: (15.0, 0.0, 0.0), 4: (25.0, 0.0, 0.0), 6: (-10.0, 0.0, 0.0), 7: (5.0, 0.0, 15.0), 8: (5.0, 15.0, 12.0)}
SCORES = [1, 1, 2, 2, 3, 3, 4, 2, 3, 3]  # RULA neck score of each tick 0..9
STEP_X = 0.1  # the manikin steps forward at tick 8 [m]
CLEAR_AT = 3  # the screen leaves the sight line at this tick


def held(table: dict[int, tuple], t: int) -> tuple:
    return table[max(k for k in table if k <= t)]


def _scene(eye: np.ndarray) -> m.Scene:
    target = m.Target(m.Pose(tuple(float(v) for v in eye + (2.0, 0.0, 0.0))))
    bodies = [
        m.Body("manikin", m.Articulated("manikin"), m.Pose((0.0, 0.0, 0.0)), static=False),
        m.Body("screen", m.Box((0.05, 0.6, 0.6)), m.Pose(tuple(float(v) for v in eye + (1.0, 0.0, 0.0))), static=False),
    ]
    return m.Scene(tick=0, name="look", leader="manikin", bodies=bodies, target=target)


@pytest.fixture(scope="module")
def manikin_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, m.Scene]:
    """The recording of the diagram above; returns (its path, its scene)."""
    model = build("manikin")
    eye = model.sight(model.neutral()).position
    scene = _scene(eye)
    path = tmp_path_factory.mktemp("report") / "look.mcap"
    sink = McapSink(path, {"run_id": "look-1", "mode": "lockstep", "dt_ns": str(DT_NS)})

    def put(key: keys.Key, msg: m.Message) -> None:
        sink.write(key, msg.tick * DT_NS, codec.encode(msg))

    put(keys.SCENE, scene)
    screen = scene.bodies[1].pose
    for t in range(LAST + 1):
        x = STEP_X if t >= 8 else 0.0
        if t in NECK or t == 8:
            q = model.neutral()
            q[0] = x
            q[model.head_index] = np.radians(held(NECK, t))
            put(keys.JOINTS, m.Joints(tick=t, positions={"manikin": q.tolist()}))
        if t in (0, CLEAR_AT, 8):
            at = screen if t < CLEAR_AT else m.Pose((screen.position[0], 2.0, screen.position[2]))
            put(keys.POSES, m.Poses(tick=t, poses={"manikin": m.Pose((x, 0.0, 0.0)), "screen": at}))
        if t in (0, 3, 4):
            c = {0: (False, 0.0, 0.5), 3: (True, 0.02, 0.0), 4: (False, 0.0, 0.3)}[t]
            put(keys.COLLISION, m.Collision(tick=t, in_collision=c[0], penetration_m=c[1], clearance_m=c[2], contacts=["screen"] if c[0] else []))
        due = ["look"] if t < LAST else []
        put(keys.TICK, m.Tick(tick=t, sim_time_ns=t * DT_NS, due=due, versions={}, stop=t == LAST))
        if due:
            put(keys.CONTRIBUTION("look"), m.Contribution(tick=t, agent="look", error="ValueError: no" if t == 5 else ""))
    final = float(np.linalg.norm(np.array([STEP_X, 0.0, 0.0]) - scene.target.pose.position))
    put(keys.OUTCOME, m.Outcome(tick=LAST, reached=False, ticks=LAST, path_length_m=STEP_X, min_clearance_m=0.3, max_penetration_m=0.02, final_distance_m=final))
    sink.close({"complete": "true"})
    return path, scene


@pytest.mark.parametrize(
    ("degrees", "score"),
    [
        ((5, 0, 0), 1),
        ((0, 0, 0), 1),
        ((10, 0, 0), 1),
        ((15, 0, 0), 2),
        ((20, 0, 0), 2),
        ((30, 0, 0), 3),
        ((-10, 0, 0), 4),
        ((5, 0, 15), 2),
        ((5, 15, 0), 2),
        ((5, 0, -15), 2),
        ((5, -15, 0), 2),
        ((30, 15, 15), 5),
        ((-10, 15, 15), 6),
        ((5, 10, 10), 1),
    ],
)
def test_rula_neck_score(degrees: tuple[float, float, float], score: int) -> None:
    """RULA step 9: flexion 0-10° → 1, 10-20° → 2, > 20° → 3, extension → 4; twisted (|θ_b| > 10°) and side-bent (|β_b| > 10°) add 1 each."""
    assert rula_neck_score(*(math.radians(d) for d in degrees)) == score


def test_rula_neck_score_refuses_nan() -> None:
    """A NaN angle is refused, naming what was expected."""
    with pytest.raises(InvalidParameter, match=r"expected finite neck angles \(α_b, β_b, θ_b\) \[rad\]"):
        rula_neck_score(math.nan, 0.0, 0.0)


def test_neck_scores_of_known_angles(manikin_run: tuple[Path, m.Scene]) -> None:
    """A hand-built joints sequence gives exactly the RULA scores of its angles, tick by tick, held between changes."""
    neck = report(load(manikin_run[0])).data["articulated"]["manikin"]["neck_score"]
    assert neck["series"] == SCORES
    assert neck["max"] == 4 and neck["mean"] == pytest.approx(np.mean(SCORES))
    assert neck["fraction_high"] == pytest.approx(np.mean(np.array(SCORES) >= RULA_NECK_HIGH))


def test_head_dispersion_from_neutral(manikin_run: tuple[Path, m.Scene]) -> None:
    """RMS over ticks of each head angle's deviation from neutral; overall, the RMS of the deviation's norm [deg]."""
    a = report(load(manikin_run[0])).data["articulated"]["manikin"]
    angles = np.array([held(NECK, t) for t in range(LAST + 1)])
    per_joint = np.sqrt((angles**2).mean(axis=0))
    assert list(a["dispersion_deg"]["per_joint"].values()) == pytest.approx(per_joint, abs=1e-3)
    assert a["dispersion_deg"]["overall"] == pytest.approx(math.sqrt((angles**2).sum(axis=1).mean()), abs=1e-3)
    assert list(a["max_abs_deviation_deg"].values()) == pytest.approx([25.0, 15.0, 15.0])
    assert a["lower_deg"] == [-60.0, -40.0, -70.0] and a["upper_deg"] == [50.0, 40.0, 70.0]


def test_visibility_follows_the_screen_and_the_field_of_view(manikin_run: tuple[Path, m.Scene]) -> None:
    """Hidden while the screen cuts the sight line; seen after, except where the target leaves the field of view."""
    rec = load(manikin_run[0])
    v = report(rec).data["visibility"]
    assert v["viewer"] == "manikin" and v["excluded"] == ["manikin"]
    assert v["fraction_unobstructed"] == 0.7 and v["blocked_by"] == {"screen": 0.3}
    assert v["fraction_in_field_of_view"] == 1.0 and v["fraction_visible"] == 0.7 and v["first_visible_tick"] == CLEAR_AT
    narrow = report(rec, fov_half_angle_deg=20.0)  # flexed 25°, ticks 4 and 5 look below the target
    assert narrow.data["visibility"]["fraction_visible"] == 0.5
    assert narrow.series.visible.tolist() == [t >= CLEAR_AT and t not in (4, 5) for t in range(LAST + 1)]


def test_leader_collision_and_agents_agree_with_the_recording(manikin_run: tuple[Path, m.Scene]) -> None:
    """Path length from the poses, clearance and penetration from world/collision, contributions and errors per agent."""
    d = report(load(manikin_run[0])).data
    assert (d["ticks"], d["reached"], d["sim_time_s"], d["complete"]) == (LAST, False, 0.09, True)
    assert d["path_length_m"] == pytest.approx(STEP_X) and d["final_distance_m"] == pytest.approx(d["outcome"]["final_distance_m"])
    assert (d["min_clearance_m"], d["max_penetration_m"], d["ticks_in_collision"]) == (0.3, 0.02, 1)
    assert d["agents"] == {"look": {"applied": LAST, "errors": 1, "due": LAST, "late": 0, "last_error": "ValueError: no"}}
    assert d["wall_time_s"] is None and any(n.startswith("wall time: not in the recording") for n in d["notes"])


def test_a_rigid_scene_has_no_head_or_visibility(tmp_path: Path) -> None:
    """Without an articulated body, the head and visibility measures are null, and a note says why."""
    path = tmp_path / "ball.mcap"
    sink = McapSink(path, {"run_id": "ball-1", "mode": "lockstep", "dt_ns": str(DT_NS)})
    ball = m.Body("ball", m.Sphere(0.1), m.Pose((0.0, 0.0, 0.0)), static=False)
    scene = m.Scene(tick=0, name="ball", leader="ball", bodies=[ball], target=m.Target(m.Pose((1.0, 0.0, 0.0))))
    for msg, key in ((scene, keys.SCENE), (m.Tick(tick=0, sim_time_ns=0, due=[], versions={}, stop=True), keys.TICK)):
        sink.write(key, 0, codec.encode(msg))
    sink.close({})
    d = report(load(path)).data
    assert d["articulated"] is None and d["visibility"] is None and d["reached"] is None
    assert "articulated and visibility: null, the scene has no articulated body (no head, no eye or camera)" in d["notes"]
    assert "no run/outcome in the recording (the run was cut short?): reached is null" in d["notes"]


def test_write_gives_json_and_png_beside_the_recording(manikin_run: tuple[Path, m.Scene], tmp_path: Path) -> None:
    """``write`` puts <stem>.report.json and a real PNG in the folder asked for, with the wall time given."""
    files = write(manikin_run[0], out_dir=tmp_path / "out", wall_s=1.23456, wall_source="a test")
    assert files.json == tmp_path / "out" / "look.report.json" and files.png == tmp_path / "out" / "look.report.png"
    data = json.loads(files.json.read_text(encoding="utf-8"))
    assert data == files.report.data and (data["wall_time_s"], data["wall_time_source"]) == (1.235, "a test")
    assert data["schema"] == "ardoise.report/1"
    png = files.png.read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000


def test_missing_or_foreign_files_are_clear_errors(tmp_path: Path) -> None:
    """A missing path, a folder, a file that is not MCAP: the error names the path and what was expected."""
    with pytest.raises(RecordingError, match=r"nope\.mcap: no such recording \(expected an \.mcap file written by ardoise\)"):
        load(tmp_path / "nope.mcap")
    with pytest.raises(RecordingError, match=r": not a file \(expected an \.mcap recording written by ardoise\)"):
        load(tmp_path)
    text = tmp_path / "notes.txt"
    text.write_text("hello")
    with pytest.raises(RecordingError, match=r"notes\.txt: not an MCAP file \(expected an \.mcap recording written by ardoise.*got b'hello'"):
        write(text)


def test_a_field_of_view_outside_its_range_is_refused(manikin_run: tuple[Path, m.Scene]) -> None:
    """The field-of-view half angle must be in (0, 180] degrees."""
    with pytest.raises(InvalidParameter, match=r"fov_half_angle_deg must be in \(0, 180\] degrees, got 0.0"):
        report(load(manikin_run[0]), fov_half_angle_deg=0.0)
