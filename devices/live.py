"""Live sources: spacenavd, a HID SpaceMouse, OptiTrack NatNet (see ``bridge.py``).

Each turns what its protocol module reads into bus samples. ``tick`` is left 0:
the bridge stamps the last tick it has seen. ``received_ns`` is the moment the
protocol layer got the bytes (CLOCK_MONOTONIC), from which the master measures
the latency to the tick boundary that latches the sample.
"""

from __future__ import annotations

import threading
import time

from ardoise.bus import messages as m
from ardoise.devices.hid import HidSpaceMouse, RecordedHid, open_hid
from ardoise.devices.natnet_receiver import NatNetReceiver
from ardoise.devices.shaping import Shaping
from ardoise.devices.spacenav import ButtonEvent, MotionEvent, SpnavClient


class SpacenavLive:
    """spacenavd's UNIX socket (``spacenav.py``): motion and button events."""

    def __init__(self, socket: str, shaping: Shaping) -> None:
        self.socket = socket or None
        self.shaping = shaping
        self._client = None
        self._axes: tuple[float, ...] = (0.0,) * 6
        self._buttons = 0

    def open(self) -> None:
        client = SpnavClient(path=self.socket, client_name="ardoise")
        client.connect()
        self._client = client

    def read(self, device: str, seq: int, timeout_s: float) -> list[m.DeviceSample]:
        ev = self._client.read_event(timeout_s)
        if isinstance(ev, MotionEvent):
            self._axes = self.shaping.shape_counts(ev.axes)
        elif isinstance(ev, ButtonEvent):
            bit = 1 << ev.button
            self._buttons = (self._buttons | bit) if ev.pressed else (self._buttons & ~bit)
        else:
            return []  # device added/removed, or an event type we do not use
        a = self._axes
        return [
            m.DeviceSample(
                tick=0,
                device=device,
                seq=seq,
                device_time_ns=ev.received_ns,
                received_ns=ev.received_ns,
                translation=(a[0], a[1], a[2]),
                rotation=(a[3], a[4], a[5]),
                buttons=self._buttons,
            )
        ]

    def close(self) -> None:
        if self._client is not None:
            self._client.close()
            self._client = None


class HidLive:
    """A SpaceMouse read over HID (``hid.py``), or recorded HID reports replayed."""

    def __init__(self, recorded: str, shaping: Shaping, stop: threading.Event | None = None) -> None:
        self.recorded = recorded
        self.shaping = shaping
        self._mouse = None
        self._replay = None
        self._start_ns = 0
        self._stop = stop or threading.Event()

    def open(self) -> None:
        if self.recorded:
            self._replay = RecordedHid(self.recorded)
            self._mouse = HidSpaceMouse(self._replay, clock_ns=self._replay.clock_ns)
            self._start_ns = time.monotonic_ns()
        else:
            self._mouse = open_hid()

    def _pace(self) -> None:
        """Recorded reports keep their recorded timing (their leading timestamps)."""
        stamp = self._replay.next_time_s
        if stamp is not None:
            due = self._start_ns + round(stamp * 1e9)
            self._stop.wait(max(0.0, (due - time.monotonic_ns()) / 1e9))

    def read(self, device: str, seq: int, timeout_s: float) -> list[m.DeviceSample]:
        if self._replay is not None:
            self._pace()
        sample = self._mouse.read(int(timeout_s * 1000))
        if sample is None:
            if self.recorded:
                self._stop.wait(timeout_s)  # a recorded file is over: hold the last state
            return []
        a = self.shaping.shape(sample.axes)
        buttons = sum(1 << b for b in sample.buttons)
        now = time.monotonic_ns()
        return [
            m.DeviceSample(
                tick=0,
                device=device,
                seq=seq,
                device_time_ns=sample.received_ns,
                received_ns=now,
                translation=(a[0], a[1], a[2]),
                rotation=(a[3], a[4], a[5]),
                buttons=buttons,
            )
        ]

    def close(self) -> None:
        if self._mouse is not None:
            self._mouse.close()
            self._mouse = None


class NatNetLive:
    """OptiTrack Motive over NatNet (``natnet.py``): rigid bodies and labeled markers.

    Rigid body ``<id>`` becomes point ``rb<id>`` (with its orientation), labeled
    marker ``<id>`` point ``m<id>``; occluded markers and untracked bodies are
    listed in ``occluded``.
    """

    def __init__(self, port: int, server: str) -> None:
        self.port = port
        self.server = server
        self._rx = None

    def open(self) -> None:
        server = None
        if self.server:
            host, _, port = self.server.rpartition(":")
            server = (host, int(port))
        rx = NatNetReceiver(self.port, server=server)
        rx.__enter__()
        self._rx = rx

    def read(self, device: str, seq: int, timeout_s: float) -> list[m.MocapFrame]:
        frame = self._rx.recv_frame(timeout_s)
        if frame is None:
            return []
        now = time.monotonic_ns()
        points: dict[str, m.MocapPoint] = {}
        occluded: list[str] = []
        for rb in frame.rigid_bodies:
            name = f"rb{rb.id}"
            if rb.tracking_valid:
                points[name] = m.MocapPoint(position=rb.position_m, orientation=rb.orientation)
            else:
                occluded.append(name)
        for mk in frame.labeled_markers:
            name = f"m{mk.id}"
            if mk.occluded:
                occluded.append(name)
            else:
                points[name] = m.MocapPoint(position=mk.position_m)
        return [
            m.MocapFrame(
                tick=0,
                device=device,
                seq=seq,
                device_time_ns=round(frame.timestamp_s * 1e9),
                received_ns=now,
                frame=frame.frame_number,
                points=points,
                occluded=sorted(occluded),
            )
        ]

    def close(self) -> None:
        if self._rx is not None:
            self._rx.close()
            self._rx = None
