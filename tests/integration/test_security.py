"""A secured run on one machine: strangers are refused, and the ACL holds each process to its declared keys.

test sessions ──▶ router (launcher, tcp + tls on loopback) ◀── sim, recorder, agents (clients, user/password)
"""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import threading

import pytest
import zenoh

from ardoise.bus.session import BusConfig, zenoh_config
from tests.integration.conftest import TRAP, cli, wait_for

pytestmark = pytest.mark.timeout(240)

LAUNCH = f"""run: secured
mode: realtime
tick_hz: 20
max_ticks: 100000
stop_on_goal: false
scene: {TRAP / "scene.yaml"}
security: {{tls: true, auth: true, acl: true}}
agents:
  - {{name: repulsion, kind: repulsion, rate: 1}}
  - {{name: attraction, kind: attraction, rate: 2}}
devices:
  - {{name: spacemouse, kind: track, file: {TRAP / "operator.csv"}}}
"""


def _session(endpoint: str, user: str | None = None, password: str | None = None, tls: dict | None = None) -> zenoh.Session:
    conf = zenoh_config(BusConfig(mode="client", listen=[], connect=[endpoint]))
    if user is not None:
        conf.insert_json5("transport/auth/usrpwd", json.dumps({"user": user, "password": password}))
    if tls is not None:
        conf.insert_json5("transport/link/tls", json.dumps(tls))
    return zenoh.open(conf)


@pytest.fixture(scope="module")
def secured(tmp_path_factory):  # type: ignore[no-untyped-def]
    tmp = tmp_path_factory.mktemp("secured")
    launch = tmp / "launch.yaml"
    launch.write_text(LAUNCH)
    p = cli("certs", str(launch))
    assert p.returncode == 0, p.stderr
    passwords = dict(line.split(":", 1) for line in (tmp / "certs" / "users.txt").read_text().splitlines())
    log = tmp / "launch.log"
    proc = subprocess.Popen([sys.executable, "-m", "ardoise.cli", "launch", str(launch), "--out", str(tmp / "runs"), "--no-report"], stdout=open(log, "w"), stderr=subprocess.STDOUT)
    try:
        wait_for(lambda: "processes of host local alive" in log.read_text() or proc.poll() is not None, 90, "the secured run's processes alive")
        text = log.read_text()
        assert proc.poll() is None, text
        m = re.search(r"router on (tcp/127\.0\.0\.1:\d+), (tls/127\.0\.0\.1:\d+), unixsock-stream/\S+; run (\S+);", text)
        assert m, text
        yield {"tcp": m.group(1), "tls": m.group(2), "run": m.group(3), "passwords": passwords, "certs": tmp / "certs", "log": log, "proc": proc}
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()


def test_a_client_without_credentials_cannot_join(secured) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(zenoh.ZError):
        _session(secured["tcp"]).close()  # no user
    with pytest.raises(zenoh.ZError):
        _session(secured["tcp"], "attraction", "not-its-password").close()
    with pytest.raises(zenoh.ZError):  # TLS without a client certificate signed by the run's CA
        _session(secured["tls"], "attraction", secured["passwords"]["attraction"], tls={"root_ca_certificate": str(secured["certs"] / "ca.pem")}).close()


def test_a_process_may_write_and_read_only_its_declared_keys(secured) -> None:  # type: ignore[no-untyped-def]
    run, pw = secured["run"], secured["passwords"]
    head = f"ardoise/{run}/"
    seen: list[str] = []
    poses_seen_by_device: list[str] = []
    observer = _session(secured["tcp"], "recorder", pw["recorder"])  # reads everything
    intruder = _session(secured["tcp"], "attraction", pw["attraction"])
    device = _session(secured["tcp"], "spacemouse", pw["spacemouse"])  # reads the tick and control/state only
    try:
        lock = threading.Lock()

        def on_sample(s: zenoh.Sample) -> None:
            with lock:
                seen.append(str(s.key_expr)[len(head) :] + ("<-probe" if s.attachment is not None and s.attachment.to_bytes() == b"probe" else ""))

        observer.declare_subscriber(f"{head}**", on_sample)
        device.declare_subscriber(f"{head}world/poses", lambda s: poses_seen_by_device.append("poses"))
        ticks = device.declare_subscriber(f"{head}tick", zenoh.handlers.FifoChannel(1000))
        wait_for(lambda: any(k == "world/poses" for k in list(seen)), 30, "the observer sees the run")
        # undeclared writes first, then a declared one on the same session (in order): the declared one
        # arriving while the others never do shows they were refused, not late
        intruder.put(f"{head}world/poses", b'{"forged": true}', attachment=b"probe")
        intruder.put(f"{head}agent/repulsion/contribution", b'{"forged": true}', attachment=b"probe")
        intruder.put(f"{head}control/request", b'{"forged": true}', attachment=b"probe")
        intruder.put(f"{head}diag/log/attraction", b'{"schema": "probe"}', attachment=b"probe")
        wait_for(lambda: "diag/log/attraction<-probe" in list(seen), 30, "the declared write arrives")
        with lock:
            probes = [k for k in seen if k.endswith("<-probe")]
        assert probes == ["diag/log/attraction<-probe"], probes
        n = sum(1 for k in list(seen) if k == "world/poses")
        wait_for(lambda: sum(1 for k in list(seen) if k == "world/poses") >= n + 10, 30, "more poses published")
        assert ticks.try_recv() is not None  # the device reads the tick it declared...
        assert poses_seen_by_device == []  # ...and never the poses it did not
    finally:
        for s in (observer, intruder, device):
            s.close()
    assert secured["proc"].poll() is None, secured["log"].read_text()  # the run went on
