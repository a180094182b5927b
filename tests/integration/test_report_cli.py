"""The outcome report of real runs, through the real command line.

ardoise run trap ──▶ trap.mcap ──(at the end of the run)──▶ trap.report.json, trap.report.png
ardoise report trap.mcap --out again/ ──▶ again/trap.report.json, again/trap.report.png
ardoise launch manikin/launch.yaml ──▶ m.mcap ──▶ m.report.json (head, RULA neck score, visibility)
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from ardoise.bus.mcapfile import read

from .conftest import MANIKIN_ROOM, cli, write_launch

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

MANIKIN = MANIKIN_ROOM

NOD = """
from ardoise.agents.base import Contribution
from ardoise.bus import keys
from ardoise.bus import messages as m
from ardoise.sim.model.models import build


class Nod:
    '''Flexes the neck and turns the head to the left, always (the world clamps them at their limits).'''
    reads = (keys.JOINTS,)
    writes = (keys.JOINT_MOTION("manikin"),)

    def __init__(self):
        model = build("manikin")
        self.flexion, _, self.yaw = model.names[model.head_index]

    def step(self, snapshot):
        return Contribution({keys.JOINT_MOTION("manikin"): m.JointMotion(deltas={self.flexion: 0.6, self.yaw: 0.8})})
"""


def _png_ok(path: Path) -> bool:
    data = path.read_bytes()
    return data[:8] == PNG_MAGIC and len(data) > 20_000


def test_a_run_writes_its_report_and_the_report_command_rewrites_it(tmp_path: Path) -> None:
    """`ardoise run trap` writes the report beside the recording, consistent with run/outcome;
    `ardoise report` on the recording gives the same measures (without the wall time)."""
    rec = tmp_path / "trap.mcap"
    p = cli("run", "trap", "--out", str(tmp_path / "runs"), "--record", str(rec), "--quiet")
    assert p.returncode == 0, p.stdout + p.stderr
    js, png = tmp_path / "trap.report.json", tmp_path / "trap.report.png"
    assert f"report           {js}" in p.stdout and str(png) in p.stdout
    data = json.loads(js.read_text(encoding="utf-8"))
    outcome = json.loads(read(rec).topic("run/outcome")[0].payload)
    assert (data["ticks"], data["reached"]) == (outcome["ticks"], outcome["reached"]) == (outcome["ticks"], True)
    assert data["max_penetration_m"] == outcome["max_penetration_m"] == 0.0 and data["ticks_in_collision"] == 0
    assert abs(data["path_length_m"] - outcome["path_length_m"]) <= 1e-6
    assert abs(data["min_clearance_m"] - outcome["min_clearance_m"]) <= 1e-6
    assert abs(data["final_distance_m"] - outcome["final_distance_m"]) <= 1e-6
    assert data["wall_time_s"] > 0 and "run loop" in data["wall_time_source"]
    assert data["articulated"] is None and data["visibility"] is None
    assert set(data["agents"]) == {"repulsion", "attraction", "operator"}
    assert data["agents"]["repulsion"]["applied"] == data["ticks"] and data["agents"]["repulsion"]["errors"] == 0
    assert _png_ok(png)

    again = tmp_path / "again"
    r = cli("report", str(rec), "--out", str(again))
    assert r.returncode == 0, r.stdout + r.stderr
    assert f"report      {again / 'trap.report.json'}" in r.stdout and "reached     True in" in r.stdout
    second = json.loads((again / "trap.report.json").read_text(encoding="utf-8"))
    skip = {"wall_time_s", "wall_time_source", "notes"}
    assert {k: v for k, v in second.items() if k not in skip} == {k: v for k, v in data.items() if k not in skip}
    assert second["wall_time_s"] is None and _png_ok(again / "trap.report.png")


def test_a_manikin_run_reports_its_head_and_what_it_saw(tmp_path: Path) -> None:
    """A manikin run: a RULA neck score per tick (ticks + 1 of them), head dispersion from neutral, visibility."""
    path = write_launch(
        tmp_path / "m",
        "run: manikin\nmax_ticks: 60\nscene: scene.yaml\ndelta_pos: 0.01\ndelta_or: 0.02\nagents:\n  - {name: attraction, kind: attraction}\n  - {name: nod, kind: 'user_agents:Nod'}\n",
        scene=MANIKIN,
        files={"user_agents.py": NOD},
    )
    rec = tmp_path / "m.mcap"
    p = cli("launch", str(path), "--out", str(tmp_path / "runs"), "--record", str(rec), "--quiet")
    assert p.returncode == 0, p.stdout + p.stderr
    data = json.loads((tmp_path / "m.report.json").read_text(encoding="utf-8"))
    head = data["articulated"]["manikin"]
    neck = head["neck_score"]
    assert len(neck["series"]) == data["ticks"] + 1
    assert neck["series"][0] == 1 and neck["max"] >= 3 and 0.0 < neck["fraction_high"] <= 1.0
    flexion, bending, rotation = head["dispersion_deg"]["per_joint"].values()
    assert flexion > 0 and bending == 0.0 and rotation > 0
    assert math.isclose(head["dispersion_deg"]["overall"], math.hypot(flexion, rotation), abs_tol=2e-3)
    v = data["visibility"]
    assert v["viewer"] == "manikin" and 0.0 <= v["fraction_visible"] <= v["fraction_in_field_of_view"] <= 1.0
    assert _png_ok(tmp_path / "m.report.png")


def test_report_of_a_missing_or_foreign_file_is_a_clear_error(tmp_path: Path) -> None:
    """`ardoise report` on a missing file or a file that is not MCAP exits 2, naming the path and what was expected."""
    p = cli("report", str(tmp_path / "nope.mcap"))
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert f"{tmp_path / 'nope.mcap'}: no such recording (expected an .mcap file written by ardoise)" in p.stderr
    text = tmp_path / "launch.yaml"
    text.write_text("run: x\n")
    p = cli("report", str(text))
    assert p.returncode == 2 and f"{text}: not an MCAP file (expected an .mcap recording written by ardoise" in p.stderr
