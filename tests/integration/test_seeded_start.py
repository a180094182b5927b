"""Seeded start poses end to end: `--seed` draws the leader's start, the recording keeps it, replay matches.

scene.yaml (start_jitter) ──seed 7──▶ sim ──world/scene (drawn start)──▶ agents, recorder ──▶ run.mcap
run.mcap ──replay --verify──▶ sim (recorded scene) + agents ──▶ identical bytes
"""

from __future__ import annotations

import json
from pathlib import Path

from ardoise.bus import codec, keys
from ardoise.bus.mcapfile import read
from ardoise.sim.scene import load_scene

from .conftest import TRAP, cli


def recorded_scene(rec: Path):
    return codec.decode(keys.SCENE, read(rec).topic(keys.SCENE.name)[0].payload, "recording")


def leader_pose(scene):
    return next(b.pose for b in scene.bodies if b.name == scene.leader)


def test_seed_draws_the_recorded_start_and_replays_bit_exact(tmp_path: Path) -> None:
    """`ardoise run trap --seed 7` records the drawn start (not the file's), its seed, and replays byte for byte."""
    rec = tmp_path / "seed7.mcap"
    p = cli("run", "trap", "--seed", "7", "--max-ticks", "5", "--out", str(tmp_path / "runs"), "--record", str(rec), "--quiet")
    assert p.returncode == 0, p.stdout + p.stderr
    scene = recorded_scene(rec)
    assert leader_pose(scene) != leader_pose(load_scene(TRAP / "scene.yaml"))
    assert leader_pose(scene) == leader_pose(load_scene(TRAP / "scene.yaml", seed=7))
    assert read(rec).run["seed"] == "7"
    assert json.loads(read(rec).run["launch_json"])["spec"]["seed"] == 7
    v = cli("replay", str(rec), "--verify", "--out", str(tmp_path / "replays"))
    assert v.returncode == 0, v.stdout + v.stderr
    assert "identical" in v.stdout


def test_negative_seed_is_refused(tmp_path: Path) -> None:
    """`--seed -1` is refused by the command line before anything starts."""
    p = cli("run", "trap", "--seed", "-1", "--out", str(tmp_path / "runs"))
    assert p.returncode == 2
    assert "--seed: expected an integer >= 0, got -1" in p.stderr
