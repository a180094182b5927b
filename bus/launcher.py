"""``ardoise launch``: start a whole run from one launch file and supervise it.

The launcher opens the hub session (a zenoh peer listening on a free loopback
port, or on the launch file's ``bus.listen``); every child connects to it and
gossip meshes them. It starts the recorder, the agents, the devices and the
sim as separate OS processes, reports when they are all alive (liveliness, no
sleeps), prefixes their logs, and when the sim ends, stops the rest.
"""

from __future__ import annotations

import json
import os
import signal
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from ardoise.bus import launch as launchfile
from ardoise.bus.blackboard import Bus
from ardoise.bus.group import Child, Group, python_argv
from ardoise.bus.session import BusConfig, free_port


@dataclass
class LaunchResult:
    code: int
    outcome: dict | None
    recording: Path | None
    failures: list[str] = field(default_factory=list)
    wall_s: float = 0.0
    lines: list[tuple[str, str]] = field(default_factory=list)
    pids: dict[str, int] = field(default_factory=dict)


def _hub_config(launch: launchfile.Launch) -> tuple[BusConfig, BusConfig]:
    """(the launcher's own config, the config children get)."""
    base = launch.spec.bus or BusConfig()
    if launch.spec.bus is not None and launch.spec.bus.connect:
        return base, base  # an external router or peer is the hub
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    hub = BusConfig(mode="peer", listen=[endpoint], connect=[], multicast=base.multicast, config_file=base.config_file)
    child = BusConfig(mode="peer", listen=["tcp/127.0.0.1:0"], connect=[endpoint], multicast=base.multicast, config_file=base.config_file)
    return hub, child


def children_of(
    launch: launchfile.Launch,
    launch_json: Path,
    bus_args: list[str],
    recording: Path | None,
    replay: Path | None = None,
) -> list[Child]:
    s = launch.spec
    common = ["--launch-json", str(launch_json), *bus_args]
    env = {"PYTHONPATH": os.pathsep.join(p for p in (launch.base_dir, os.environ.get("PYTHONPATH", "")) if p)}
    kids: list[Child] = []
    if recording is not None:
        extra = ["--replay-of", str(replay)] if replay else []
        kids.append(Child("recorder", python_argv("record", *common, "--out", str(recording), *extra), env=env))
    for a in s.agents:
        kids.append(Child(a.name, python_argv("agent", a.name, *common), a.restart, a.max_restarts, env))
    if replay is None:
        for d in s.devices:
            kids.append(Child(d.name, python_argv("device", d.name, *common), d.restart, d.max_restarts, env))
    sim_args = ["--replay", str(replay)] if replay else []
    kids.append(Child("sim", python_argv("sim", *common, *sim_args), env=env, essential=True))
    return kids


def run(
    launch: launchfile.Launch,
    out_dir: Path,
    recording: Path | None = None,
    replay: Path | None = None,
    quiet: bool = False,
    stop_event: threading.Event | None = None,
) -> LaunchResult:
    """Run ``launch`` to its end; ``recording`` defaults to the launch file's record path."""
    out_dir.mkdir(parents=True, exist_ok=True)
    run_dir = out_dir / launch.run_id
    run_dir.mkdir(parents=True, exist_ok=True)
    launch_json = run_dir / "launch.json"
    launch_json.write_bytes(launchfile.to_json(launch))
    if recording is None and launch.spec.record.enabled:
        recording = launchfile.recording_path(launch, out_dir.parent if out_dir.name == "runs" else Path.cwd())
    if not launch.spec.record.enabled:
        recording = None
    if recording is not None:
        recording.parent.mkdir(parents=True, exist_ok=True)
    hub, child = _hub_config(launch)
    lines: list[str] = []
    out = (lambda line: lines.append(line)) if quiet else None
    stop = stop_event or threading.Event()
    t0 = time.monotonic()
    with Bus(hub, launch.run_id, "launcher") as bus:
        group = Group(children_of(launch, launch_json, child.to_args(), recording, replay), out=out)
        outcome: dict = {}

        def on_line(name: str, line: str) -> None:
            if name == "sim" and line.startswith("OUTCOME "):
                outcome.update(json.loads(line[len("OUTCOME ") :]))

        group.on_line = on_line
        previous = {}
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                previous[sig] = signal.signal(sig, lambda *_: stop.set())
        try:
            group.start()
            pids = group.pids()
            names = list(group.children)

            def report_alive() -> None:
                missing = bus.wait_alive(names, 60.0)
                if missing:
                    group.say(f"not alive after 60 s: {', '.join(sorted(missing))}")
                else:
                    group.say(f"all {len(names)} processes alive")

            threading.Thread(target=report_alive, daemon=True).start()
            group.wait(stop)
        finally:
            for sig, h in previous.items():
                signal.signal(sig, h)
    sim = group.children["sim"]
    code = sim.returncode if sim.returncode is not None else 1
    if code == 0 and group.failures:
        code = 1
    if stop.is_set() and code == 0:
        code = 130
    for f in group.failures:
        group.say(f"failed: {f}")
    return LaunchResult(code, outcome or None, recording, list(group.failures), time.monotonic() - t0, list(group.lines), pids)
