"""A recorder SIGKILLed mid-run leaves a file that ``ardoise repair`` makes whole, up to the last second.

::

    ardoise launch (subprocess) ──▶ sim (hub) ◀── attraction, slow (~100 ticks/s)
                                     │  tick, world/*, ledger
                                     ├──▶ recorder ──▶ run.mcap   ◀── SIGKILL from the test
                                     └──▶ watcher (the test): the wall time each tick was seen

The recorder hands a whole chunk to the OS every 0.5 s (``McapSink.flush_s``),
so every tick seen 1.0 s before the kill must be in the repaired file. The
slow agent keeps the run to a rate where a 256 KiB chunk fills in several
seconds: without the time bound, the kill would lose them.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import zenoh

from ardoise.bus import codec, keys
from ardoise.bus.mcapfile import read, scan
from ardoise.bus.session import BusConfig, free_port, zenoh_config
from ardoise.recordings.info import info

from .conftest import cli, write_launch

LAUNCH = """
run: kill
max_ticks: 1000000
scene: scene.yaml
stop_on_goal: false
stall_timeout_s: 120
agents:
  - {name: attraction, kind: attraction}
  - {name: slow, kind: 'user_agents:Slow'}
"""
USER_AGENTS = """
import time
from ardoise.agents.base import Contribution
from ardoise.bus import keys
from ardoise.bus import messages as m


class Slow:
    # A costly planner: each step takes `think_s` of wall clock. It sets the lockstep rate this test
    # needs (a chunk filling in seconds, so that only the 0.5 s time bound can save the last ticks):
    # the workload, not a synchronisation.
    reads = ()
    writes = (keys.LEADER_MOTION,)

    def __init__(self, think_s: float = 0.01):
        self.think_s = think_s

    def step(self, snapshot):
        time.sleep(self.think_s)
        return Contribution({keys.LEADER_MOTION: m.Motion(translation=(0.0, 0.001, 0.0))})
"""
RUN_FOR_S = 3.0  # [s] of ticks seen before the kill
MARGIN_S = 1.0  # [s]: ticks seen this long before the kill must be recovered


class Lines:
    """The launcher's output, read in a thread; wait for a line matching a pattern, with a deadline."""

    def __init__(self, stream) -> None:  # type: ignore[no-untyped-def]
        self.lines: list[str] = []
        self._cond = threading.Condition()
        threading.Thread(target=self._pump, args=(stream,), daemon=True).start()

    def _pump(self, stream) -> None:  # type: ignore[no-untyped-def]
        for line in stream:
            with self._cond:
                self.lines.append(line.rstrip("\n"))
                self._cond.notify_all()

    def wait_for(self, pattern: str, timeout_s: float) -> re.Match | None:
        found: list[re.Match] = []

        def match() -> bool:
            found[:] = [mt for mt in (re.search(pattern, line) for line in self.lines) if mt][:1]
            return bool(found)

        with self._cond:
            self._cond.wait_for(match, timeout_s)
        return found[0] if found else None

    def text(self) -> str:
        with self._cond:
            return "\n".join(self.lines)


def test_sigkilled_recorder_file_is_repaired_up_to_the_last_second(tmp_path: Path) -> None:
    """SIGKILL the recorder of a long lockstep run: `ardoise repair` rewrites the cut file complete and indexed,
    with every tick the bus carried up to a second before the kill, contiguous from tick 0, byte for byte."""
    path = write_launch(tmp_path / "kill", LAUNCH, files={"user_agents.py": USER_AGENTS})
    rec = tmp_path / "run.mcap"
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    argv = [sys.executable, "-m", "ardoise.cli", "launch", str(path), "--out", str(tmp_path / "runs"), "--record", str(rec), "--listen", endpoint, "--no-report"]
    launcher = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, text=True)
    out = Lines(launcher.stdout)
    seen = threading.Condition()
    ticks: dict[int, tuple[float, bytes]] = {}  # tick -> (wall time seen [s, monotonic], payload)

    def on_tick(sample: zenoh.Sample) -> None:
        payload = sample.payload.to_bytes()
        t = codec.decode(keys.TICK, payload).tick
        with seen:
            ticks.setdefault(t, (time.monotonic(), payload))
            seen.notify_all()

    try:
        started = out.wait_for(r"started .*recorder \(pid (\d+)\)", 60)  # printed once the sim listens
        assert started, out.text()
        recorder_pid = int(started.group(1))
        with zenoh.open(zenoh_config(BusConfig(connect=[endpoint]))) as session:
            sub = session.declare_subscriber("ardoise/*/tick", on_tick)
            with seen:
                assert seen.wait_for(lambda: ticks, 60), "the run never ticked\n" + out.text()
                first = min(w for w, _ in ticks.values())
                assert seen.wait_for(lambda: time.monotonic() - first >= RUN_FOR_S, 60)
            killed_at = time.monotonic()
            os.kill(recorder_pid, signal.SIGKILL)
            assert out.wait_for(r"recorder failed: killed by SIGKILL", 60), out.text()
            sub.undeclare()
        with seen:
            before = {t: p for t, (w, p) in ticks.items() if w <= killed_at - MARGIN_S}
        launcher.send_signal(signal.SIGTERM)
        launcher.wait(60)
    finally:
        if launcher.poll() is None:
            launcher.kill()  # its children die with it (PR_SET_PDEATHSIG)
            launcher.wait(30)

    assert len(before) > 20, f"too few ticks before the kill: {sorted(before)[:5]}..."
    assert rec.is_file()
    assert not scan(rec).complete
    assert "cut (not closed): run ardoise repair" in info(read(rec)).lines()[2]

    p = cli("repair", str(rec))
    assert p.returncode == 0, p.stdout + p.stderr
    repaired = tmp_path / "run.repaired.mcap"
    assert f"repaired   {rec} -> {repaired}" in p.stdout

    from mcap.reader import make_reader

    dt_ns = int(read(rec).run["dt_ns"])
    with open(repaired, "rb") as f:
        reader = make_reader(f)
        recorded = [bytes(msg.data) for _s, _ch, msg in reader.iter_messages(topics=[keys.TICK.topic], log_time_order=False)]
        slow = {msg.log_time // dt_ns for _s, _ch, msg in reader.iter_messages(topics=[keys.CONTRIBUTION("slow").topic], log_time_order=False)}
        summary = {md.name: dict(md.metadata) for md in reader.iter_metadata()}["ardoise.summary"]
    by_tick = {codec.decode(keys.TICK, b).tick: b for b in recorded}
    assert sorted(by_tick) == list(range(len(by_tick))), "the recovered ticks are not contiguous from 0"
    missing = sorted(set(before) - set(by_tick))
    assert not missing, f"ticks seen >= {MARGIN_S} s before the kill but not recovered: {missing[:10]} (recovered up to {max(by_tick, default=-1)})"
    assert all(by_tick[t] == payload for t, payload in before.items()), "a recovered tick differs from the one on the bus"
    assert set(before) <= slow, "the slow agent contributes every tick: its contributions (from the ledger) must be there too"
    assert summary["recovered"] == "true" and summary["last_tick"] == str(max(by_tick))
    assert f"ticks      {len(by_tick)} recovered, the last {max(by_tick)}" in p.stdout
