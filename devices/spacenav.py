"""Client of spacenavd's UNIX-socket protocol (what libspnav >= 1.0 speaks).

Wire format, from spacenavd ``src/proto.h`` / ``src/proto_unix.c`` and libspnav
``src/spnav.c`` / ``src/proto.h`` (FreeSpacenav on GitHub):

* Daemon -> client events: 32 bytes, 8 little-endian int32 ``[type, d1..d7]``.
  type 0 motion ``x y z rx ry rz period_ms`` (device counts, about +-350 at full
  deflection, already scaled by the client sensitivity); 1 press / 2 release
  ``button``; 3 device ``op id devtype usb_vendor usb_product`` with op 0 added,
  1 removed. Types 4 (config), 5 (raw axis), 6 (raw button) exist but are sent
  only when asked for with REQ_SET_EVMASK; this client returns them, and any
  other type, as :class:`UnknownEvent` and counts them.
* Handshake: the client sends the int32 ``0x7faa5500 | 1``. A v1 daemon answers
  with that same 4-byte int32 (capped at its own maximum version); a v0 daemon
  answers nothing and takes the 4 bytes as a float sensitivity (a NaN), so after
  ``handshake_timeout_s`` (libspnav: 300 ms) we fall back to v0 and send the
  float 1.0, as libspnav does. A v0 daemon sends motion and button events from
  the moment it accepts, so events may precede the reply; they are kept.
* v1 requests and responses: 32 bytes ``[0x7faa0000 | code, q0..q6]``; the
  response echoes the type and puts the status in word 6 (negative = failure).
  Strings travel in 24-byte chunks in words 0-5, word 6 = remaining length,
  with bit 16 set on continuation packets. REQ_SET_NAME gets no response.
* Requests used: SET_NAME 0x1000 (sent on connect, as libspnav clients do with
  ``spnav_client_name``), DEV_NAME 0x2000, DEV_PATH 0x2001, DEV_NAXES 0x2002,
  DEV_NBUTTONS 0x2003, DEV_USBID 0x2004, DEV_TYPE 0x2005.

Unlike libspnav, which discards pending bytes before a request, responses are
told apart from events by their 0x7faa0000 tag, so no event is lost.
"""

from __future__ import annotations

import collections
import math
import os
import socket
import struct
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from types import TracebackType
from typing import NoReturn

from ardoise.devices.device_errors import (
    DeviceClosed,
    DeviceError,
    DeviceUnavailable,
    ProtocolError,
)
from ardoise.errors import InvalidParameter

DEFAULT_SOCKET = "/var/run/spnav.sock"
PACKET = 32  # [bytes] every event, request and response
REQ_TAG = 0x7FAA0000
HANDSHAKE = REQ_TAG | 0x5500
STR_CHUNK, STR_CONT = 24, 0x10000
REQ_SET_NAME, REQ_DEV_NAME, REQ_DEV_PATH = 0x1000, 0x2000, 0x2001
REQ_DEV_NAXES, REQ_DEV_NBUTTONS, REQ_DEV_USBID, REQ_DEV_TYPE = 0x2002, 0x2003, 0x2004, 0x2005
REQ_NAMES = {
    REQ_SET_NAME: "SET_NAME",
    REQ_DEV_NAME: "DEV_NAME",
    REQ_DEV_PATH: "DEV_PATH",
    REQ_DEV_NAXES: "DEV_NAXES",
    REQ_DEV_NBUTTONS: "DEV_NBUTTONS",
    REQ_DEV_USBID: "DEV_USBID",
    REQ_DEV_TYPE: "DEV_TYPE",
}


@dataclass(frozen=True)
class MotionEvent:
    """Six axes in daemon counts (+-350 is about full deflection) over ``period_ms``."""

    x: int
    y: int
    z: int
    rx: int
    ry: int
    rz: int
    period_ms: int
    received_ns: int  # [ns] clock_ns() when the last byte arrived

    @property
    def axes(self) -> tuple[int, int, int, int, int, int]:
        return (self.x, self.y, self.z, self.rx, self.ry, self.rz)


@dataclass(frozen=True)
class ButtonEvent:
    button: int
    pressed: bool
    received_ns: int  # [ns]


@dataclass(frozen=True)
class DeviceEvent:
    added: bool  # False: removed
    device_id: int
    device_type: int  # spacenavd DEV_* enum, e.g. 0x206 Space Navigator
    usb_vendor: int  # 0 for serial devices
    usb_product: int
    received_ns: int  # [ns]


@dataclass(frozen=True)
class UnknownEvent:
    type: int
    data: tuple[int, ...]  # d1..d7
    received_ns: int  # [ns]


Event = MotionEvent | ButtonEvent | DeviceEvent | UnknownEvent


@dataclass(frozen=True)
class DeviceInfo:
    name: str
    path: str
    n_axes: int
    n_buttons: int
    usb_id: tuple[int, int] | None  # (vendor, product); None for serial devices
    device_type: int


def resolve_socket_path(path: str | os.PathLike[str] | None = None) -> str:
    """The explicit path, else ``$SPNAV_SOCKET``, else ``/var/run/spnav.sock``."""
    if path is not None:
        return os.fspath(path)
    return os.environ.get("SPNAV_SOCKET") or DEFAULT_SOCKET


def _check_timeout(name: str, value: float | None) -> None:
    if value is not None and not (math.isfinite(value) and value >= 0):
        raise InvalidParameter(f"{name} must be a finite number of seconds >= 0 or None, got {value}")


class SpnavClient:
    """One connection to spacenavd; use as ``with SpnavClient() as c: c.read_event(0.1)``.

    ``timeout_s`` bounds each v1 request (libspnav uses 400 ms); ``clock_ns``
    stamps events (``received_ns``). Not thread-safe: one reader per client.
    """

    def __init__(
        self, path: str | os.PathLike[str] | None = None, timeout_s: float = 0.4, handshake_timeout_s: float = 0.3, client_name: str | None = "ardoise", clock_ns: Callable[[], int] = time.monotonic_ns
    ) -> None:
        _check_timeout("timeout_s", timeout_s)
        _check_timeout("handshake_timeout_s", handshake_timeout_s)
        self._from_env = path is None and bool(os.environ.get("SPNAV_SOCKET"))
        self._path = resolve_socket_path(path)
        self._timeout_s, self._handshake_timeout_s = timeout_s, handshake_timeout_s
        self._client_name, self._clock_ns = client_name, clock_ns
        self._sock: socket.socket | None = None
        self._closed_reason: str | None = None
        self._buf = bytearray()
        self._events: collections.deque[Event] = collections.deque()
        self._responses: collections.deque[tuple[int, ...]] = collections.deque()
        self._awaiting_handshake = False
        self._protocol: int | None = None
        self._unknown = self._stray = 0

    @property
    def path(self) -> str:
        return self._path

    @property
    def protocol(self) -> int | None:  # 0 or 1 once connected
        return self._protocol

    @property
    def unknown_events(self) -> int:  # events of a type this client does not decode
        return self._unknown

    @property
    def stray_responses(self) -> int:  # v1 responses no request was waiting for
        return self._stray

    def __enter__(self) -> SpnavClient:
        return self.connect()

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        self.close()

    def connect(self) -> SpnavClient:
        """Connect and negotiate the protocol; DeviceUnavailable if no daemon answers."""
        if self._sock is not None:
            return self
        sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        try:
            sock.connect(self._path)
        except OSError as exc:
            sock.close()
            raise DeviceUnavailable(self._connect_message(exc)) from exc
        self._sock, self._closed_reason = sock, None
        self._send(struct.pack("<i", HANDSHAKE | 1))
        self._awaiting_handshake = True
        deadline = time.monotonic() + self._handshake_timeout_s
        while self._awaiting_handshake and self._pump(deadline):
            pass
        if self._awaiting_handshake:  # a v0 daemon took our int as a float sensitivity
            self._awaiting_handshake, self._protocol = False, 0
            self._send(struct.pack("<f", 1.0))
        elif self._client_name:
            self.set_client_name(self._client_name)
        return self

    def _connect_message(self, exc: OSError) -> str:
        src = " (from SPNAV_SOCKET)" if self._from_env else ""
        if isinstance(exc, FileNotFoundError):
            return f"no spacenavd socket at {self._path}{src} (set SPNAV_SOCKET or start spacenavd)"
        if isinstance(exc, ConnectionRefusedError):
            return f"spacenavd socket at {self._path}{src} refused the connection: a stale socket left by a stopped daemon? (restart spacenavd or set SPNAV_SOCKET)"
        return f"cannot connect to spacenavd at {self._path}{src}: {exc.strerror or exc}"

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock, self._closed_reason = None, "the client was closed"

    def read_event(self, timeout_s: float | None = None) -> Event | None:
        """The next event, or None after ``timeout_s`` seconds (None: wait forever)."""
        _check_timeout("timeout_s", timeout_s)
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        while not self._events:
            if not self._pump(deadline):
                return None
        return self._events.popleft()

    def set_client_name(self, name: str) -> None:
        """REQ_SET_NAME in 24-byte chunks, as libspnav's ``spnav_client_name``; no response."""
        raw = name.encode()
        if not 0 < len(raw) <= 0xFFFF:
            raise InvalidParameter(f"client name must be 1..65535 bytes, got {len(raw)}")
        self._require_v1("SET_NAME")
        for start in range(0, len(raw), STR_CHUNK):
            remaining = (len(raw) - start) | (STR_CONT if start else 0)
            chunk = raw[start : start + STR_CHUNK].ljust(STR_CHUNK, b"\0")
            self._send(struct.pack("<i", REQ_TAG | REQ_SET_NAME) + chunk + struct.pack("<i", remaining))

    def request(self, code: int, data: Sequence[int] = ()) -> tuple[int, ...]:
        """Send request ``code`` (without the tag) and return the 7 response words."""
        self._require_v1(REQ_NAMES.get(code, hex(code)))
        if len(data) > 7:
            raise InvalidParameter(f"a request carries at most 7 words, got {len(data)}")
        while self._responses:  # left over from an earlier request that timed out
            self._responses.popleft()
            self._stray += 1
        words = [REQ_TAG | code, *data, *([0] * (7 - len(data)))]
        self._send(struct.pack("<8i", *words))
        return self._await_response(code, time.monotonic() + self._timeout_s)

    def device_info(self) -> DeviceInfo:
        """Name, path, axes, buttons, USB id and type of the daemon's device (v1 only)."""
        name = self._request_str(REQ_DEV_NAME)
        if name is None:
            raise DeviceUnavailable(f"spacenavd at {self._path} has no device (DEV_NAME answered a negative status)")
        usb = self.request(REQ_DEV_USBID)
        return DeviceInfo(
            name=name,
            path=self._request_str(REQ_DEV_PATH) or "",
            n_axes=self._int(REQ_DEV_NAXES, 6),
            n_buttons=self._int(REQ_DEV_NBUTTONS, 2),
            usb_id=(usb[0], usb[1]) if usb[6] >= 0 else None,
            device_type=self._int(REQ_DEV_TYPE, -1),
        )

    def _int(self, code: int, default: int) -> int:
        words = self.request(code)
        return words[0] if words[6] >= 0 else default

    def _request_str(self, code: int) -> str | None:
        words = self.request(code)
        if words[6] < 0:
            return None
        if words[6] & STR_CONT:
            raise ProtocolError(f"{REQ_NAMES[code]}: expected a first string packet, got a continuation")
        total = expect = words[6] & 0xFFFF
        out = bytearray()
        while True:
            out += struct.pack("<6i", *words[:6])[: min(expect, STR_CHUNK)]
            expect = total - len(out)
            if expect <= 0:
                return out.decode(errors="replace")
            words = self._await_response(code, time.monotonic() + self._timeout_s)
            if words[6] != expect | STR_CONT:
                raise ProtocolError(f"{REQ_NAMES[code]}: expected {expect} bytes still to come, got a packet announcing {words[6] & 0xFFFF}")

    def _await_response(self, code: int, deadline: float) -> tuple[int, ...]:
        while True:
            while self._responses:
                words = self._responses.popleft()
                if words[0] == REQ_TAG | code:
                    return words[1:]
                self._stray += 1
            if not self._pump(deadline):
                raise DeviceError(f"spacenavd at {self._path} sent no response to {REQ_NAMES.get(code, hex(code))} within {self._timeout_s} s")

    def _require_v1(self, what: str) -> None:
        if self._protocol != 1:
            raise DeviceError(f"{what} needs spacenavd protocol v1, but the daemon at {self._path} speaks v{self._protocol} (spacenavd < 1.0?)")

    def _require_open(self) -> socket.socket:
        if self._sock is None:
            raise DeviceClosed(f"connection to spacenavd at {self._path} is closed: {self._closed_reason or 'connect() was not called'}")
        return self._sock

    def _send(self, data: bytes) -> None:
        sock = self._require_open()
        try:
            sock.settimeout(self._timeout_s)
            sock.sendall(data)
        except OSError as exc:
            self._lost(f"sending failed: {exc}")

    def _pump(self, deadline: float | None) -> bool:
        """Receive once and split what arrived; False if nothing came before ``deadline``."""
        sock = self._require_open()
        sock.settimeout(None if deadline is None else max(0.0, deadline - time.monotonic()))
        try:
            chunk = sock.recv(4096)
        except (TimeoutError, BlockingIOError):
            return False
        except OSError as exc:
            self._lost(f"receiving failed: {exc}")
        if not chunk:
            if self._buf:
                self._lost(f"the connection closed mid-event: {len(self._buf)} of {PACKET} bytes arrived")
            self._lost("the daemon closed the connection")
        self._buf += chunk
        self._split(self._clock_ns())
        return True

    def _lost(self, why: str) -> NoReturn:
        self._buf.clear()
        self.close()
        self._closed_reason = why
        raise DeviceClosed(f"spacenavd at {self._path}: {why}")

    def _split(self, now_ns: int) -> None:
        buf = self._buf
        while len(buf) >= 4:
            (head,) = struct.unpack_from("<i", buf)
            if head & ~0xFF == HANDSHAKE:  # only ever at a packet boundary
                if not self._awaiting_handshake:
                    raise ProtocolError(f"spacenavd at {self._path} answered the v1 handshake after {self._handshake_timeout_s} s; raise handshake_timeout_s")
                self._protocol, self._awaiting_handshake = min(head & 0xFF, 1), False
                del buf[:4]
                continue
            if len(buf) < PACKET:
                return
            words = struct.unpack_from("<8i", buf)
            del buf[:PACKET]
            if self._protocol == 1 and words[0] & ~0xFFFF == REQ_TAG:
                self._responses.append(words)
            else:
                self._events.append(self._decode(words, now_ns))

    def _decode(self, w: tuple[int, ...], now_ns: int) -> Event:
        if w[0] == 0:
            return MotionEvent(*w[1:8], received_ns=now_ns)
        if w[0] in (1, 2):
            return ButtonEvent(button=w[1], pressed=w[0] == 1, received_ns=now_ns)
        if w[0] == 3 and w[1] in (0, 1):
            return DeviceEvent(added=w[1] == 0, device_id=w[2], device_type=w[3], usb_vendor=w[4], usb_product=w[5], received_ns=now_ns)
        self._unknown += 1
        return UnknownEvent(type=w[0], data=tuple(w[1:]), received_ns=now_ns)
