"""``ardoise launch <file> --host <name>``: one host's share of a multi-host run.

The launcher opens the host's router (``launch/hosts.py``), then starts the processes
placed on this host, which join the bus through it when the run is secured (its clients),
or as peers of one mesh of all hosts' processes otherwise (``launch/hosts.py``). On the sim's host (the primary) it makes the
run id and announces it with a liveliness token; the other hosts find the run
through the primary's router (or are given ``--run-id``). The primary's launcher
ends when the sim ends, as on one machine; another host's ends when its processes
have ended with the run (they stop at the sim's stop tick), or when the run's
outcome is published and they linger, or on Ctrl-C.
"""

from __future__ import annotations

import os
import tempfile
import threading
import time
from pathlib import Path

import msgspec

from ardoise.bus import keys, seal
from ardoise.bus.blackboard import Bus
from ardoise.bus.session import BusConfig, open_session
from ardoise.errors import ArdoiseError
from ardoise.launch import hosts as hosts_mod
from ardoise.launch import security
from ardoise.launch.group import Group
from ardoise.launch.supervision import LaunchResult, RunWatch, ask_stop, children_of, result_of, supervise
from ardoise.spec import launch as launchfile

DISCOVER_S = 60.0  # how long another host waits for the primary's run to appear


def launcher_name(host: str) -> str:
    return f"launcher-{host}"


def discover_run(launch: launchfile.Launch, host: str, deadline_s: float = DISCOVER_S) -> str:
    """The id of the run of this launch file that the sim's host is running now."""
    spec = launch.spec
    hosts = hosts_mod.hosts_of(spec)
    primary = hosts_mod.placement(spec)["sim"]
    sec = hosts_mod.security_of(spec)
    tls = sec is not None and sec.tls
    fragment: dict = {}
    if sec is not None:
        secrets = security.Secrets.load(launch)
        fragment = security.client_config(security.router_user(host), sec, secrets)
        if tls:
            ca, cert, key = secrets.host_files(host)
            fragment.setdefault("transport", {})["link"] = {
                "tls": {"root_ca_certificate": str(ca), "connect_certificate": str(cert), "connect_private_key": str(key), "enable_mtls": True, "verify_name_on_connect": True}
            }
    with tempfile.TemporaryDirectory(prefix="ardoise-discover-") as tmp:  # the same config-file path as every process's
        conf = BusConfig(mode="client", listen=[], connect=[hosts_mod.endpoint(hosts[primary], tls)], config_file=str(security.write_config(Path(tmp) / "discover.json5", fragment)))
        return _discover(conf, spec.run, host, primary, deadline_s)


def _discover(conf: BusConfig, name: str, host: str, primary: str, deadline_s: float) -> str:
    where = conf.connect[0]
    end = time.monotonic() + deadline_s
    pattern = f"{keys.PREFIX}/*/alive/{launcher_name(primary)}"
    last_error = "no answer"
    while time.monotonic() < end:
        try:
            session = open_session(conf)
        except Exception as exc:  # noqa: BLE001 - the primary's router is not up yet: retry
            last_error = str(exc)
            threading.Event().wait(0.5)
            continue
        try:
            found = set()
            for reply in session.liveliness().get(pattern, timeout=2.0):
                if reply.ok is not None:
                    run = str(reply.ok.key_expr).split("/")[1]
                    if run.startswith(f"{name}-"):
                        found.add(run)
        finally:
            session.close()
        if len(found) == 1:
            return found.pop()
        if len(found) > 1:
            raise ArdoiseError(f"host {host}: several runs of {name!r} on {primary}: {', '.join(sorted(found))}; give --run-id")
        threading.Event().wait(0.3)
    raise ArdoiseError(f"host {host}: no run of {name!r} announced by host {primary} at {where} within {deadline_s:g} s ({last_error}); start its launcher, or give --run-id")


def _run_key(launch: launchfile.Launch) -> str | None:
    """The key that seals the run's writes (``bus/seal.py``), the same on every host:
    ``ARDOISE_RUN_KEY`` when the user gives one, else, secured, derived from the users file
    every host holds and the run id; an unsecured run without one is unsealed (a trusted network)."""
    given = os.environ.get(seal.ENV)
    if given:
        return given
    if hosts_mod.security_of(launch.spec) is not None:
        return seal.derived_key(security.Secrets.load(launch).folder / security.USERS, launch.run_id)
    return None


def run(launch: launchfile.Launch, host: str | None, out_dir: Path, recording: Path | None, quiet: bool, stop_event: threading.Event | None, view: bool, run_id: str | None) -> LaunchResult:
    spec = launch.spec
    hosts = hosts_mod.hosts_of(spec)
    if host is None:
        if spec.hosts:
            raise ArdoiseError(f"{launch.source} places processes on hosts {', '.join(spec.hosts)}: give --host NAME (this machine's share)")
        host = hosts_mod.LOCAL
    if host not in hosts:
        raise ArdoiseError(f"--host {host}: not a host of {launch.source} (expected one of {', '.join(hosts)})")
    primary = hosts_mod.placement(spec)["sim"] == host
    if run_id is None and not primary:
        run_id = discover_run(launch, host)
    if run_id is not None:
        launch = msgspec.structs.replace(launch, run_id=run_id)
    out_dir.mkdir(parents=True, exist_ok=True)
    run_dir = out_dir / launch.run_id
    run_dir.mkdir(parents=True, exist_ok=True)
    launch_json = run_dir / "launch.json"
    launch_json.write_bytes(launchfile.to_json(launch))
    plan = hosts_mod.plan(launch, host, run_dir, view=view and primary)
    if "recorder" not in plan.local:
        recording = None
    elif recording is None:
        recording = launchfile.recording_path(launch, out_dir)
    if recording is not None:
        recording.parent.mkdir(parents=True, exist_ok=True)
    lines: list[str] = []
    out = (lambda line: lines.append(line)) if quiet else None
    stop = stop_event or threading.Event()
    t0 = time.monotonic()
    run_key = _run_key(launch)
    kids = children_of(
        launch,
        launch_json,
        [],
        recording,
        view=run_dir / "view.rrd" if (view and primary) else None,
        bus_of=lambda name: plan.child_configs[name].to_args() if name in plan.child_configs else [],
        only=set(plan.local),
        run_key=run_key,
    )
    group = Group(kids, out=out)
    group.say(
        f"host {host}: router on {', '.join(plan.router.listen)}"
        + (f", linked to {', '.join(plan.router.connect)}" if plan.router.connect else "")
        + f"; run {launch.run_id}; here: {', '.join(plan.local) or 'nothing'}"
    )
    with Bus(plan.router, launch.run_id, launcher_name(host), seal=seal.Seal(seal.parse_key(run_key) if run_key else None)) as bus:
        bus.declare_alive()  # the run's announcement (another host finds the run id through it)
        watch = RunWatch(bus)  # before any process here starts (the sim too, on its host)
        ended = watch.ended
        group.on_lost = ask_stop(bus)  # written by launcher-<host>: see keys.RUN_STOP
        finished = threading.Event()
        if not plan.local:
            group.say(f"host {host}: no process placed here")
        else:
            if not primary:  # the run ended: this host's processes stop at the stop tick, or are stopped

                def linger() -> None:
                    if ended.wait() and not finished.wait(10.0):
                        stop.set()

                threading.Thread(target=linger, daemon=True).start()
            supervise(group, bus, stop, finished, f" of host {host}")
        sim = group.children.get("sim")
        if sim is not None:
            watch.wait_end(sim.returncode, stop.is_set() or bool(group.lost))
    hosts_mod.socket_path(launch.run_id, host).unlink(missing_ok=True)
    return result_of(group, watch, stop, recording, t0, ended=ended.is_set() and not primary)  # another host's share ends with the run
