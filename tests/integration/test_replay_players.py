"""A run with five mocap players and no physics replays to its last tick, every time.

    five BVH players (the drilling gesture) ──mocap frames──▶ sim ◀── an agent
    recording ──replay --verify --times 20──▶ sim + agent ──▶ 20 recordings == the original

A replay once ended before the recorder had its last journals (7 of 17 tries lost the end
with "0 dropped" and exit code 0, on another machine; not reproduced on this one): the sim now
waits for the recorder's acknowledgement of the stop tick in replay too, with the recorder's
back-pressure, and this guards it.
"""

from __future__ import annotations

import json
from pathlib import Path

from ardoise.bus.mcapfile import read

from .conftest import SCENARIOS, cli, write_launch

PLAYERS = 5
GESTURE = SCENARIOS / "drilling"


def test_a_five_player_run_replays_to_its_last_tick_twenty_times(tmp_path: Path) -> None:
    devices = "".join(f"  - {{name: mocap{i}, kind: bvh, file: {GESTURE / 'gesture.bvh'}, mapping: {GESTURE / 'gesture.yaml'}}}\n" for i in range(PLAYERS))
    body = f"run: players\nmax_ticks: 120\nstop_on_goal: false\nscene: scene.yaml\nagents:\n  - {{name: watcher, kind: idle}}\ndevices:\n{devices}"
    path = write_launch(tmp_path / "run", body)
    rec = tmp_path / "players.mcap"
    p = cli("launch", str(path), "--out", str(tmp_path / "runs"), "--record", str(rec), "--no-report")
    assert p.returncode == 0, p.stdout + p.stderr
    original = read(rec)
    assert original.summary["complete"] == "true"
    assert [json.loads(r.payload)["tick"] for r in original.topic("tick")] == list(range(121))
    assert all(len(original.topic(f"input/mocap{i}/frame")) >= 100 for i in range(PLAYERS))  # a frame a tick (unchanged ones are not published again)
    p = cli("replay", str(rec), "--verify", "--times", "20", "--out", str(tmp_path / "replays"), timeout=600)
    assert p.returncode == 0, p.stdout + p.stderr
    lines = [line for line in p.stdout.splitlines() if line.startswith("replay ")]
    assert len(lines) == 20 and all("identical" in line and "over 121 ticks" in line for line in lines), p.stdout
    for replayed in sorted((tmp_path / "replays").glob("*.mcap")):
        r = read(replayed)
        assert r.summary["complete"] == "true" and r.summary["dropped_total"] == "0", replayed
        assert [json.loads(x.payload)["tick"] for x in r.topic("tick")] == list(range(121)), replayed
