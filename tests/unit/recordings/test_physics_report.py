"""The physics report from recordings: figures of merit and the figure, guide off and on on the same axes.

::

    PhysicsWorld (drilling, in-process) ──world/scene, world/physics, world/feasibility──▶ McapSink ──▶ off.mcap, on.mcap
    physics_report.write([off, on]) ──▶ off.physics.png, off.physics.json
"""

from __future__ import annotations

import json
from pathlib import Path

from ardoise.bus import codec, keys
from ardoise.bus.mcapfile import McapSink
from ardoise.cli import build_parser
from ardoise.recordings.report import physics as physics_report
from ardoise.sim.scene import load_scene

from ..physics_builders import SCENARIOS, play_scenario


def record(path: Path, scenario: str, ticks: int) -> Path:
    """A recording of the scenario's world run in-process: its scene and its physics messages, as the recorder files them."""
    run = play_scenario(scenario, ticks)
    sink = McapSink(path, {"run_id": scenario, "launch_json": json.dumps({"spec": {"tick_hz": 100.0}})})
    scene = load_scene(SCENARIOS / "drilling" / "scene.yaml")
    sink.write(keys.SCENE, 0, codec.encode(scene))
    for state, feasibility in run:
        sink.write(keys.PHYSICS, state.tick * 10_000_000, codec.encode(state))
        sink.write(keys.FEASIBILITY, state.tick * 10_000_000, codec.encode(feasibility))
    sink.close({})
    return path


def test_the_report_draws_guide_off_and_on_together_and_gives_their_rms(tmp_path: Path) -> None:
    """Two recordings, one figure (Figure 16: the drill axis error, guide off and on) and one summary per run."""
    off = record(tmp_path / "off.mcap", "drilling_free", 150)
    on = record(tmp_path / "on.mcap", "drilling", 150)
    files = physics_report.write([off, on])
    by_run = {s["run"]: s for s in files.summaries}
    print("\n" + "\n".join(physics_report.lines(by_run["drilling"])))
    assert files.png == tmp_path / "off.physics.png" and files.png.stat().st_size > 20_000
    assert by_run["drilling"]["guides"]["drill_axis"]["rms_deg"] < 0.2 * by_run["drilling_free"]["guides"]["drill_axis"]["rms_deg"]
    assert by_run["drilling"]["energy"]["passive"] and by_run["drilling"]["limit_violations"] == 0
    assert json.loads(files.json.read_text())[0]["run"] == "drilling_free"


def test_the_control_command_can_switch_a_guide() -> None:
    """`ardoise control --guide drill_axis --guide-on` parses into the request's fields."""
    args = build_parser().parse_args(["control", "--run", "r", "--connect", "tcp/127.0.0.1:7447", "--guide", "drill_axis", "--guide-on"])
    assert (args.guide, args.guide_on, args.guide_off) == ("drill_axis", True, False)
