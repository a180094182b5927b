"""A run split over two hosts (network namespaces joined by veth), secured or not, with its link cut mid-run.

    host a: router, sim, recorder, operator ══ TLS ══ host b: router, repulsion, attraction, spacemouse

Secured, every message between the hosts crosses the routers' link; unsecured, the processes of
both hosts are peers of one mesh (``launch/hosts.py``), linked directly.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from ardoise.bus.mcapfile import read
from tests.integration.conftest import TRAP, cli, wait_for
from tests.integration.netns import TwoHosts, launch_yaml, skip_reason

pytestmark = pytest.mark.timeout(300)

_REASON = skip_reason()
if _REASON is not None:
    pytest.skip(_REASON, allow_module_level=True)

BODY = """run: twohosts
mode: lockstep
tick_hz: 100
max_ticks: MAX_TICKS
stop_on_goal: STOP
deadline_s: 0.3
stall_timeout_s: 60
scene: TRAP/scene.yaml
agents:
  - {name: repulsion, kind: repulsion, rate: 1, params: {margin_m: 0.03}, host: b}
  - {name: attraction, kind: attraction, rate: 2, host: b}
  - {name: operator, kind: operator, rate: 3, params: {device: spacemouse}}
devices:
  - {name: spacemouse, kind: track, file: TRAP/operator.csv, host: b}
""".replace("TRAP", str(TRAP))


def body(max_ticks: int, stop: bool) -> str:
    return BODY.replace("MAX_TICKS", str(max_ticks)).replace("STOP", "true" if stop else "false")


@pytest.fixture
def hosts():
    tag = f"ard{os.getpid() % 100000}"
    h = TwoHosts(tag, 20 + os.getpid() % 200).create()
    try:
        yield h
    finally:
        h.remove()


def _start(argv: list[str], log: Path) -> subprocess.Popen:
    return subprocess.Popen(argv, stdout=open(log, "w"), stderr=subprocess.STDOUT, text=True)


def _run_two(hosts: TwoHosts, launch: Path, tmp: Path, rec: Path, during=None) -> tuple[str, str]:  # type: ignore[no-untyped-def]
    """Both hosts' launchers (b first: it waits for a's run); returns their logs."""
    b = _start(hosts.b.ardoise("launch", str(launch), "--host", "b", "--out", str(tmp / "out_b")), tmp / "b.log")
    a = _start(hosts.a.ardoise("launch", str(launch), "--host", "a", "--out", str(tmp / "out_a"), "--record", str(rec), "--no-report"), tmp / "a.log")
    try:
        if during is not None:
            during(a)
        a.wait(timeout=240)
        b.wait(timeout=60)
    finally:
        for p in (a, b):
            if p.poll() is None:
                p.kill()
    la, lb = (tmp / "a.log").read_text(), (tmp / "b.log").read_text()
    assert a.returncode == 0, la
    assert b.returncode == 0, lb
    return la, lb


def test_a_run_over_two_hosts_reaches_its_goal_and_replays_bit_exact_on_one(hosts: TwoHosts, tmp_path: Path) -> None:
    launch = launch_yaml(tmp_path / "run", hosts, body(1500, True))
    assert cli("certs", str(launch)).returncode == 0
    rec = tmp_path / "two.mcap"
    la, lb = _run_two(hosts, launch, tmp_path, rec)
    assert f"router on tls/{hosts.a.address}:7447" in la and "here: sim, recorder, operator" in la
    assert "here: repulsion, attraction, spacemouse" in lb
    outcome = json.loads(read(rec).topic("run/outcome")[0].payload)
    assert outcome["reached"] is True
    writers = {json.loads(r.payload)["agent"] for r in read(rec).topic("agent/repulsion/info")}
    assert writers == {"repulsion"}  # the agent on host b announced itself through the routers
    p = cli("replay", str(rec), "--verify", "--out", str(tmp_path / "replay"))  # on this machine alone
    assert p.returncode == 0, p.stdout + p.stderr
    assert "identical" in p.stdout


def _direct_links(hosts: TwoHosts, router_port: int = 7447) -> list[str]:
    """Host b's established TCP connections to host a that are not a router's (``ss`` in b's namespace)."""
    p = subprocess.run(hosts.b.argv("ss", "-Htn", "state", "established"), capture_output=True, text=True, check=True)
    out = []
    for line in p.stdout.splitlines():
        local, peer = line.split()[2:4]
        if peer.rsplit(":", 1)[0] == hosts.a.address and f":{router_port}" not in (local[-5:], peer[-5:]):
            out.append(line)
    return out


TOOL = """
import json, os, sys, threading, zenoh
conf = zenoh.Config()
conf.insert_json5("mode", '"client"')
conf.insert_json5("connect/endpoints", json.dumps([sys.argv[1]]))
conf.insert_json5("scouting/multicast/enabled", "false")
session = zenoh.open(conf)
seen = {}
def on_sample(sample):
    key = str(sample.key_expr).split("/", 2)[2]
    seen[key] = seen.get(key, 0) + 1
sub = session.declare_subscriber("ardoise/**", on_sample)
threading.Event().wait(float(sys.argv[2]))  # listen this long (the measurement window, not a synchronisation)
print(json.dumps(seen), flush=True)
os._exit(0)
"""


def _tool_on_b(hosts: TwoHosts, listen_s: float = 2.0) -> dict[str, int]:
    """What a zenoh client of host b's router (a tool: panel, view) receives in ``listen_s``, by key."""
    p = subprocess.run(hosts.b.argv(sys.executable, "-c", TOOL, f"tcp/{hosts.b.address}:7447", str(listen_s)), capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout)


LEASE_S = 10.0  # zenoh's default lease: a link silent this long is closed, and what was in flight is lost


@pytest.mark.parametrize(
    ("secured", "outage_s"),
    [(True, 3.0), (False, 3.0), (True, LEASE_S + 4), (False, LEASE_S + 4)],
    ids=["routed-auth", "mesh-unsecured", "routed-auth-past-lease", "mesh-unsecured-past-lease"],
)
def test_the_link_cut_mid_run_holds_the_barrier_and_loses_nothing(hosts: TwoHosts, tmp_path: Path, secured: bool, outage_s: float) -> None:
    """The veth link goes down mid-run: the lockstep master waits at the barrier (a stall naming
    host b's agents is recorded), the run resumes when the link is back, every tick and every due
    contribution is there, and the recording replays bit-exact. Secured (password auth), host b's
    processes reach the sim through both routers; unsecured, they are peers linked directly to host
    a's (seen with ``ss``), and the cut takes those links down too. Past zenoh's lease the links
    close and what was in flight is lost: the master's resends of the stalled tick get it through."""
    ticks = 2500
    security = "{tls: false, auth: true, acl: false}" if secured else "{tls: false, auth: false, acl: false}"
    launch = launch_yaml(tmp_path / "run", hosts, body(ticks, False), security=security)
    if secured:
        assert cli("certs", str(launch)).returncode == 0
    rec = tmp_path / "cut.mcap"

    def cut(a: subprocess.Popen) -> None:
        log = tmp_path / "a.log"
        wait_for(lambda: "processes of host a alive" in log.read_text() or a.poll() is not None, 90, "host a's processes alive")
        wait_for(lambda: (rec.exists() and rec.stat().st_size > 20_000) or a.poll() is not None, 90, "ticks being recorded")
        assert a.poll() is None, log.read_text()
        wait_for(lambda: "all 3 processes of host b alive" in (tmp_path / "b.log").read_text(), 90, "host b's launcher sees its processes")
        direct = _direct_links(hosts)
        if secured:
            assert not direct, direct  # every message between the hosts crosses the routers' link
        else:
            assert len(direct) >= 9, direct  # repulsion, attraction, spacemouse: each linked to sim, recorder, operator
            if outage_s < LEASE_S:  # no router forwards the run's traffic, yet a tool on host b's router sees all of it
                seen = _tool_on_b(hosts)
                assert seen.get("tick", 0) > 0 and seen.get("agent/repulsion/contribution", 0) > 0, seen  # from host a, from host b
                assert seen.get("agent/operator/contribution", 0) > 0, seen  # host a's agent
        hosts.link(up=False)
        try:
            threading.Event().wait(outage_s)  # the outage itself (not a synchronisation)
        finally:
            hosts.link(up=True)

    _run_two(hosts, launch, tmp_path, rec, during=cut)
    r = read(rec)
    seen = [json.loads(x.payload)["tick"] for x in r.topic("tick")]
    assert seen == list(range(len(seen))) and len(seen) >= ticks
    stalls = [json.loads(x.payload) for x in r.topic("diag/stall")]
    assert stalls, "the master did not wait at the barrier during the outage"
    assert set(stalls[0]["waiting_for"]) & {"repulsion", "attraction", "device:spacemouse"}  # host b's (meshed, each its own link)
    repulsion = [json.loads(x.payload)["tick"] for x in r.topic("agent/repulsion/contribution")]
    assert repulsion == list(range(len(repulsion))) and len(repulsion) >= ticks  # rate 1: one per tick, none lost
    p = cli("replay", str(rec), "--verify", "--out", str(tmp_path / "replay"))
    assert p.returncode == 0, p.stdout + p.stderr
