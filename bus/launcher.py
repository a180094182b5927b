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
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from ardoise.bus import launch as launchfile
from ardoise.bus.blackboard import Bus
from ardoise.bus.group import Child, Group, python_argv
from ardoise.bus.session import BusConfig, free_port
from ardoise.errors import ArdoiseError


@dataclass
class LaunchResult:
    code: int
    outcome: dict | None
    recording: Path | None
    failures: list[str] = field(default_factory=list)
    wall_s: float = 0.0
    lines: list[tuple[str, str]] = field(default_factory=list)
    pids: dict[str, int] = field(default_factory=dict)


def _bus_configs(launch: launchfile.Launch) -> tuple[BusConfig, BusConfig, str | None]:
    """(the sim's config, everyone else's config, the sim's endpoint to wait for).

    On one machine the sim is the hub: it listens on a free loopback port and
    every other process connects to it (and listens on an ephemeral port of its
    own, so that gossip meshes the peers). The tick traffic then goes straight
    between the sim and each agent, never through a third process.
    """
    base = launch.spec.bus or BusConfig()
    if launch.spec.bus is not None and launch.spec.bus.connect:
        return base, base, None  # an external router or peer is the hub
    fixed = [e for e in base.listen if e.startswith("tcp/") and not e.endswith(":0")] if launch.spec.bus else []
    endpoint = fixed[0] if fixed else f"tcp/127.0.0.1:{free_port()}"
    sim = BusConfig(mode="peer", listen=[endpoint], connect=[], multicast=base.multicast, config_file=base.config_file)
    child = BusConfig(mode="peer", listen=["tcp/127.0.0.1:0"], connect=[endpoint], multicast=base.multicast, config_file=base.config_file)
    return sim, child, endpoint


def wait_listening(endpoint: str, deadline_s: float, alive: Callable[[], bool]) -> bool:
    """Wait until something accepts TCP connections on ``endpoint`` (``tcp/host:port``)."""
    host, _, port = endpoint.removeprefix("tcp/").rpartition(":")
    end = time.monotonic() + deadline_s
    while time.monotonic() < end and alive():
        try:
            with socket.create_connection((host, int(port)), timeout=0.2):
                return True
        except OSError:
            threading.Event().wait(0.02)  # poll the port, with a deadline
    return False


def catch_outcome(group: Group) -> dict:
    """The run's outcome, filled in when the sim prints it (``OUTCOME {json}``)."""
    outcome: dict = {}

    def on_line(name: str, line: str) -> None:
        if name == "sim" and line.startswith("OUTCOME "):
            outcome.update(json.loads(line[len("OUTCOME ") :]))

    group.on_line = on_line
    return outcome


def supervise(group: Group, bus: Bus, stop: threading.Event, finished: threading.Event, what: str = "") -> None:
    """Start the group's processes, say when they are all alive (liveliness, no sleeps), and
    supervise them until the group ends or ``stop`` is set (Ctrl-C, SIGTERM); ``finished`` is
    set on the way out."""
    previous = {}
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, lambda *_: stop.set())
    try:
        group.start()
        group.started_pids = group.pids()
        names = list(group.children)

        def report_alive() -> None:
            missing = bus.wait_alive(names, 60.0, cancel=finished)
            if missing:
                group.say(f"not alive after 60 s: {', '.join(sorted(missing))}")
            else:
                group.started.set()
                group.say(f"all {len(names)} processes{what} alive")

        threading.Thread(target=report_alive, daemon=True).start()
        group.wait(stop)
    finally:
        finished.set()
        for sig, h in previous.items():
            signal.signal(sig, h)


def children_of(
    launch: launchfile.Launch,
    launch_json: Path,
    bus_args: list[str],
    recording: Path | None,
    replay: Path | None = None,
    sim_bus_args: list[str] | None = None,
    view: Path | None = None,
    bus_of: Callable[[str], list[str]] | None = None,
    only: set[str] | None = None,
) -> list[Child]:
    """The run's processes; ``bus_of(name)`` gives a process its own bus flags (multi-host
    runs: its credentials), ``only`` keeps the processes placed on this host."""
    s = launch.spec

    def flags(name: str) -> list[str]:
        if bus_of is not None:
            return bus_of(name)
        return sim_bus_args if name == "sim" and sim_bus_args is not None else bus_args

    def common(name: str) -> list[str]:
        return ["--launch-json", str(launch_json), *flags(name)]

    env = {"PYTHONPATH": os.pathsep.join(p for p in (launch.base_dir, os.environ.get("PYTHONPATH", "")) if p)}
    kids: list[Child] = []
    sim_args = ["--replay", str(replay)] if replay else []
    if view is not None and (only is None or {"sim", "view"} <= only):
        sim_args += ["--wait-for", "view"]  # the launch's view sees the run from its first tick
    kids.append(Child("sim", python_argv("sim", *common("sim"), *sim_args), env=env, essential=True))
    if recording is not None:
        extra = ["--replay-of", str(replay)] if replay else []
        kids.append(Child("recorder", python_argv("record", *common("recorder"), "--out", str(recording), *extra), env=env))
    if view is not None:  # the Rerun view, rate-limited, into an .rrd (ardoise view --run)
        kids.append(Child("view", python_argv("view", "--run", launch.run_id, *flags("view"), "--rrd", str(view)), env=env))
    for a in s.agents:
        kids.append(Child(a.name, python_argv("agent", a.name, *common(a.name)), a.restart, a.max_restarts, env))
    if replay is None:
        for d in s.devices:
            kids.append(Child(d.name, python_argv("device", d.name, *common(d.name)), d.restart, d.max_restarts, env))
    if only is not None:
        kids = [k for k in kids if k.name in only]
    return kids


def run(
    launch: launchfile.Launch,
    out_dir: Path,
    recording: Path | None = None,
    replay: Path | None = None,
    quiet: bool = False,
    stop_event: threading.Event | None = None,
    view: bool = False,
    host: str | None = None,
    run_id: str | None = None,
) -> LaunchResult:
    """Run ``launch`` to its end; ``recording`` defaults to the launch file's record path.

    The sim starts first; once it listens, the launcher joins the bus and starts
    the recorder, the agents and the devices. A launch file with ``hosts`` (or
    ``security``) runs this machine's share, ``host`` (``bus/host_launch.py``); a
    replay always runs on this machine alone."""
    from ardoise.bus import hosts

    if replay is None and hosts.distributed(launch.spec):
        from ardoise.bus import host_launch

        return host_launch.run(launch, host, out_dir, recording, quiet, stop_event, view, run_id)
    if host is not None and replay is None:
        raise ArdoiseError(f"--host {host}: {launch.source} declares no hosts (a one-machine run)")
    out_dir.mkdir(parents=True, exist_ok=True)
    run_dir = out_dir / launch.run_id
    run_dir.mkdir(parents=True, exist_ok=True)
    launch_json = run_dir / "launch.json"
    launch_json.write_bytes(launchfile.to_json(launch))
    if recording is None and launch.spec.record.enabled:
        recording = launchfile.recording_path(launch, out_dir)
    if not launch.spec.record.enabled:
        recording = None
    if recording is not None:
        recording.parent.mkdir(parents=True, exist_ok=True)
    sim_bus, child, endpoint = _bus_configs(launch)
    lines: list[str] = []
    out = (lambda line: lines.append(line)) if quiet else None
    stop = stop_event or threading.Event()
    t0 = time.monotonic()
    group = Group(children_of(launch, launch_json, child.to_args(), recording, replay, sim_bus.to_args(), run_dir / "view.rrd" if view else None), out=out)
    sim = group.children["sim"]
    group.start_one(sim)
    if endpoint is not None and not wait_listening(endpoint, 30.0, lambda: sim.popen is not None and sim.popen.poll() is None):
        group.stop()
        group.say(f"the sim did not listen on {endpoint}: " + " | ".join(sim.tail))
        return LaunchResult(sim.returncode or 1, None, recording, [f"sim: not listening on {endpoint}"], time.monotonic() - t0, list(group.lines))
    with Bus(child, launch.run_id, "launcher") as bus:
        outcome = catch_outcome(group)
        supervise(group, bus, stop, threading.Event())
    code = sim.returncode if sim.returncode is not None else 1
    if code == 0 and group.failures:
        code = 1
    if stop.is_set() and code == 0:
        code = 130
    for f in group.failures:
        group.say(f"failed: {f}")
    return LaunchResult(code, outcome or None, recording, list(group.failures), time.monotonic() - t0, list(group.lines), group.started_pids)
