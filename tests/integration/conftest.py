"""Helpers for integration tests: real zenoh sessions, real processes, temporary folders.

test ──launch──▶ sim (hub, tcp/127.0.0.1:<free>) ◀── agents, devices, recorder
  └── a foreign zenoh session (the "intruder") connects to the same endpoint
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import threading
from dataclasses import dataclass
from pathlib import Path

import pytest

from ardoise.bus.session import free_port
from ardoise.launch import launcher
from ardoise.launch.load import load as load_launch

ROOT = Path(__file__).resolve().parents[2]
TRAP = ROOT / "scenarios" / "trap"
SCENARIOS = ROOT / "scenarios"

# A manikin in a room with one wall (articulated-body runs)
MANIKIN_ROOM = """
name: room
leader: manikin
bodies:
  - {name: wall, shape: {type: box, size: [0.1, 4.0, 3.0]}, position: [3.0, 0.0, 1.5]}
  - {name: manikin, shape: {type: articulated, model: manikin}, position: [0.0, 0.5, 0.0], static: false}
target: {position: [1.0, 0.0, 0.0], tolerance_m: 0.01, tolerance_rad: 0.05}
"""

SCENE = """
name: box
leader: body
bodies:
  - {name: wall, shape: {type: box, size: [0.1, 2.0, 2.0]}, position: [2.0, 0.0, 0.0]}
  - {name: body, shape: {type: sphere, radius: 0.1}, position: [0.0, 0.0, 0.0], static: false}
target: {position: [1.0, 0.0, 0.0], tolerance_m: 0.01}
"""


def cli(*args: str, cwd: Path | None = None, timeout: float = 240, env: dict | None = None) -> subprocess.CompletedProcess:
    """Run the real ``ardoise`` command line in a child process."""
    e = dict(os.environ)
    e.update(env or {})
    return subprocess.run([sys.executable, "-m", "ardoise.cli", *args], cwd=cwd, capture_output=True, text=True, timeout=timeout, env=e)


def wait_for(predicate, deadline_s: float, what: str) -> None:  # type: ignore[no-untyped-def]
    """Wait until ``predicate()`` holds, polling; fail naming ``what`` after ``deadline_s``."""
    import time

    end = time.monotonic() + deadline_s
    while not predicate():
        if time.monotonic() > end:
            raise AssertionError(f"not within {deadline_s} s: {what}")
        threading.Event().wait(0.05)


def run_scenario(tmp_path: Path, launch: str | Path, *extra: str) -> tuple[dict, Path, str]:
    """``ardoise run <launch>`` recorded under ``tmp_path``: (its run/outcome, the recording, stdout)."""
    import json

    from ardoise.bus.mcapfile import read

    rec = tmp_path / "run.mcap"
    p = cli("run", str(launch), "--out", str(tmp_path / "runs"), "--record", str(rec), "--quiet", *extra)
    assert p.returncode == 0, p.stdout + p.stderr
    return json.loads(read(rec).topic("run/outcome")[0].payload), rec, p.stdout


def scenario_variant(tmp_path: Path, name: str, operator: bool = True, **changes: object) -> Path:
    """Scenario ``name``'s launch file written under ``tmp_path`` with its paths made absolute and
    ``changes`` applied; without ``operator``, its operator agents and its devices are dropped."""
    import yaml

    folder = SCENARIOS / name
    spec = yaml.safe_load((folder / "launch.yaml").read_text())
    spec["scene"] = str(folder / spec["scene"])
    for d in spec.get("devices", []):
        d["file"] = str(folder / d["file"])
    if not operator:
        spec["agents"] = [a for a in spec["agents"] if a["kind"] != "operator"]
        spec["devices"] = []
    spec.update(changes)
    tmp_path.mkdir(parents=True, exist_ok=True)
    path = tmp_path / "launch.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


def write_launch(folder: Path, body: str, scene: str = SCENE, files: dict[str, str] | None = None) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "scene.yaml").write_text(scene)
    for name, text in (files or {}).items():
        (folder / name).write_text(textwrap.dedent(text))
    path = folder / "launch.yaml"
    path.write_text(textwrap.dedent(body))
    return path


@dataclass
class Running:
    thread: threading.Thread
    result: list
    endpoint: str
    run_id: str
    stop: threading.Event

    def join(self, timeout: float = 180) -> launcher.LaunchResult:
        self.thread.join(timeout)
        assert not self.thread.is_alive(), "the run did not end in time"
        return self.result[0]


def start_in_thread(path: Path, out: Path, recording: Path | None = None) -> Running:
    """Launch in a background thread of the test, on a known endpoint and run id."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    launch = load_launch(path)
    import msgspec

    from ardoise.bus.session import BusConfig

    launch = msgspec.structs.replace(launch, spec=msgspec.structs.replace(launch.spec, bus=BusConfig(listen=[endpoint])))
    result: list = []
    stop = threading.Event()
    t = threading.Thread(target=lambda: result.append(launcher.run(launch, out, recording=recording, quiet=True, stop_event=stop)), daemon=True)
    t.start()
    return Running(t, result, endpoint, launch.run_id, stop)


class TickWatch:
    """The ticks of run ``run_id`` as a foreign zenoh session sees them (a test's watcher)."""

    def __init__(self, session: object, run_id: str) -> None:
        from ardoise.bus import codec, keys

        self.ticks: list[int] = []
        self._seen = threading.Condition()

        def on_tick(sample) -> None:  # type: ignore[no-untyped-def]  # a zenoh.Sample
            with self._seen:
                self.ticks.append(codec.decode(keys.TICK, sample.payload.to_bytes()).tick)
                self._seen.notify_all()

        self._sub = session.declare_subscriber(f"ardoise/{run_id}/tick", on_tick)  # type: ignore[attr-defined]  # a zenoh.Session

    @property
    def last(self) -> int:
        with self._seen:
            return self.ticks[-1] if self.ticks else -1

    def wait_until(self, tick: int, deadline_s: float, what: str) -> None:
        """Wait until a tick >= ``tick`` has been seen; fail naming ``what`` after ``deadline_s``."""
        with self._seen:
            assert self._seen.wait_for(lambda: bool(self.ticks) and self.ticks[-1] >= tick, deadline_s), what

    def close(self) -> None:
        self._sub.undeclare()


@pytest.fixture
def out(tmp_path: Path) -> Path:
    return tmp_path / "runs"
