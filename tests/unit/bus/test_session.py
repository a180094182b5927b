"""Zenoh session configuration: explicit endpoints, multicast off, flags round trip."""

from __future__ import annotations

import argparse
import json

import pytest

from ardoise.bus.session import BusConfig, add_bus_flags, bus_from_args, zenoh_config
from ardoise.errors import SpecError


def test_default_is_a_loopback_peer_with_multicast_off() -> None:
    """By default a process is a peer on an ephemeral loopback port, multicast scouting off."""
    conf = zenoh_config(BusConfig())
    assert json.loads(conf.get_json("mode")) == "peer"
    assert json.loads(conf.get_json("scouting/multicast/enabled")) is False
    assert json.loads(conf.get_json("listen/endpoints")) == ["tcp/127.0.0.1:0"]


def test_flags_round_trip_through_to_args() -> None:
    """BusConfig.to_args gives flags that parse back to the same configuration."""
    bus = BusConfig(mode="client", listen=[], connect=["tcp/10.0.0.1:7447", "tcp/10.0.0.2:7447"], multicast=True, config_file="z.json5")
    p = argparse.ArgumentParser()
    add_bus_flags(p)
    assert bus_from_args(p.parse_args(bus.to_args())) == bus


def test_config_file_is_applied_under_the_flags(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """A zenoh JSON5 file is read first; the explicit fields override it."""
    f = tmp_path / "z.json5"
    f.write_text('{ mode: "client", scouting: { multicast: { enabled: true } }, transport: { unicast: { max_links: 2 } } }')
    conf = zenoh_config(BusConfig(config_file=str(f)))
    assert json.loads(conf.get_json("transport/unicast/max_links")) == 2
    assert json.loads(conf.get_json("scouting/multicast/enabled")) is False
    assert json.loads(conf.get_json("mode")) == "peer"


def test_broken_config_file_is_a_clear_error(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """A config file zenoh cannot read is refused with its path."""
    f = tmp_path / "bad.json5"
    f.write_text("{ nope")
    with pytest.raises(SpecError, match="bad.json5: not a valid zenoh configuration"):
        zenoh_config(BusConfig(config_file=str(f)))
