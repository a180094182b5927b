"""spacenavd client against a fake daemon on a UNIX socket in tmp_path.

FakeSpacenavd (thread, AF_UNIX) ──32-byte events──▶ SpnavClient.read_event
              ◀──handshake, v1 requests──────────┘
"""

from __future__ import annotations

import itertools
import socket
import struct
from collections.abc import Iterator
from pathlib import Path

import pytest

from ardoise.devices.device_errors import DeviceClosed, DeviceError, DeviceUnavailable
from ardoise.devices.spacenav import (
    ButtonEvent,
    DeviceEvent,
    DeviceInfo,
    MotionEvent,
    SpnavClient,
    UnknownEvent,
    resolve_socket_path,
)
from ardoise.errors import InvalidParameter
from tests.fakes.spacenavd import FakeSpacenavd

WAIT = 2.0  # [s] deadline for events that are on their way
V0_HANDSHAKE = 0.05  # [s] how long a test waits for a v0 daemon's non-answer


def ticking_clock() -> Iterator[int]:
    return itertools.count(1_000, 1_000)


@pytest.fixture()
def sock_path(tmp_path: Path) -> Path:
    return tmp_path / "s.sock"


def client(path: Path, **kwargs: object) -> SpnavClient:
    counter = ticking_clock()
    return SpnavClient(path, handshake_timeout_s=V0_HANDSHAKE, clock_ns=lambda: next(counter), **kwargs)  # type: ignore[arg-type]


def test_v0_daemon_gets_no_handshake_answer_and_sensitivity_is_restored(sock_path: Path) -> None:
    """A v0 daemon does not answer; the client falls back to v0 and sends the float 1.0."""
    with FakeSpacenavd(sock_path, version=0) as daemon, client(sock_path) as c:
        assert c.protocol == 0
        daemon.wait_until(lambda: daemon.sensitivities == [1.0])
        assert daemon.requests == []


def test_v1_handshake_sets_protocol_and_sends_client_name(sock_path: Path) -> None:
    """A v1 daemon echoes 0x7faa5501; the client then names itself with REQ_SET_NAME."""
    with FakeSpacenavd(sock_path, version=1) as daemon, client(sock_path, client_name="ardoise-operator-console-1") as c:
        assert c.protocol == 1
        daemon.wait_until(lambda: daemon.client_names == ["ardoise-operator-console-1"])
        assert daemon.sensitivities == []
        assert daemon.requests == [0x1000, 0x1000]  # a 24-byte chunk and a continuation


def test_v1_device_info_is_queried_with_chunked_strings(sock_path: Path) -> None:
    """device_info() decodes DEV_NAME/DEV_PATH strings and the integer device queries."""
    with FakeSpacenavd(sock_path, version=1) as daemon, client(sock_path) as c:
        info = c.device_info()
    assert info == DeviceInfo(name="3Dconnexion SpaceNavigator", path="/dev/input/event5", n_axes=6, n_buttons=2, usb_id=(0x046D, 0xC626), device_type=0x206)
    assert 0x2000 in daemon.requests and 0x2005 in daemon.requests


def test_device_info_without_a_device_is_unavailable(sock_path: Path) -> None:
    """A daemon with nothing plugged in answers DEV_NAME with status -1."""
    with FakeSpacenavd(sock_path, version=1, device=None), client(sock_path) as c:
        with pytest.raises(DeviceUnavailable) as info:
            c.device_info()
    assert "has no device (DEV_NAME answered a negative status)" in str(info.value)


def test_device_info_on_v0_names_the_protocol(sock_path: Path) -> None:
    """Requests need protocol v1; on a v0 daemon the error says so."""
    with FakeSpacenavd(sock_path, version=0), client(sock_path) as c:
        with pytest.raises(DeviceError) as info:
            c.device_info()
    assert "DEV_NAME needs spacenavd protocol v1" in str(info.value)
    assert "speaks v0" in str(info.value)


@pytest.mark.parametrize("version", [0, 1])
def test_motion_event_values_and_signs(sock_path: Path, version: int) -> None:
    """A motion event keeps each axis, its sign and the period; received_ns comes from the clock."""
    with FakeSpacenavd(sock_path, version=version) as daemon, client(sock_path) as c:
        daemon.send_motion(120, -45, 350, -3, 0, 7, period=16)
        event = c.read_event(WAIT)
    assert isinstance(event, MotionEvent)
    assert event.axes == (120, -45, 350, -3, 0, 7)
    assert event.period_ms == 16
    assert event.received_ns > 0


def test_button_press_and_release(sock_path: Path) -> None:
    """Types 1 and 2 become presses and releases of the same button."""
    with FakeSpacenavd(sock_path, version=0) as daemon, client(sock_path) as c:
        daemon.send_button(3, pressed=True)
        daemon.send_button(3, pressed=False)
        events = [c.read_event(WAIT), c.read_event(WAIT)]
    assert [(e.button, e.pressed) for e in events if isinstance(e, ButtonEvent)] == [(3, True), (3, False)]


def test_device_events_reach_v1_clients(sock_path: Path) -> None:
    """Type 3 decodes op, id, device type and USB id; v1 clients get it by default."""
    with FakeSpacenavd(sock_path, version=1) as daemon, client(sock_path) as c:
        daemon.send_device(added=False, device_id=2)
        event = c.read_event(WAIT)
    assert isinstance(event, DeviceEvent)
    assert (event.added, event.device_id, event.device_type) == (False, 2, 0x206)
    assert (event.usb_vendor, event.usb_product) == (0x046D, 0xC626)


def test_event_split_over_several_receives(sock_path: Path) -> None:
    """An event that arrives in pieces is assembled; a timeout mid-event keeps the bytes."""
    packet = struct.pack("<8i", 0, -350, 1, 2, 3, 4, 5, 8)
    with FakeSpacenavd(sock_path, version=0) as daemon, client(sock_path) as c:
        daemon.send_raw(packet[:5])
        assert c.read_event(0.02) is None
        daemon.send_raw(packet[5:29])
        assert c.read_event(0.02) is None
        daemon.send_raw(packet[29:] + packet + packet[:3])
        first, second = c.read_event(WAIT), c.read_event(WAIT)
        assert c.read_event(0.0) is None
    assert isinstance(first, MotionEvent) and first.axes == (-350, 1, 2, 3, 4, 5)
    assert second == MotionEvent(-350, 1, 2, 3, 4, 5, 8, received_ns=first.received_ns)


def test_events_before_the_handshake_answer_are_kept(sock_path: Path) -> None:
    """spacenavd may send an event before answering the handshake; it is neither lost nor misread."""
    early = struct.pack("<8i", 1, 0, 0, 0, 0, 0, 0, 0)
    with FakeSpacenavd(sock_path, version=1, preamble=early), client(sock_path) as c:
        assert c.protocol == 1
        event = c.read_event(WAIT)
    assert isinstance(event, ButtonEvent) and (event.button, event.pressed) == (0, True)


def test_event_arriving_during_a_request_is_queued(sock_path: Path) -> None:
    """Events interleaved with v1 responses come out of read_event afterwards."""
    with FakeSpacenavd(sock_path, version=1) as daemon, client(sock_path) as c:
        daemon.send_button(1, pressed=True)
        info = c.device_info()
        event = c.read_event(WAIT)
    assert info.n_buttons == 2
    assert isinstance(event, ButtonEvent) and event.button == 1


def test_close_mid_event_reports_the_byte_count(sock_path: Path) -> None:
    """A daemon that closes after 13 bytes raises DeviceClosed saying 13 of 32."""
    with FakeSpacenavd(sock_path, version=0) as daemon, client(sock_path) as c:
        daemon.close_mid_event()
        with pytest.raises(DeviceClosed) as info:
            c.read_event(WAIT)
        with pytest.raises(DeviceClosed) as again:
            c.read_event(WAIT)
    assert "closed mid-event: 13 of 32 bytes arrived" in str(info.value)
    assert "is closed: the connection closed mid-event" in str(again.value)


def test_clean_close_between_events(sock_path: Path) -> None:
    """A daemon that goes away between events raises DeviceClosed without a byte count."""
    with FakeSpacenavd(sock_path, version=0) as daemon, client(sock_path) as c:
        daemon.wait_for_clients(1)
        daemon.stop()
        with pytest.raises(DeviceClosed) as info:
            c.read_event(WAIT)
    assert str(info.value).endswith("the daemon closed the connection")


def test_missing_socket_is_unavailable(sock_path: Path) -> None:
    """No socket file: DeviceUnavailable names the path and what to do."""
    with pytest.raises(DeviceUnavailable) as info:
        SpnavClient(sock_path).connect()
    assert str(info.value) == f"no spacenavd socket at {sock_path} (set SPNAV_SOCKET or start spacenavd)"


def test_stale_socket_refuses(sock_path: Path) -> None:
    """A socket file nobody listens on (daemon died) is reported as refused."""
    stale = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    stale.bind(str(sock_path))
    stale.close()
    with pytest.raises(DeviceUnavailable) as info:
        SpnavClient(sock_path).connect()
    assert f"spacenavd socket at {sock_path} refused the connection" in str(info.value)


def test_unknown_event_type_is_counted(sock_path: Path) -> None:
    """Type 9 comes back as UnknownEvent, is counted, and the stream stays aligned."""
    with FakeSpacenavd(sock_path, version=0) as daemon, client(sock_path) as c:
        daemon.send_raw(struct.pack("<8i", 9, 1, 2, 3, 4, 5, 6, 7))
        daemon.send_button(4, pressed=True)
        unknown, button = c.read_event(WAIT), c.read_event(WAIT)
        assert c.unknown_events == 1
    assert isinstance(unknown, UnknownEvent) and (unknown.type, unknown.data) == (9, (1, 2, 3, 4, 5, 6, 7))
    assert isinstance(button, ButtonEvent) and button.button == 4


def test_spnav_socket_env_is_honoured(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Without an explicit path the client uses $SPNAV_SOCKET."""
    path = tmp_path / "env.sock"
    monkeypatch.setenv("SPNAV_SOCKET", str(path))
    assert resolve_socket_path() == str(path)
    with FakeSpacenavd(path, version=1) as daemon, SpnavClient(handshake_timeout_s=WAIT) as c:
        assert c.path == str(path) and c.protocol == 1
        daemon.send_button(0, pressed=True)
        assert isinstance(c.read_event(WAIT), ButtonEvent)


def test_missing_env_socket_says_where_the_path_came_from(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The error for a missing $SPNAV_SOCKET path says it came from the environment."""
    monkeypatch.setenv("SPNAV_SOCKET", str(tmp_path / "none.sock"))
    with pytest.raises(DeviceUnavailable) as info:
        SpnavClient().connect()
    assert f"no spacenavd socket at {tmp_path / 'none.sock'} (from SPNAV_SOCKET)" in str(info.value)


def test_default_path_without_env(monkeypatch: pytest.MonkeyPatch) -> None:
    """No argument and no $SPNAV_SOCKET: /var/run/spnav.sock, as libspnav."""
    monkeypatch.delenv("SPNAV_SOCKET", raising=False)
    assert SpnavClient().path == "/var/run/spnav.sock"


def test_negative_timeout_is_rejected(sock_path: Path) -> None:
    """A negative read timeout is a programming error and says what was expected."""
    with FakeSpacenavd(sock_path, version=0), client(sock_path) as c:
        with pytest.raises(InvalidParameter) as info:
            c.read_event(-1.0)
    assert "timeout_s must be a finite number of seconds >= 0 or None, got -1.0" in str(info.value)
