"""Build a device's source from its launch-file entry."""

from __future__ import annotations

from collections.abc import Callable

from ardoise.bus import messages as m
from ardoise.bus.launch import DeviceEntry
from ardoise.devices.players import RecordingPlayer, TrackPlayer
from ardoise.devices.track import Track
from ardoise.errors import SpecError


def source_for(entry: DeviceEntry):
    if entry.kind == "track":
        return TrackPlayer(Track.load(entry.file))
    if entry.kind == "recording":
        return RecordingPlayer(entry.file, entry.source)
    raise SpecError(f"device {entry.name}: kind {entry.kind!r} is not available in this build")


def button_actions(entry: DeviceEntry) -> Callable[[int], m.ControlRequest | None] | None:
    return None
