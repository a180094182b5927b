"""Test hosts: Linux network namespaces joined by a veth pair, made and removed by the test.

    netns <tag>a (10.<n>.0.1) ══ veth ══ netns <tag>b (10.<n>.0.2)

Each namespace has its own loopback and its own address, so a process started in one
(``ip netns exec``) reaches the other only over the veth link, which the test can
take down and up. Needs root and iproute2; ``skip_reason()`` says why not, where not.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path


def skip_reason() -> str | None:
    if shutil.which("ip") is None:
        return "iproute2's `ip` is not installed: cannot create network namespaces"
    if os.geteuid() != 0:
        return "network namespaces need root (run the tests as root, or in CI)"
    probe = f"ardprobe{os.getpid()}"
    p = subprocess.run(["ip", "netns", "add", probe], capture_output=True, text=True)
    if p.returncode != 0:
        return f"`ip netns add` failed here: {p.stderr.strip()}"
    subprocess.run(["ip", "netns", "del", probe], capture_output=True)
    return None


def _ip(*args: str) -> None:
    p = subprocess.run(["ip", *args], capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError(f"ip {' '.join(args)}: {p.stderr.strip()}")


@dataclass
class Host:
    name: str
    netns: str
    address: str
    link: str

    def argv(self, *args: str) -> list[str]:
        """``args`` run inside this host's namespace."""
        return ["ip", "netns", "exec", self.netns, *args]

    def ardoise(self, *args: str) -> list[str]:
        return self.argv(sys.executable, "-m", "ardoise.cli", *args)


class TwoHosts:
    def __init__(self, tag: str, subnet: int) -> None:
        self.a = Host("a", f"{tag}a", f"10.{subnet}.0.1", f"{tag}va")
        self.b = Host("b", f"{tag}b", f"10.{subnet}.0.2", f"{tag}vb")

    def create(self) -> TwoHosts:
        for h in (self.a, self.b):
            _ip("netns", "add", h.netns)
        _ip("link", "add", self.a.link, "type", "veth", "peer", "name", self.b.link)
        for h in (self.a, self.b):
            _ip("link", "set", h.link, "netns", h.netns)
            _ip("-n", h.netns, "addr", "add", f"{h.address}/24", "dev", h.link)
            _ip("-n", h.netns, "link", "set", h.link, "up")
            _ip("-n", h.netns, "link", "set", "lo", "up")
        return self

    def link(self, up: bool) -> None:
        """Take the link between the hosts down, or bring it back up."""
        _ip("-n", self.a.netns, "link", "set", self.a.link, "up" if up else "down")

    def remove(self) -> None:
        for h in (self.a, self.b):
            subprocess.run(["ip", "netns", "pids", h.netns], capture_output=True)
            subprocess.run(["ip", "netns", "del", h.netns], capture_output=True)


def launch_yaml(folder: Path, hosts: TwoHosts, body: str, security: str | None = None) -> Path:
    """A launch file placing processes on hosts a and b (``body``: the rest of the file)."""
    folder.mkdir(parents=True, exist_ok=True)
    head = f"hosts:\n  a: {{address: {hosts.a.address}}}\n  b: {{address: {hosts.b.address}}}\nsim_host: a\n"
    if security is not None:
        head += f"security: {security}\n"
    path = folder / "launch.yaml"
    path.write_text(head + body)
    return path
