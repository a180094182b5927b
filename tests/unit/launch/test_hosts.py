"""Multi-host launch files, each process's access and the ACL made from it, without a bus."""

from __future__ import annotations

from pathlib import Path

import pytest

from ardoise.errors import SpecError
from ardoise.launch import access, hosts, security
from ardoise.launch.load import load as load_launch
from ardoise.spec import launch as launchfile

ROOT = Path(__file__).resolve().parents[3]
TRAP = ROOT / "scenarios" / "trap"

HEAD = f"""run: split
scene: {TRAP / "scene.yaml"}
hosts:
  a: {{address: 10.0.0.1}}
  b: {{address: 10.0.0.2, port: 7500}}
"""
AGENTS = """agents:
  - {name: repulsion, kind: repulsion, host: b}
  - {name: attraction, kind: attraction}
devices:
  - {name: spacemouse, kind: track, file: %s, host: b, buttons: {0: "pause:attraction"}}
""" % (TRAP / "operator.csv")


def load(tmp_path: Path, text: str) -> launchfile.Launch:
    p = tmp_path / "launch.yaml"
    p.write_text(text)
    return load_launch(p)


def test_placement_defaults_to_the_sim_host(tmp_path: Path) -> None:
    launch = load(tmp_path, HEAD + "sim_host: a\n" + AGENTS)
    assert hosts.placement(launch.spec) == {"sim": "a", "recorder": "a", "repulsion": "b", "attraction": "a", "spacemouse": "b"}
    assert hosts.security_of(launch.spec) == launchfile.SecurityEntry()  # on by default across hosts


def test_an_unknown_host_is_named_with_its_field_and_line(tmp_path: Path) -> None:
    with pytest.raises(SpecError) as e:
        load(tmp_path, HEAD + AGENTS.replace("host: b}", "host: c}", 1))
    assert "agents[0].host" in str(e.value) and "unknown host 'c'" in str(e.value) and "(a, b)" in str(e.value)
    assert "launch.yaml:7" in str(e.value)
    with pytest.raises(SpecError, match="record.host"):
        load(tmp_path, HEAD + "record: {host: z}\n")
    with pytest.raises(SpecError, match="port"):
        load(tmp_path, HEAD.replace("port: 7500", "port: 70000"))


def test_a_one_machine_file_cannot_place_processes(tmp_path: Path) -> None:
    with pytest.raises(SpecError, match="declares no hosts"):
        load(tmp_path, f"run: x\nscene: {TRAP / 'scene.yaml'}\nagents:\n  - {{name: a, kind: attraction, host: b}}\n")


def test_access_comes_from_the_agents_declared_reads_and_writes(tmp_path: Path) -> None:
    launch = load(tmp_path, HEAD + AGENTS)
    acc = access.of_launch(launch)
    assert acc["attraction"].writes[0] == "agent/attraction/contribution"
    assert "tick" in acc["attraction"].reads and "world/poses" in acc["attraction"].reads
    assert "agent/attraction/memo" in acc["attraction"].reads
    assert "control/request" in acc["spacemouse"].writes  # it has buttons
    assert "world/poses" not in acc["spacemouse"].reads
    assert acc["sim"].writes == ("**",)


def test_the_acl_is_default_deny_and_per_process(tmp_path: Path) -> None:
    launch = load(tmp_path, HEAD + AGENTS)
    conf = security.acl("R", access.of_launch(launch), ["router-a", "router-b"])
    assert conf["enabled"] and conf["default_permission"] == "deny"
    rules = {r["id"]: r for r in conf["rules"]}
    writes = rules["p-attraction-writes"]
    assert writes["flows"] == ["ingress"] and "put" in writes["messages"]
    assert "ardoise/R/agent/attraction/contribution" in writes["key_exprs"]
    assert not any("world/poses" in k for k in writes["key_exprs"])
    subjects = {s["id"]: s for s in conf["subjects"]}
    assert subjects["p-attraction"] == {"id": "p-attraction", "usernames": ["attraction"]}
    assert subjects["routers"]["cert_common_names"] == ["router-a", "router-b"]


def test_certs_and_the_router_config(tmp_path: Path) -> None:
    launch = load(tmp_path, HEAD + AGENTS)
    with pytest.raises(SpecError, match="no users file"):
        security.Secrets.load(launch)
    security.generate(launch, security.certs_dir(launch), list(access.of_launch(launch)))
    secrets = security.Secrets.load(launch)
    assert set(secrets.passwords) >= {"sim", "recorder", "repulsion", "attraction", "spacemouse", "operator-tools", "router-a", "router-b"}
    assert (security.certs_dir(launch) / "users.txt").stat().st_mode & 0o077 == 0
    from cryptography import x509

    cert = x509.load_pem_x509_certificate((security.certs_dir(launch) / "b.pem").read_bytes())
    assert cert.subject.rfc4514_string().startswith("CN=router-b")
    ips = [str(ip) for ip in cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value.get_values_for_type(x509.IPAddress)]
    assert "10.0.0.2" in ips
    conf = security.router_config("b", launchfile.SecurityEntry(), secrets, "R", access.of_launch(launch), ["router-a", "router-b"])
    assert conf["transport"]["link"]["tls"]["enable_mtls"] is True
    assert conf["transport"]["auth"]["usrpwd"]["user"] == "router-b"
    with pytest.raises(SpecError, match="needs security.tls"):
        security.router_config("b", launchfile.SecurityEntry(tls=False), secrets, "R", access.of_launch(launch), ["router-a", "router-b"])
    with pytest.raises(SpecError, match="no password for 'stranger'"):
        secrets.password("stranger")


def test_a_host_plan_connects_the_routers_and_the_local_processes(tmp_path: Path) -> None:
    launch = load(tmp_path, HEAD + "security: {tls: false, auth: false, acl: false}\n" + AGENTS)
    plan = hosts.plan(launch, "b", tmp_path / "run")
    assert plan.router.mode == "router" and plan.router.listen[0] == "tcp/10.0.0.2:7500"
    assert plan.router.connect == ["tcp/10.0.0.1:7447"]
    assert sorted(plan.local) == ["repulsion", "spacemouse"] and not plan.primary
    # no security: the processes of every host are peers of one mesh, introduced (gossip) by the
    # sim's host's router, the only router on it; they listen where the other host reaches them
    repulsion = plan.child_configs["repulsion"]
    assert repulsion.mode == "peer" and repulsion.connect == ["tcp/10.0.0.1:7447"]
    assert repulsion.listen == ["tcp/10.0.0.2:0"]
    primary = hosts.plan(launch, "a", tmp_path / "run-a")
    assert {n: c.connect for n, c in primary.child_configs.items()} == {n: [primary.local_endpoint] for n in ("sim", "recorder", "attraction")}
    assert primary.child_configs["sim"].listen == ["tcp/10.0.0.1:0"]
    secured = load(tmp_path, HEAD + AGENTS)
    security.generate(secured, security.certs_dir(secured), list(access.of_launch(secured)))
    plan = hosts.plan(secured, "b", tmp_path / "run2")
    # secured: clients, so that the router authenticates them and every message passes its ACL
    assert plan.child_configs["repulsion"].mode == "client"
    assert plan.child_configs["repulsion"].connect == [f"unixsock-stream/{hosts.socket_path(secured.run_id, 'b')}"]
    assert "tls/10.0.0.2:7500" in plan.router.listen and plan.router.connect == ["tls/10.0.0.1:7447"]
    with pytest.raises(SpecError, match="no host 'c'"):
        hosts.plan(launch, "c", tmp_path / "run")
    # security given, all off, no hosts: one implicit loopback host, its peers meshed through its router
    one = load(tmp_path, f"run: one\nscene: {TRAP / 'scene.yaml'}\nsecurity: {{tls: false, auth: false, acl: false}}\n" + AGENTS.replace(", host: b", ""))
    plan = hosts.plan(one, hosts.LOCAL, tmp_path / "run3")
    assert {c.listen[0] for c in plan.child_configs.values()} == {"tcp/127.0.0.1:0"}
    assert {tuple(c.connect) for c in plan.child_configs.values()} == {(plan.local_endpoint,)} and plan.primary
