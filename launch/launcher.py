"""``ardoise launch``: start a whole run from one launch file and supervise it.

The launcher opens the hub session (a zenoh peer listening on a free loopback
port, or on the launch file's ``bus.listen``); every child connects to it and
gossip meshes them. It starts the recorder, the agents, the devices and the
sim as separate OS processes, reports when they are all alive (liveliness, no
sleeps), prefixes their logs, and when the sim ends, stops the rest.

The run's outcome reaches the launcher on its own bus session (``keys.OUTCOME``,
written by the sim: :class:`RunWatch`, in ``launch/supervision.py`` with the rest the
launcher shares with a host's share of a multi-host run), never through a process's output. A process
that dies for good once the run is on (an agent or device with ``restart: never`` or
out of restarts, the recorder) is named at once, and the launcher asks the master to
end the run (``keys.RUN_STOP``) rather than let the barrier wait out the stall timeout.

Exit codes of ``ardoise launch`` / ``ardoise run`` (``LaunchResult.code``):

====  =====================================================================
0     the run went to its end (goal reached or not, see ``reached``)
1     the run went to its end but a process failed (named in the failures)
2     usage or input error: a bad launch file or scene, processes not alive at the start
3     the run was aborted before its end, the reason printed: a process lost
      (died, not restarted), the recorder lost, a stall past ``stall_timeout_s``, an FMU failure
4     ``--require-goal`` and the goal was not reached
130   interrupted (Ctrl-C, SIGTERM)
128+N the sim was killed by signal N (e.g. 137: SIGKILL), never a wrapped negative code
====  =====================================================================
"""

from __future__ import annotations

import os
import socket
import threading
import time
from collections.abc import Callable
from pathlib import Path

from ardoise.bus import seal
from ardoise.bus.blackboard import Bus
from ardoise.bus.process import EXIT_ABORTED, EXIT_FAILED, exit_status
from ardoise.bus.session import BusConfig, free_port
from ardoise.errors import ArdoiseError
from ardoise.launch import host_launch, hosts
from ardoise.launch.group import Group
from ardoise.launch.supervision import LaunchResult, RunWatch, ask_stop, children_of, result_of, supervise
from ardoise.spec import launch as launchfile

__all__ = ["EXIT_ABORTED", "LaunchResult", "RunWatch", "children_of", "result_of", "run"]  # the run, its result and its exit codes (the table above)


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
    ``security``) runs this machine's share, ``host`` (``launch/host_launch.py``); a
    replay always runs on this machine alone."""
    if replay is None and hosts.distributed(launch.spec):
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
    run_key = os.environ.get(seal.ENV) or seal.new_key()  # the run's own, unless the user shares one
    group = Group(children_of(launch, launch_json, child.to_args(), recording, replay, sim_bus.to_args(), run_dir / "view.rrd" if view else None, run_key=run_key), out=out)
    sim = group.children["sim"]
    sim.argv += ["--wait-for", "launcher"]  # its run starts once the launcher's subscriptions are in (RunWatch)
    group.start_one(sim)
    if endpoint is not None and not wait_listening(endpoint, 30.0, lambda: sim.popen is not None and sim.popen.poll() is None):
        exited = sim.popen.poll() if sim.popen is not None else None
        group.stop()
        group.say(f"the sim did not listen on {endpoint}: " + " | ".join(sim.tail))
        code = exit_status(exited) if exited else EXIT_FAILED
        return LaunchResult(code, None, recording, [f"sim: not listening on {endpoint}"], time.monotonic() - t0, list(group.lines), reason=f"the sim did not listen on {endpoint}")
    with Bus(child, launch.run_id, "launcher", seal=seal.Seal(seal.parse_key(run_key))) as bus:
        watch = RunWatch(bus)
        bus.declare_alive()  # after the subscriptions: the sim waits for it (--wait-for launcher)
        group.on_lost = ask_stop(bus)
        supervise(group, bus, stop, threading.Event())
        watch.wait_end(sim.returncode, stop.is_set() or bool(group.lost))
    return result_of(group, watch, stop, recording, t0)
