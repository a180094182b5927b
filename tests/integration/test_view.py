"""The Rerun view of real runs, through the real command line.

ardoise run visibility|trap --record r.mcap ──▶ ardoise view r.mcap --rrd r.rrd ──▶ read back
ardoise run visibility --view ──▶ <out>/<run-id>/view.rrd (the live, rate-limited view, one more child)
ardoise run trap --view: the live view samples the sim's store at 30 Hz, whatever the tick rate
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

pytest.importorskip("rerun")

from ardoise.bus.mcapfile import read
from ardoise.recordings.view import column_at, read_rrd

from .conftest import cli, scenario_variant

TICKS = 40


def _run_and_view(tmp_path, scenario: str) -> tuple[dict, object]:
    rec, rrd = tmp_path / "r.mcap", tmp_path / "r.rrd"
    p = cli("run", scenario, "--max-ticks", str(TICKS), "--out", str(tmp_path / "runs"), "--record", str(rec), "--quiet", "--no-report")
    assert p.returncode == 0, p.stdout + p.stderr
    p = cli("view", str(rec), "--rrd", str(rrd))
    assert p.returncode == 0, p.stdout + p.stderr
    assert "messages logged" in p.stdout
    return read_rrd(rrd), read(rec)


def _recorded(recording, topic: str) -> dict[int, dict]:
    return {json.loads(r.payload)["tick"]: json.loads(r.payload) for r in recording.topic(topic)}


def test_visibility_run_viewed_from_its_recording(tmp_path) -> None:
    e, recording = _run_and_view(tmp_path, "visibility")
    for body in ("skin_front", "skin_back", "bay_ceiling", "valve", "pipe"):
        assert f"/world/bodies/{body}" in e, body
    for path in (
        "/world/target",
        "/world/trajectory/0",
        "/world/bodies/manikin/skin/capsules",
        "/world/bodies/manikin/sight",
        "/world/bodies/manikin/sight/cone",
        "/collision/clearance_m",
        "/collision/penetration_m",
    ):
        assert path in e, path
    agents = json.loads(recording.run["launch_json"])["spec"]["agents"]
    for a in agents:
        for series in ("translation", "rotation", "joints", "rate", "paused"):
            assert f"/agents/{a['name']}/{series}" in e, (a["name"], series)
    assert "/agents/visual/memo/cone_rad" in e

    ticks = sorted(column_at(e["/collision/clearance_m"], "Scalars:scalars"))
    assert ticks == list(range(TICKS + 1))  # every tick of the run, from a recording

    # the manikin's base as logged = world/poses as recorded, at every tick it moved
    poses = _recorded(recording, "world/poses")
    logged = column_at(e["/world/bodies/manikin/base"], "Transform3D:translation")
    assert sorted(logged) == sorted(poses)
    for t, p in poses.items():
        assert np.allclose(logged[t][0], p["poses"]["manikin"]["position"], atol=1e-5), t
    # the skin has as many capsules as the model has capsule parts, at every tick with joints
    from ardoise.sim.model import models

    caps = column_at(e["/world/bodies/manikin/skin/capsules"], "Capsules3D:lengths")
    n = sum(type(g).__name__ == "Capsule" for g in models.build("manikin").part_geometries)
    assert sorted(caps) == sorted(_recorded(recording, "world/joints")) and all(len(v) == n for v in caps.values())
    clearance = _recorded(recording, "world/collision")
    assert np.allclose([column_at(e["/collision/clearance_m"], "Scalars:scalars")[t][0] for t in ticks], [clearance[t]["clearance_m"] for t in ticks], atol=1e-6)


def test_trap_run_viewed_from_its_recording(tmp_path) -> None:
    e, recording = _run_and_view(tmp_path, "trap")
    assert any("Cylinders3D:radii" in c for c in e["/world/bodies/bottle"])
    poses = _recorded(recording, "world/poses")
    logged = column_at(e["/world/bodies/bottle"], "Transform3D:translation")
    quats = column_at(e["/world/bodies/bottle"], "Transform3D:quaternion")
    t = max(poses)
    assert t > 0 and np.allclose(logged[t][0], poses[t]["poses"]["bottle"]["position"], atol=1e-5)
    assert np.allclose(quats[t], poses[t]["poses"]["bottle"]["orientation"], atol=1e-5)
    strips = column_at(e["/world/trajectory/0"], "LineStrips3D:strips")
    assert np.allclose(strips[max(strips)][0][-1], poses[t]["poses"]["bottle"]["position"], atol=1e-5)
    for a in ("repulsion", "attraction", "operator"):
        assert f"/agents/{a}/translation" in e


def test_launch_with_view_writes_the_live_view(tmp_path) -> None:
    rec = tmp_path / "r.mcap"
    p = cli("run", "visibility", "--max-ticks", "60", "--out", str(tmp_path / "runs"), "--record", str(rec), "--no-report", "--view")
    assert p.returncode == 0, p.stdout + p.stderr
    assert "[view] view:" in p.stdout, p.stdout
    (rrd,) = (tmp_path / "runs").glob("*/view.rrd")
    e = read_rrd(rrd)
    assert "/world/bodies/pipe" in e and "/world/target" in e  # the scene, even when it was published before the view joined
    ticks = set(column_at(e["/world/bodies/manikin/skin/capsules"], "Capsules3D:lengths"))
    run_ticks = {json.loads(r.payload)["tick"] for r in read(rec).topic("tick")}
    assert ticks and ticks <= run_ticks  # rate-limited: some of the run's ticks, none it did not have


def test_the_live_view_samples_the_run_at_its_own_rate(tmp_path) -> None:
    """The view asks for the latest state at most 30 times a second: what it receives and logs
    is bounded by its samples, not by the run's ticks, and each agent's contributions are sampled."""
    rec = tmp_path / "r.mcap"
    launch = scenario_variant(tmp_path / "long", "trap", stop_on_goal=False, max_ticks=3000)  # seconds long: the view joins it running
    p = cli("run", str(launch), "--out", str(tmp_path / "runs"), "--record", str(rec), "--no-report", "--view")
    assert p.returncode == 0, p.stdout + p.stderr
    line = re.search(r"\[view\] view: (\d+) messages received, (\d+) logged.*; (\d+) samples in ([\d.]+) s", p.stdout)
    assert line, p.stdout
    received, samples, took = int(line[1]), int(line[3]), float(line[4])
    assert samples <= 30 * took + 2
    assert received <= 12 * (samples + 2)  # a handful of keys a sample; subscribed, it would be several a tick
    (rrd,) = (tmp_path / "runs").glob("*/view.rrd")
    e = read_rrd(rrd)
    logged = set(column_at(e["/world/bodies/bottle"], "Transform3D:translation"))
    run_ticks = {json.loads(r.payload)["tick"] for r in read(rec).topic("tick")}
    assert logged and logged <= run_ticks and len(logged) <= samples + 2
    for a in ("repulsion", "attraction", "operator"):
        assert f"/agents/{a}/translation" in e, a  # sampled contributions
