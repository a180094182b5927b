"""Replay: realtime runs and live control replay exactly; nondeterminism is caught and named.

run (realtime, control changes from a foreign client) ──▶ recording ──replay --verify──▶ identical
run with a nondeterministic agent ──▶ recording ──replay --verify──▶ mismatch naming tick, key, writer
"""

from __future__ import annotations

import json
import threading
from pathlib import Path

import zenoh

from ardoise.bus import codec
from ardoise.bus import messages as m
from ardoise.bus.mcapfile import read
from ardoise.bus.session import BusConfig, zenoh_config

from ..integration.conftest import TRAP, cli, start_in_thread, write_launch

NOISY = """
import random
from ardoise.agents.base import Contribution
from ardoise.bus import keys
from ardoise.bus import messages as m


class Noisy:
    '''Not a pure function of its snapshot: an unseeded random push.'''
    reads = ()
    writes = (keys.LEADER_MOTION,)

    def step(self, snapshot):
        return Contribution({keys.LEADER_MOTION: m.Motion(translation=(random.random(), 0.0, 0.0))})
"""


def test_nondeterministic_agent_fails_verify_and_is_named(tmp_path: Path) -> None:
    """A deliberately nondeterministic agent makes `replay --verify` exit non-zero naming the first divergent tick, key and writer."""
    path = write_launch(
        tmp_path / "noisy",
        "run: noisy\nmax_ticks: 20\nscene: scene.yaml\nagents:\n  - {name: attraction, kind: attraction}\n  - {name: noisy, kind: 'user_agents:Noisy'}\n",
        files={"user_agents.py": NOISY},
    )
    rec = tmp_path / "noisy.mcap"
    assert cli("launch", str(path), "--out", str(tmp_path / "runs"), "--record", str(rec), "--quiet").returncode == 0
    p = cli("replay", str(rec), "--verify", "--out", str(tmp_path / "replays"))
    assert p.returncode == 1, p.stdout + p.stderr
    assert "MISMATCH" in p.stdout
    assert "first divergence at tick 0, key agent/noisy/contribution (written by noisy)" in p.stdout


def test_realtime_run_replays_exactly(tmp_path: Path) -> None:
    """A realtime run (wall-clock ticks, late contributions decided on the fly) replays bit for bit."""
    rec = tmp_path / "rt.mcap"
    p = cli("run", "trap", "--mode", "realtime", "--max-ticks", "150", "--out", str(tmp_path / "runs"), "--record", str(rec), "--quiet")
    assert p.returncode == 0, p.stdout + p.stderr
    assert read(rec).run["mode"] == "realtime"
    v = cli("replay", str(rec), "--verify", "--out", str(tmp_path / "replays"))
    assert v.returncode == 0, v.stdout + v.stderr
    assert "identical" in v.stdout


def test_live_control_changes_are_applied_recorded_and_replayed(tmp_path: Path) -> None:
    """Rates, pause/work and Δ changed live by a foreign client apply at a tick boundary, are recorded, and replay."""
    text = (TRAP / "launch.yaml").read_text().replace("mode: lockstep", "mode: realtime").replace("max_ticks: 1500", "max_ticks: 250")
    folder = tmp_path / "ctl"
    folder.mkdir()
    for name in ("scene.yaml", "operator.csv"):
        (folder / name).write_text((TRAP / name).read_text())
    (folder / "launch.yaml").write_text(text.replace("stop_on_goal", "#"))
    rec = tmp_path / "ctl.mcap"
    run = start_in_thread(folder / "launch.yaml", tmp_path / "runs", rec)
    head = f"ardoise/{run.run_id}/"
    ticked = threading.Event()
    with zenoh.open(zenoh_config(BusConfig(connect=[run.endpoint]))) as s:
        sub = s.declare_subscriber(head + "tick", lambda sample: ticked.set())
        assert ticked.wait(60)
        pub = s.declare_publisher(head + "control/request")
        for req in (
            m.ControlRequest(tick=0, sender="panel", agent="operator", paused=True),
            m.ControlRequest(tick=0, sender="panel", agent="attraction", rate=1),
            m.ControlRequest(tick=0, sender="panel", delta_pos=0.02, delta_or=0.03),
        ):
            pub.put(codec.encode(req), attachment=b"panel")
        sub.undeclare()
    result = run.join()
    assert result.code == 0, result.failures
    states = [json.loads(x.payload) for x in read(rec).topic("control/state")]
    assert len(states) >= 2
    last = states[-1]
    assert last["agents"]["operator"]["paused"] is True
    assert last["agents"]["attraction"]["rate"] == 1
    assert last["delta_pos"] == 0.02 and last["delta_or"] == 0.03
    assert last["tick"] > 0
    v = cli("replay", str(rec), "--verify", "--out", str(tmp_path / "replays"))
    assert v.returncode == 0, v.stdout + v.stderr


SLOW = """
import threading
from ardoise.agents.base import Contribution
from ardoise.bus import keys
from ardoise.bus import messages as m


class Slow:
    '''Takes six ticks' time per step (waiting, not spinning, so a loaded machine does not slow the master too).'''
    reads = ()
    writes = (keys.LEADER_MOTION,)

    def step(self, snapshot):
        threading.Event().wait(0.03)
        return Contribution({keys.LEADER_MOTION: m.Motion(translation=(0.3, 0.0, 0.0))})
"""


def test_late_contributions_in_realtime_are_recorded_and_replay(tmp_path: Path) -> None:
    """In realtime, a contribution that misses its tick is applied at a later tick; the ledger says so and the run replays exactly."""
    path = write_launch(
        tmp_path / "slow",
        "run: slow\nmode: realtime\ntick_hz: 200\nmax_ticks: 60\nstop_on_goal: false\nscene: scene.yaml\n"
        "agents:\n  - {name: attraction, kind: attraction}\n  - {name: slow, kind: 'user_agents:Slow'}\n",
        files={"user_agents.py": SLOW},
    )
    rec = tmp_path / "slow.mcap"
    assert cli("launch", str(path), "--out", str(tmp_path / "runs"), "--record", str(rec), "--quiet").returncode == 0
    r = read(rec)
    ticks = [json.loads(x.payload) for x in r.topic("tick")]
    late_applied = [(t["tick"], a) for t in ticks for a in t["applied"] if a[0] == "slow" and a[1] < t["tick"] - 1]
    assert late_applied, "no contribution of the slow agent was applied late"
    assert any("slow" in t["late"] for t in ticks)
    assert r.topic("diag/late")
    v = cli("replay", str(rec), "--verify", "--out", str(tmp_path / "replays"))
    assert v.returncode == 0, v.stdout + v.stderr


def test_control_command_line_changes_a_live_run(tmp_path: Path) -> None:
    """`ardoise control` pauses an agent and retunes Δ in a running run; the change is recorded."""
    text = (TRAP / "launch.yaml").read_text().replace("mode: lockstep", "mode: realtime").replace("max_ticks: 1500", "max_ticks: 200")
    folder = tmp_path / "cli"
    folder.mkdir()
    for name in ("scene.yaml", "operator.csv"):
        (folder / name).write_text((TRAP / name).read_text())
    (folder / "launch.yaml").write_text(text)
    rec = tmp_path / "cli.mcap"
    run = start_in_thread(folder / "launch.yaml", tmp_path / "runs", rec)
    ticked = threading.Event()
    with zenoh.open(zenoh_config(BusConfig(connect=[run.endpoint]))) as s:
        sub = s.declare_subscriber(f"ardoise/{run.run_id}/tick", lambda sample: ticked.set())
        assert ticked.wait(60)
        sub.undeclare()
    p = cli("control", "--run", run.run_id, "--connect", run.endpoint, "--agent", "repulsion", "--pause", "--delta-pos", "0.015")
    assert p.returncode == 0, p.stderr
    assert run.join().code == 0
    last = json.loads(read(rec).topic("control/state")[-1].payload)
    assert last["agents"]["repulsion"]["paused"] is True and last["delta_pos"] == 0.015
