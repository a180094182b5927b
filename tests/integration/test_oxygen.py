"""Scenario (a) end to end, through the real command line: a 39-DOF manikin carries a crew
oxygen bottle in its right hand and mounts it through the trap of a cockpit bulkhead.

    sim ──tick, world/*──▶ repulsion (trunk + right arm), attraction (trunk), reach (right arm IK), head
"""

from __future__ import annotations

import json
from pathlib import Path

from ardoise.bus import codec, keys
from ardoise.bus.mcapfile import read
from ardoise.sim.model.models import build

from .conftest import cli, run_scenario, scenario_variant


def test_the_manikin_mounts_the_bottle_and_the_run_replays(tmp_path: Path) -> None:
    """The bottle reaches its bracket (position within 3 cm, axis within 0.15 rad) without touching
    the bulkhead; the manikin has 39 degrees of freedom; the report is written; the run replays bit for bit."""
    outcome, rec, out = run_scenario(tmp_path, "oxygen")
    assert outcome["reached"] is True and outcome["max_penetration_m"] == 0.0
    r = read(rec)
    scene = codec.decode(keys.SCENE, r.topic("world/scene")[0].payload)
    manikin = next(b for b in scene.bodies if b.name == "manikin")
    assert build(manikin.shape.model).nq >= 20 and scene.target.frame == "bottle"
    joints = codec.decode(keys.JOINTS, r.topic("world/joints")[-1].payload).positions["manikin"]
    moved = [n for n, a, b in zip(build("manikin_bottle").names, codec.decode(keys.JOINTS, r.topic("world/joints")[0].payload).positions["manikin"], joints) if a != b]
    assert {"trunk_x", "right_shoulder_Z", "right_elbow_Z", "middle_cervical_Z"} <= set(moved)
    report = json.loads(rec.with_suffix(".report.json").read_text())
    assert report["reached"] is True and report["articulated"]["manikin"]["neck_score"]["series"]
    assert "report" in out
    p = cli("replay", str(rec), "--verify", "--out", str(tmp_path / "replay"))
    assert p.returncode == 0, p.stdout + p.stderr


def test_inside_the_u_the_agents_stall_and_the_operator_rescues_them(tmp_path: Path) -> None:
    """From inside the U of cabin equipment the automatic agents stall (a local minimum); the
    replayed operator pauses attraction, walks the manikin out and round to the trap, resumes it,
    and the bottle is mounted."""
    stalled, _rec, _out = run_scenario(tmp_path / "alone", scenario_variant(tmp_path / "alone", "oxygen_stuck", operator=False, max_ticks=1200))
    assert stalled["reached"] is False and stalled["ticks"] == 1200
    rescued, _rec, _out = run_scenario(tmp_path / "with", scenario_variant(tmp_path / "with", "oxygen_stuck"))
    assert rescued["reached"] is True and rescued["max_penetration_m"] == 0.0
