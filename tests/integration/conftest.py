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

from ardoise.bus import launch as launchfile
from ardoise.bus import launcher
from ardoise.bus.session import free_port

ROOT = Path(__file__).resolve().parents[2]
TRAP = ROOT / "scenarios" / "trap"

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
    return subprocess.run(
        [sys.executable, "-m", "ardoise.cli", *args], cwd=cwd, capture_output=True, text=True, timeout=timeout, env=e
    )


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
    launch = launchfile.load(path)
    from ardoise.bus.session import BusConfig
    import msgspec

    launch = msgspec.structs.replace(launch, spec=msgspec.structs.replace(launch.spec, bus=BusConfig(listen=[endpoint])))
    result: list = []
    stop = threading.Event()
    t = threading.Thread(
        target=lambda: result.append(launcher.run(launch, out, recording=recording, quiet=True, stop_event=stop)), daemon=True
    )
    t.start()
    return Running(t, result, endpoint, launch.run_id, stop)


@pytest.fixture
def out(tmp_path: Path) -> Path:
    return tmp_path / "runs"
