"""TLS, user/password authentication and least-privilege access control for a run's bus.

``ardoise certs <launch file>`` writes, into the launch file's ``security.certs`` folder:

* ``ca.pem`` / ``ca.key``: a certificate authority of the run's own;
* ``<host>.pem`` / ``<host>.key``: each host's certificate, for its address, signed by it;
* ``users.txt``: one ``user:password`` line per process of the launch file, per host
  router (``router-<host>``) and for the operator's tools (``operator``); mode 0600.

Copy the folder to every host (the key files are secrets). At run time:

* the routers link to each other over mutual TLS (``tls/<address>:<port>``): a node
  without a certificate signed by the run's CA cannot even open a link;
* every session authenticates with its user and password (zenoh ``usrpwd``),
  routers included; an unknown user is refused;
* each router enforces an access-control list generated from each process's declared
  reads and writes (``launch/access.py``), default deny: a process may subscribe to and
  query only what it reads, and publish only what it writes.
"""

from __future__ import annotations

import datetime as _dt
import ipaddress
import json
import os
import secrets as _secrets
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from ardoise.bus import keys
from ardoise.errors import SpecError
from ardoise.launch.access import Access
from ardoise.spec import launch as launchfile

if TYPE_CHECKING:  # optional at run time (the multihost extra)
    from cryptography import x509
    from cryptography.hazmat.primitives.asymmetric import ec

USERS = "users.txt"
CA = "ca.pem"


def router_user(host: str) -> str:
    return f"router-{host}"


def certs_dir(launch: launchfile.Launch) -> Path:
    sec = launch.spec.security or launchfile.SecurityEntry()
    p = Path(sec.certs).expanduser()
    return p if p.is_absolute() else Path(launch.base_dir) / p


# -- generation -----------------------------------------------------------------------------------
def _name(common: str) -> x509.Name:
    from cryptography import x509  # optional (the multihost extra): only ardoise certs needs cryptography
    from cryptography.x509.oid import NameOID

    return x509.Name([x509.NameAttribute(NameOID.ORGANIZATION_NAME, "ardoise"), x509.NameAttribute(NameOID.COMMON_NAME, common)])


def _write_key(path: Path, key: ec.EllipticCurvePrivateKey) -> None:
    from cryptography.hazmat.primitives import serialization  # optional (the multihost extra): only ardoise certs needs cryptography

    data = key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8, serialization.NoEncryption())
    path.write_bytes(data)
    path.chmod(0o600)


def _write_cert(path: Path, cert: x509.Certificate) -> None:
    from cryptography.hazmat.primitives import serialization  # optional (the multihost extra): only ardoise certs needs cryptography

    path.write_bytes(cert.public_bytes(serialization.Encoding.PEM))


def _san(address: str) -> x509.SubjectAlternativeName:
    from cryptography import x509  # optional (the multihost extra): only ardoise certs needs cryptography

    names: list[x509.GeneralName] = [x509.DNSName("localhost"), x509.IPAddress(ipaddress.ip_address("127.0.0.1"))]
    try:
        names.append(x509.IPAddress(ipaddress.ip_address(address)))
    except ValueError:
        names.append(x509.DNSName(address))
    return x509.SubjectAlternativeName(names)


def generate(launch: launchfile.Launch, out: Path, users: list[str], days: int = 365) -> list[Path]:
    """Write the CA, one certificate per host and the users' passwords into ``out``."""
    from cryptography import x509  # optional (the multihost extra): only ardoise certs needs cryptography
    from cryptography.hazmat.primitives import hashes
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import ExtendedKeyUsageOID

    out.mkdir(parents=True, exist_ok=True)
    out.chmod(0o700)
    now = _dt.datetime.now(_dt.UTC) - _dt.timedelta(minutes=5)
    until = now + _dt.timedelta(days=days)
    ca_key = ec.generate_private_key(ec.SECP256R1())
    ca_name = _name(f"ardoise CA {launch.spec.run}")
    ca = (
        x509.CertificateBuilder()
        .subject_name(ca_name)
        .issuer_name(ca_name)
        .public_key(ca_key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now)
        .not_valid_after(until)
        .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
        .add_extension(
            x509.KeyUsage(
                digital_signature=True,
                key_cert_sign=True,
                crl_sign=True,
                content_commitment=False,
                key_encipherment=False,
                data_encipherment=False,
                key_agreement=False,
                encipher_only=False,
                decipher_only=False,
            ),
            critical=True,
        )
        .sign(ca_key, hashes.SHA256())
    )
    written = [out / CA, out / "ca.key"]
    _write_cert(out / CA, ca)
    _write_key(out / "ca.key", ca_key)
    hosts = launch.spec.hosts or {"local": launchfile.HostEntry(address="127.0.0.1")}
    for name, h in hosts.items():
        key = ec.generate_private_key(ec.SECP256R1())
        cert = (
            x509.CertificateBuilder()
            .subject_name(_name(router_user(name)))
            .issuer_name(ca_name)
            .public_key(key.public_key())
            .serial_number(x509.random_serial_number())
            .not_valid_before(now)
            .not_valid_after(until)
            .add_extension(_san(h.address), critical=False)
            .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
            .add_extension(x509.ExtendedKeyUsage([ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH]), critical=False)
            .sign(ca_key, hashes.SHA256())
        )
        _write_cert(out / f"{name}.pem", cert)
        _write_key(out / f"{name}.key", key)
        written += [out / f"{name}.pem", out / f"{name}.key"]
    everyone = sorted({*users, *(router_user(h) for h in hosts)})
    lines = "".join(f"{u}:{_secrets.token_urlsafe(18)}\n" for u in everyone)
    path = out / USERS
    path.write_text(lines)
    path.chmod(0o600)
    written.append(path)
    return written


# -- reading ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Secrets:
    folder: Path
    passwords: dict[str, str]

    @classmethod
    def load(cls, launch: launchfile.Launch) -> Secrets:
        folder = certs_dir(launch)
        sec = launch.spec.security or launchfile.SecurityEntry()
        users = Path(sec.secrets) if sec.secrets else folder / USERS
        if not users.is_absolute():
            users = Path(launch.base_dir) / users
        if not users.is_file():
            raise SpecError(f"{users}: no users file (expected the folder `ardoise certs {launch.source}` writes, copied to this host)")
        passwords: dict[str, str] = {}
        for i, line in enumerate(users.read_text().splitlines(), 1):
            if not line.strip():
                continue
            user, sep, pw = line.partition(":")
            if not sep or not user or not pw:
                raise SpecError(f"{users}:{i}: expected `user:password`, got {line[:40]!r}")
            passwords[user] = pw
        return cls(folder, passwords)

    def password(self, user: str) -> str:
        pw = self.passwords.get(user)
        if pw is None:
            raise SpecError(f"{self.folder / USERS}: no password for {user!r} (expected one line per process: run `ardoise certs` again after changing the launch file)")
        return pw

    def host_files(self, host: str) -> tuple[Path, Path, Path]:
        files = (self.folder / CA, self.folder / f"{host}.pem", self.folder / f"{host}.key")
        for f in files:
            if not f.is_file():
                raise SpecError(f"{f}: missing (expected the CA and host {host!r}'s certificate and key written by `ardoise certs`)")
        return files

    def dictionary_file(self) -> Path:
        return self.folder / USERS


# -- zenoh configuration ---------------------------------------------------------------------------
def _abs(run: str, rel: tuple[str, ...]) -> list[str]:
    return [f"{keys.PREFIX}/{run}/{r}" for r in rel]


def acl(run: str, access: dict[str, Access], routers: list[str]) -> dict:
    """zenoh ``access_control``: default deny; each process may only do what its access says.

    The routers are told apart by their certificates' common names (``router-<host>``):
    a link between two routers is authenticated by user and password on one side only,
    the side that accepted it, but by mutual TLS on both."""
    space = [f"{keys.PREFIX}/{run}/**"]
    rules: list[dict] = [
        {
            "id": "routers",
            "permission": "allow",
            "flows": ["ingress", "egress"],
            "key_exprs": ["**"],
            "messages": ["put", "delete", "declare_subscriber", "query", "declare_queryable", "reply", "liveliness_token", "declare_liveliness_subscriber", "liveliness_query"],
        },
        # what a router sends a process of the run: the run's data, its declarations and replies
        {
            "id": "to-processes",
            "permission": "allow",
            "flows": ["egress"],
            "key_exprs": space,
            "messages": ["put", "delete", "declare_subscriber", "query", "declare_queryable", "reply", "liveliness_token", "declare_liveliness_subscriber", "liveliness_query"],
        },
        {"id": "liveliness-watch", "permission": "allow", "flows": ["ingress"], "key_exprs": [keys.liveliness_all(run)], "messages": ["declare_liveliness_subscriber", "liveliness_query"]},
    ]
    subjects: list[dict] = [{"id": "routers", "cert_common_names": routers}]
    policies: list[dict] = [{"rules": ["routers"], "subjects": ["routers"]}]
    everyone = sorted(access)
    subjects.append({"id": "processes", "usernames": everyone})
    policies.append({"rules": ["to-processes", "liveliness-watch"], "subjects": ["processes"]})
    for name in everyone:
        a = access[name]
        rid = f"p-{name}"
        rules.append({"id": f"{rid}-reads", "permission": "allow", "flows": ["ingress"], "key_exprs": _abs(run, a.reads), "messages": ["declare_subscriber", "query"]})
        rules.append({"id": f"{rid}-writes", "permission": "allow", "flows": ["ingress"], "key_exprs": _abs(run, a.writes), "messages": ["put", "delete", "declare_queryable", "reply"]})
        rules.append({"id": f"{rid}-alive", "permission": "allow", "flows": ["ingress"], "key_exprs": [keys.liveliness(run, name)], "messages": ["liveliness_token"]})
        subjects.append({"id": rid, "usernames": [name]})
        policies.append({"rules": [f"{rid}-reads", f"{rid}-writes", f"{rid}-alive"], "subjects": [rid]})
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects, "policies": policies}


def router_config(host: str, sec: launchfile.SecurityEntry, secrets: Secrets, run: str, access: dict[str, Access], routers: list[str]) -> dict:
    """The zenoh configuration fragment of host ``host``'s router."""
    conf: dict = {}
    if sec.tls:
        ca, cert, key = secrets.host_files(host)
        conf["transport"] = {
            "link": {
                "tls": {
                    "root_ca_certificate": str(ca),
                    "listen_certificate": str(cert),
                    "listen_private_key": str(key),
                    "connect_certificate": str(cert),
                    "connect_private_key": str(key),
                    "enable_mtls": True,
                    "verify_name_on_connect": True,
                }
            }
        }
    if sec.auth:
        conf.setdefault("transport", {})["auth"] = {"usrpwd": {"user": router_user(host), "password": secrets.password(router_user(host)), "dictionary_file": str(secrets.dictionary_file())}}
    if sec.acl:
        if not sec.auth:
            raise SpecError("security.acl needs security.auth: the access-control list tells processes apart by their user names")
        if len(routers) > 1 and not sec.tls:
            raise SpecError("security.acl across hosts needs security.tls: the routers' access is given by their certificates")
        conf["access_control"] = acl(run, access, routers)
    return conf


def client_config(user: str, sec: launchfile.SecurityEntry, secrets: Secrets) -> dict:
    """The zenoh configuration fragment of a process that connects to its host's router as ``user``."""
    if not sec.auth:
        return {}
    return {"transport": {"auth": {"usrpwd": {"user": user, "password": secrets.password(user)}}}}


def write_config(path: Path, conf: dict) -> Path:
    """Write a zenoh configuration file readable by its owner only (it holds a password)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as f:
        json.dump(conf, f, indent=1)
    return path
