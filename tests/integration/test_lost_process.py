"""A process that dies for good mid-run is named at once and the run ends promptly.

    launcher ──(child exits, no restart left)──▶ RunStop on run/stop ──▶ sim: ends the run
       │                                                                  at the next tick
       └── LaunchResult: code 3, reason naming the process, the outcome (typed, from run/outcome)

The stall timeout is 600 s and the pytest timeout far below it: a launcher that waits for
the barrier to time out (or never ends the run) fails these tests instead of passing late.
The fallback (the launcher SIGINTs a sim that ignores the request) is asserted unused: the
master itself must end the run on run/stop.
"""

from __future__ import annotations

import json
import os
import signal
from pathlib import Path

import pytest
import zenoh

from ardoise.bus import codec, keys
from ardoise.bus import messages as m
from ardoise.bus.mcapfile import read
from ardoise.bus.session import BusConfig, zenoh_config

from .conftest import TickWatch, start_in_thread, write_launch

USER_AGENTS = """
import os
from ardoise.agents.base import Contribution
from ardoise.bus import keys
from ardoise.bus import messages as m


class Crash:
    '''Ends its own process with exit code 3 at tick `at` (a crash the runner cannot catch).'''
    reads = ()
    writes = (keys.LEADER_MOTION,)

    def __init__(self, at: int = 20):
        self.at = at

    def step(self, snapshot):
        if snapshot.tick == self.at:
            os._exit(3)
        return Contribution({keys.LEADER_MOTION: m.Motion(translation=(0.0, 0.001, 0.0))})

"""
MAX_TICKS = 100_000
HEAD = f"run: lost\nmax_ticks: {MAX_TICKS}\nscene: scene.yaml\nstop_on_goal: false\nstall_timeout_s: 600\n"
FALLBACK = "did not end the run within"  # the launcher's line when it had to stop the sim itself


def _pids_of(marker: str) -> list[int]:
    """The processes whose command line holds ``marker`` (a path unique to the test)."""
    pids = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                argv = Path(f"/proc/{entry}/cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            if marker.encode() in argv:
                pids.append(int(entry))
    return pids


def _launcher_lines(result) -> str:  # type: ignore[no-untyped-def]
    return "\n".join(text for name, text in result.lines if name == "launch")


def _stop_of(rec: Path) -> list[m.RunStop]:
    return [codec.decode(keys.RUN_STOP, r.payload, "recording") for r in read(rec).topic(keys.RUN_STOP.name)]


@pytest.mark.timeout(150)
def test_an_agent_that_crashes_without_restart_ends_the_run_promptly(tmp_path: Path, out: Path) -> None:
    """restart: never, os._exit(3) at tick 20: exit code 3, the reason names the agent and its
    exit, the sim ended the run itself (on run/stop), the outcome is typed and the recording
    complete up to the stop tick, with the stop request in it."""
    agents = "agents:\n  - {name: attraction, kind: attraction}\n  - {name: crasher, kind: 'user_agents:Crash', params: {at: 20}}\n"
    path = write_launch(tmp_path / "crash", HEAD + agents, files={"user_agents.py": USER_AGENTS})
    rec = tmp_path / "crash.mcap"
    result = start_in_thread(path, out, rec).join(120)
    why = "agent 'crasher' died (exit code 3) and will not be restarted"
    assert result.code == 3, (result.code, result.failures, _launcher_lines(result))
    assert result.reason == why, result.reason
    assert "crasher: exit code 3" in result.failures
    assert FALLBACK not in _launcher_lines(result), "the sim ignored run/stop: the launcher had to stop it"
    assert isinstance(result.outcome, m.Outcome) and 20 <= result.outcome.ticks < MAX_TICKS
    r = read(rec)
    assert r.complete
    ticks = [json.loads(x.payload) for x in r.topic("tick")]
    assert ticks[-1]["stop"] and ticks[-1]["tick"] >= 20
    assert [s.reason for s in _stop_of(rec)] == [why]


@pytest.mark.timeout(150)
def test_a_sigkilled_recorder_is_reported_lost_not_as_back_pressure(tmp_path: Path, out: Path) -> None:
    """SIGKILL the recorder of a lockstep run: exit code 3 and "recorder lost (killed by SIGKILL)",
    without waiting out the stall timeout on the recorder's back-pressure."""
    agents = "agents:\n  - {name: attraction, kind: attraction}\n  - {name: repulsion, kind: repulsion}\n"
    path = write_launch(tmp_path / "rec", HEAD + agents)
    rec = tmp_path / "rec.mcap"
    run = start_in_thread(path, out, rec)
    with zenoh.open(zenoh_config(BusConfig(connect=[run.endpoint]))) as s:
        watch = TickWatch(s, run.run_id)
        watch.wait_until(20, 60, "the run never reached tick 20")
        (pid,) = _pids_of(str(rec))  # the recorder: its command line names the recording
        os.kill(pid, signal.SIGKILL)
        watch.close()
    result = run.join(120)
    assert result.code == 3, (result.code, result.failures, _launcher_lines(result))
    assert result.reason == "recorder lost (killed by SIGKILL)", result.reason
    assert "recorder: killed by SIGKILL" in result.failures
    assert "back-pressure" not in result.reason + " ".join(result.failures)
    assert FALLBACK not in _launcher_lines(result), "the sim ignored run/stop: the launcher had to stop it"
    assert isinstance(result.outcome, m.Outcome) and result.outcome.ticks < MAX_TICKS
