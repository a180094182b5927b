"""Zenoh session configuration: explicit endpoints, multicast scouting off.

Every ardoise process opens its session through :func:`open_session`. The
default is a peer listening on an ephemeral loopback port and connecting to the
endpoints it is given; gossip then meshes the peers directly. A zenoh JSON5
configuration file can be given instead of (or under) the flags.
"""

from __future__ import annotations

import argparse
import json
import socket
from typing import Literal

import msgspec
import zenoh

from ardoise.errors import SpecError

Mode = Literal["peer", "client", "router"]


class BusConfig(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """Where a process's zenoh session listens and what it connects to."""

    mode: Mode = "peer"
    listen: list[str] = msgspec.field(default_factory=lambda: ["tcp/127.0.0.1:0"])
    connect: list[str] = []
    multicast: bool = False  # multicast scouting; off: endpoints are explicit
    config_file: str | None = None  # a zenoh JSON5 file applied before the fields above

    def to_args(self) -> list[str]:
        """Command-line flags that reproduce this configuration in a child process."""
        args = ["--mode", self.mode]
        for e in self.listen:
            args += ["--listen", e]
        for e in self.connect:
            args += ["--connect", e]
        if self.multicast:
            args.append("--multicast")
        if self.config_file:
            args += ["--bus-config", self.config_file]
        return args


def zenoh_config(bus: BusConfig) -> zenoh.Config:
    if bus.config_file:
        try:
            conf = zenoh.Config.from_file(bus.config_file)
        except Exception as exc:  # zenoh raises its own ZError
            raise SpecError(f"{bus.config_file}: not a valid zenoh configuration: {exc}") from None
    else:
        conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps(bus.mode))
    conf.insert_json5("scouting/multicast/enabled", json.dumps(bus.multicast))
    conf.insert_json5("listen/endpoints", json.dumps(bus.listen))
    conf.insert_json5("connect/endpoints", json.dumps(bus.connect))
    if bus.mode == "peer":
        conf.insert_json5("scouting/gossip/enabled", "true")
    return conf


def open_session(bus: BusConfig) -> zenoh.Session:
    return zenoh.open(zenoh_config(bus))


def free_port(host: str = "127.0.0.1") -> int:
    """A TCP port free on ``host`` now (for the master's listening endpoint)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        port: int = s.getsockname()[1]  # getsockname() is typed Any: (host, port) for AF_INET
        return port


def add_bus_flags(parser: argparse.ArgumentParser) -> None:
    """The bus flags every ardoise process shares."""
    g = parser.add_argument_group("bus")
    g.add_argument("--mode", choices=["peer", "client", "router"], default="peer")
    g.add_argument("--listen", action="append", default=None, metavar="ENDPOINT", help="e.g. tcp/127.0.0.1:7447")
    g.add_argument("--connect", action="append", default=None, metavar="ENDPOINT")
    g.add_argument("--multicast", action="store_true", help="enable multicast scouting (off by default)")
    g.add_argument("--bus-config", default=None, metavar="FILE", help="a zenoh JSON5 configuration file")


def bus_from_args(args: argparse.Namespace) -> BusConfig:
    listen = args.listen if args.listen is not None else (["tcp/127.0.0.1:0"] if args.mode != "client" else [])
    return BusConfig(
        mode=args.mode,
        listen=listen,
        connect=args.connect or [],
        multicast=args.multicast,
        config_file=args.bus_config,
    )
