"""``ardoise launch``: start a whole run from one launch file and supervise it.

The launcher opens the hub session (a zenoh peer listening on a free loopback
port, or on the launch file's ``bus.listen``); every child connects to it and
gossip meshes them. It starts the recorder, the agents, the devices and the
sim as separate OS processes, reports when they are all alive (liveliness, no
sleeps), prefixes their logs, and when the sim ends, stops the rest.

The run's outcome reaches the launcher on its own bus session (``keys.OUTCOME``,
written by the sim: :class:`RunWatch`), never through a process's output. A process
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
import signal
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from ardoise.bus import keys, seal
from ardoise.bus import messages as m
from ardoise.bus.blackboard import Bus
from ardoise.bus.process import EXIT_ABORTED, EXIT_FAILED, EXIT_INTERRUPTED, STOP_LEVEL, describe_exit, exit_status
from ardoise.bus.session import BusConfig, free_port
from ardoise.errors import ArdoiseError
from ardoise.launch.group import Child, Group, python_argv
from ardoise.spec import launch as launchfile

SIM = "sim"  # the only writer whose outcome the launcher believes
ALIVE_S = 60.0
END_WAIT_S = 2.0  # after the sim has exited: the longest wait for its last messages still in flight


@dataclass
class LaunchResult:
    code: int
    outcome: m.Outcome | None  # the sim's run/outcome, as the launcher received it; None: the run did not end
    recording: Path | None
    failures: list[str] = field(default_factory=list)
    wall_s: float = 0.0  # the launcher's wall time, process start-up and stop included
    lines: list[tuple[str, str]] = field(default_factory=list)
    pids: dict[str, int] = field(default_factory=dict)
    reason: str = ""  # why the run ended before its end ("": it did not), for people
    loop_s: float | None = None  # the run loop: tick 0 to the outcome, as seen on the launcher's bus [s]

    @property
    def ticks_per_s(self) -> float | None:
        if self.outcome is None or not self.loop_s:
            return None
        return self.outcome.ticks / self.loop_s


class RunWatch:
    """What the launcher learns of the run on its own bus session, from the sim only (the
    writer as the bus authenticates it): the outcome (``keys.OUTCOME``), why the sim ended
    the run early (its ``diag/log/sim`` line of level ``STOP``), and the run loop's wall time
    (the first tick seen to the outcome seen). Made before the sim can start its run."""

    def __init__(self, bus: Bus) -> None:
        self.outcome: m.Outcome | None = None
        self.reason = ""
        self._first_tick: float | None = None
        self._outcome_at: float | None = None
        self._cond = threading.Condition()
        self.ended = threading.Event()  # the sim's outcome is in: the run has ended
        self._tick_sub = None
        bus.subscribe(keys.OUTCOME, self._on_outcome)
        bus.subscribe(keys.LOG(SIM), self._on_log)
        self._tick_sub = bus.subscription(keys.TICK.expr(bus.run), self._on_tick)  # the first one only

    def _on_outcome(self, _key: keys.Key, msg: m.Outcome, writer: str) -> None:
        if writer != SIM:
            return
        with self._cond:
            if self.outcome is None:
                self.outcome, self._outcome_at = msg, time.monotonic()
            self._cond.notify_all()
        self.ended.set()

    def _on_log(self, _key: keys.Key, msg: m.LogLine, writer: str) -> None:
        if writer != SIM or msg.level != STOP_LEVEL:
            return
        with self._cond:
            self.reason = msg.text
            self._cond.notify_all()

    def _on_tick(self, _sample: object) -> None:
        with self._cond:
            if self._first_tick is not None:
                return
            self._first_tick = time.monotonic()
        threading.Thread(target=self._drop_tick_subscription, daemon=True).start()  # not from zenoh's callback

    def _drop_tick_subscription(self) -> None:
        try:
            if self._tick_sub is not None:
                self._tick_sub.undeclare()
        except Exception:  # noqa: BLE001 - the session closed first: gone with it
            pass

    @property
    def loop_s(self) -> float | None:
        with self._cond:
            if self._first_tick is None or self._outcome_at is None:
                return None
            return round(self._outcome_at - self._first_tick, 3)

    def wait_end(self, code: int | None, signalled: bool, timeout_s: float = END_WAIT_S) -> None:
        """Once the sim has exited: wait, at most ``timeout_s``, for what it put on the bus just
        before and may still be in flight: the outcome when it ended its run (exit 0 or 3), its
        stop line when it ended it early (exit 3, or 0 after a signal)."""
        want_outcome = code in (0, EXIT_ABORTED)
        want_reason = code == EXIT_ABORTED or (code == 0 and signalled)
        end = time.monotonic() + timeout_s
        with self._cond:
            while (want_outcome and self.outcome is None) or (want_reason and not self.reason):
                left = end - time.monotonic()
                if left <= 0:
                    break
                self._cond.wait(left)


def ask_stop(bus: Bus) -> Callable[[Child, str], None]:
    """The group's ``on_lost``: ask the master to end the run, naming the lost process."""
    return lambda _child, why: bus.put(keys.RUN_STOP, m.RunStop(tick=-1, reason=why))


def result_of(group: Group, watch: RunWatch | None, stop: threading.Event, recording: Path | None, t0: float, ended: bool = False) -> LaunchResult:
    """The run's result: its exit code (the module's table), reason, outcome and failures."""
    sim = group.children.get("sim")
    code = exit_status(sim.returncode) if sim is not None else 0
    if group.lost and sim is not None and code == 0:
        code = EXIT_ABORTED  # the sim ended the run as asked (or was stopped): aborted all the same
    if code == 0 and group.failures:
        code = EXIT_FAILED
    if stop.is_set() and code == 0 and not ended:
        code = EXIT_INTERRUPTED
    reason = group.lost[0] if group.lost else (watch.reason if watch is not None else "")
    if not reason and sim is not None and sim.returncode is not None and sim.returncode < 0:
        reason = f"the sim died ({describe_exit(sim.returncode)})"
    for f in group.failures:
        group.say(f"failed: {f}")
    if reason:
        group.say(f"the run ended early: {reason}")
    outcome = watch.outcome if watch is not None else None
    return LaunchResult(code, outcome, recording, list(group.failures), time.monotonic() - t0, list(group.lines), group.started_pids, reason, watch.loop_s if watch is not None else None)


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
            missing = bus.wait_alive(names, ALIVE_S, cancel=finished)
            if not missing:
                group.started.set()
                group.say(f"all {len(names)} processes{what} alive")
                return
            if finished.is_set():
                return  # the group ended first, and said why
            exited = sorted(n for n in missing if group.children[n].popen is None)
            waiting = sorted(set(missing) - set(exited))
            if waiting:
                group.say(f"not alive after {ALIVE_S:g} s: {', '.join(waiting)}")
            for n in exited:
                c = group.children[n]
                how = describe_exit(c.returncode) if c.returncode is not None else "not running"
                last = c.last_lines()
                group.say(f"{n} exited ({how}) before it was alive" + (f"; its last lines: {last}" if last else ""))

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
    run_key: str | None = None,
) -> list[Child]:
    """The run's processes; ``bus_of(name)`` gives a process its own bus flags (multi-host
    runs: its credentials), ``only`` keeps the processes placed on this host; ``run_key``
    (hex) seals every process's writes (``bus/seal.py``), passed in their environment only."""
    s = launch.spec

    def flags(name: str) -> list[str]:
        if bus_of is not None:
            return bus_of(name)
        return sim_bus_args if name == "sim" and sim_bus_args is not None else bus_args

    def common(name: str) -> list[str]:
        return ["--launch-json", str(launch_json), *flags(name)]

    env = {"PYTHONPATH": os.pathsep.join(p for p in (launch.base_dir, os.environ.get("PYTHONPATH", "")) if p)}
    env[seal.ENV] = run_key or ""  # empty: an unsealed run (each process believes every writer's name)
    kids: list[Child] = []
    sim_args = ["--replay", str(replay)] if replay else []
    if view is not None and (only is None or {"sim", "view"} <= only):
        sim_args += ["--wait-for", "view"]  # the launch's view sees the run from its first tick
    kids.append(Child("sim", python_argv("sim", *common("sim"), *sim_args), env=env, essential=True, role="sim"))
    if recording is not None:
        extra = ["--replay-of", str(replay)] if replay else []
        kids.append(Child("recorder", python_argv("record", *common("recorder"), "--out", str(recording), *extra), env=env, role="recorder"))
    if view is not None:  # the Rerun view, rate-limited, into an .rrd (ardoise view --run)
        kids.append(Child("view", python_argv("view", "--run", launch.run_id, *flags("view"), "--rrd", str(view)), env=env, role="view"))
    for a in s.agents:
        kids.append(Child(a.name, python_argv("agent", a.name, *common(a.name)), a.restart, a.max_restarts, env, role="agent"))
    if replay is None:
        for d in s.devices:
            kids.append(Child(d.name, python_argv("device", d.name, *common(d.name)), d.restart, d.max_restarts, env, role="device"))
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
    ``security``) runs this machine's share, ``host`` (``launch/host_launch.py``); a
    replay always runs on this machine alone."""
    from ardoise.launch import hosts

    if replay is None and hosts.distributed(launch.spec):
        from ardoise.launch import host_launch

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
