"""Build a device's source, and its button actions, from its launch-file entry."""

from __future__ import annotations

from collections.abc import Callable

from ardoise.bus import messages as m
from ardoise.devices.live import HidLive, NatNetLive, SpacenavLive
from ardoise.devices.players import RecordingPlayer, TrackPlayer
from ardoise.devices.shaping import ButtonMap, Shaping
from ardoise.devices.track import Track
from ardoise.errors import SpecError
from ardoise.spec.launch import DeviceEntry


def shaping_of(entry: DeviceEntry) -> Shaping:
    s = entry.shaping
    return Shaping(dead_zone=s.dead_zone, sensitivity=s.sensitivity, axes=tuple(s.axes), full_scale=s.full_scale)


def source_for(entry: DeviceEntry):
    """The player or live source a device entry describes."""
    kind = entry.kind
    if kind == "track":
        return TrackPlayer(Track.load(entry.file))
    if kind == "recording":
        return RecordingPlayer(entry.file, entry.source)
    if kind in ("c3d", "bvh"):
        from ardoise.devices.mocap_players import mocap_player  # mocap devices only: numpy and the C3D/BVH readers would add ~100 ms to every device start

        return mocap_player(entry)
    if kind == "spacenav":
        return SpacenavLive(entry.socket, shaping_of(entry))
    if kind == "hid":
        return HidLive(entry.file, shaping_of(entry))
    if kind == "natnet":
        return NatNetLive(entry.port, entry.server)
    raise SpecError(f"device {entry.name}: unknown kind {kind!r}")


def button_actions(entry: DeviceEntry) -> Callable[[int], m.ControlRequest | None] | None:
    """Button index -> the control request its press sends (launch file ``buttons``)."""
    if not entry.buttons:
        return None
    buttons = ButtonMap(entry.buttons)

    def on_press(button: int) -> m.ControlRequest | None:
        action = buttons.action(button, True)
        if action is None:
            return None
        kw: dict = {}
        if action.kind in ("pause", "work"):
            kw = {"agent": action.agent, "paused": action.kind == "pause"}
        elif action.kind == "rate":
            kw = {"agent": action.agent, "rate": int(action.value)}
        elif action.kind == "delta_pos":
            kw = {"delta_pos": float(action.value)}
        elif action.kind == "delta_or":
            kw = {"delta_or": float(action.value)}
        elif action.kind in ("guide_on", "guide_off"):
            kw = {"guide": action.agent, "guide_on": action.kind == "guide_on"}
        return m.ControlRequest(tick=0, sender=entry.name, **kw)

    return on_press
