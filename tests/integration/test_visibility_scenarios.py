"""Scenario (c) end to end, through the real command line: the manikin checks that it can
see the valve in the bay above the aircraft trap (trunk + head agents, the visibility cone).

    sim ──tick, world/*, agent/visual/memo──▶ repulsion, visual, cone, attraction [, operator]
"""

from __future__ import annotations

from pathlib import Path

import yaml

from ardoise.bus import codec, keys
from ardoise.bus.mcapfile import read

from .conftest import SCENARIOS, cli, run_scenario, scenario_variant


def test_the_manikin_finds_a_place_to_see_the_valve(tmp_path: Path) -> None:
    """The valve is seen (nothing on the eye-valve segment, vision axis on it), with no penetration,
    and the visibility agent's cone width is on the blackboard, widening and narrowing within its limits."""
    outcome, rec, _out = run_scenario(tmp_path, "visibility")
    assert outcome["reached"] is True and outcome["max_penetration_m"] == 0.0
    r = read(rec)
    widths = [codec.decode(keys.AGENT_MEMO("visual"), x.payload).values["cone_rad"] for x in r.topic("agent/visual/memo")]
    assert widths and min(widths) >= 0.0349 - 1e-9 and max(widths) <= 0.1397 + 1e-9  # 2° and 8°
    steps = [b - a for a, b in zip(widths, widths[1:])]
    assert any(s > 0 for s in steps), "the cone never widened"


def test_without_the_visibility_agent_the_pipe_hides_the_valve(tmp_path: Path) -> None:
    """The same run without the visibility agent stops with the head aimed at the valve but the pipe
    in the way: the cone's contributions are what finds the place to see from."""
    spec = yaml.safe_load((SCENARIOS / "visibility" / "launch.yaml").read_text())
    spec["agents"] = [a for a in spec["agents"] if a["kind"] != "visibility"]
    spec["scene"] = str(SCENARIOS / "visibility" / "scene.yaml")
    spec["max_ticks"] = 600
    launch = tmp_path / "launch.yaml"
    launch.write_text(yaml.safe_dump(spec))
    outcome, _rec, _out = run_scenario(tmp_path, launch)
    assert outcome["reached"] is False


def test_in_the_u_the_automatic_agents_stall(tmp_path: Path) -> None:
    """Started inside the U of ground equipment, attraction and repulsion balance: a local minimum."""
    outcome, _rec, _out = run_scenario(tmp_path, scenario_variant(tmp_path, "visibility_stuck", operator=False, max_ticks=1200))
    assert outcome["reached"] is False and outcome["ticks"] == 1200
    assert outcome["max_penetration_m"] < 0.005


def test_the_operator_track_rescues_it_and_the_run_replays(tmp_path: Path) -> None:
    """The replayed operator pauses attraction and visual with buttons, walks the manikin out and
    around, resumes them, and they finish; the recording replays bit for bit."""
    outcome, rec, _out = run_scenario(tmp_path, scenario_variant(tmp_path, "visibility_stuck"))
    assert outcome["reached"] is True and outcome["max_penetration_m"] < 0.005
    states = [codec.decode(keys.CONTROL, x.payload) for x in read(rec).topic("control/state")]
    assert any(s.agents["attraction"].paused for s in states) and not states[-1].agents["attraction"].paused
    p = cli("replay", str(rec), "--verify", "--out", str(tmp_path / "replay"))
    assert p.returncode == 0, p.stdout + p.stderr
