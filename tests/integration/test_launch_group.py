"""The launcher as a process group: stop on SIGTERM with no orphan, and the recording survives.

launcher ──SIGTERM──▶ (SIGINT to sim) ─stop tick─▶ agents, device, recorder exit ─▶ none left
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

from ardoise.bus.mcapfile import read


def _gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    with open(f"/proc/{pid}/stat") as f:  # a zombie not yet reaped by init counts as gone
        return f.read().split()[2] == "Z"


def test_sigterm_stops_the_whole_group_with_no_orphan(tmp_path: Path) -> None:
    """SIGTERM to `ardoise launch` stops every child; the recording is complete and readable."""
    rec = tmp_path / "long.mcap"
    p = subprocess.Popen(
        [sys.executable, "-m", "ardoise.cli", "run", "trap", "--mode", "realtime", "--max-ticks", "100000", "--out", str(tmp_path / "runs"), "--record", str(rec)],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    pids: list[int] = []
    deadline = time.monotonic() + 60
    for line in p.stdout:  # read the launcher's log until everyone is alive, with a deadline
        if line.startswith("[launch] started"):
            pids += [int(x) for x in re.findall(r"pid (\d+)", line)]
        if "processes alive" in line:
            break
        assert time.monotonic() < deadline, "the group did not come up"
    assert len(pids) == 6
    p.send_signal(signal.SIGTERM)
    rest, _ = p.communicate(timeout=60)
    assert p.returncode == 130, rest
    assert all(_gone(pid) for pid in pids), [pid for pid in pids if not _gone(pid)]
    r = read(rec)
    assert r.complete and r.summary["complete"] == "true"
    assert "stopped by signal" in rest


def test_play_republishes_a_recording(tmp_path: Path) -> None:
    """`ardoise replay --play` republishes every recorded message on the bus under the original keys."""
    import threading

    import zenoh

    from ardoise.bus.session import BusConfig, free_port, zenoh_config

    rec = tmp_path / "short.mcap"
    assert subprocess.run([sys.executable, "-m", "ardoise.cli", "run", "trap", "--max-ticks", "20", "--out", str(tmp_path / "runs"), "--record", str(rec), "--quiet"]).returncode == 0
    recorded = read(rec)
    run_id = recorded.run["run_id"]
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    got: list[str] = []
    done = threading.Event()
    with zenoh.open(zenoh_config(BusConfig(listen=[endpoint]))) as s:

        def on(sample: zenoh.Sample) -> None:
            got.append(str(sample.key_expr))
            if len(got) == len(recorded.records):
                done.set()

        s.declare_subscriber(f"ardoise/{run_id}/**", on)
        p = subprocess.run([sys.executable, "-m", "ardoise.cli", "replay", str(rec), "--play", "--speed", "0", "--connect", endpoint], capture_output=True, text=True, timeout=60)
        assert p.returncode == 0, p.stderr
        assert done.wait(10), f"{len(got)} of {len(recorded.records)} received"
    assert sorted(got) == sorted(f"ardoise/{run_id}/{r.topic}" for r in recorded.records)
