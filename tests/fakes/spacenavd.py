"""A fake spacenavd on a UNIX socket, for tests: same bytes as the real daemon.

Follows spacenavd's ``src/proto_unix.c`` (v1) and its 0.x behaviour (v0):

* On accept a client is v0 with event mask motion|button. Each 4-byte message
  is either the handshake ``0x7faa5500 | v`` (a v1 daemon echoes it, capped at
  version 1, and adds device events to the mask) or a float sensitivity.
  A ``version=0`` fake knows no handshake: it takes the int as a float (NaN).
* In v1, 32-byte requests ``[0x7faa0000 | code, q0..q6]`` are answered with the
  same type and the status in word 6; strings go out in 24-byte chunks
  (word 6: remaining length, bit 16 on continuations). SET_NAME gets no answer.

Events are broadcast to every connected client whose event mask allows them,
from the calling thread; one server thread accepts and reads requests. No
sleeps: ``wait_until`` waits on a condition with a deadline.
"""

from __future__ import annotations

import math
import os
import selectors
import socket
import struct
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType

TAG, CHANGE_PROTO, MAX_PROTO = 0x7FAA0000, 0x5500, 1
UEV_MOTION, UEV_PRESS, UEV_RELEASE, UEV_DEV = 0, 1, 2, 3
EVMASK_MOTION, EVMASK_BUTTON, EVMASK_DEV = 1, 2, 4
CHUNK, CONT = 24, 0x10000


@dataclass(frozen=True)
class FakeDevice:
    """What the daemon reports about its device (defaults: a Space Navigator)."""

    name: str = "3Dconnexion SpaceNavigator"
    path: str = "/dev/input/event5"
    n_axes: int = 6
    n_buttons: int = 2
    usb_id: tuple[int, int] = (0x046D, 0xC626)
    dev_type: int = 0x206  # DEV_SNAV


@dataclass
class _Client:
    sock: socket.socket
    proto: int = 0
    evmask: int = EVMASK_MOTION | EVMASK_BUTTON
    sens: float = 1.0
    buf: bytearray = field(default_factory=bytearray)
    name_buf: bytearray = field(default_factory=bytearray)
    name_expect: int = 0


class FakeSpacenavd:
    """``with FakeSpacenavd(tmp_path / "s", version=1) as daemon: daemon.send_motion(...)``."""

    def __init__(self, path: str | os.PathLike[str], version: int = 0, device: FakeDevice | None = FakeDevice(), preamble: bytes = b"") -> None:
        if version not in (0, 1):
            raise ValueError(f"version must be 0 or 1, got {version}")
        self.path, self.version, self.device, self.preamble = Path(path), version, device, preamble
        self.client_names: list[str] = []
        self.sensitivities: list[float] = []
        self.requests: list[int] = []
        self.accepted = 0
        self._clients: list[_Client] = []
        self._cond = threading.Condition()
        self._send_lock = threading.Lock()
        self._stopping = False
        self._listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self._wake_r, self._wake_w = socket.socketpair()
        self._thread = threading.Thread(target=self._serve, name="fake-spacenavd", daemon=True)

    def __enter__(self) -> FakeSpacenavd:
        self._listener.bind(os.fspath(self.path))
        self._listener.listen(8)
        self._thread.start()
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        self.stop()

    def stop(self) -> None:
        """Stop serving and close every connection (clients see EOF); idempotent."""
        if self._stopping:
            return
        self._stopping = True
        self._wake_w.send(b"x")
        if self._thread.is_alive():
            self._thread.join(timeout=5.0)
        with self._cond:
            for c in self._clients:
                c.sock.close()
            self._clients.clear()
        for s in (self._listener, self._wake_r, self._wake_w):
            s.close()
        self.path.unlink(missing_ok=True)

    # -- synchronisation -------------------------------------------------
    def wait_until(self, predicate: Callable[[], bool], timeout_s: float = 5.0) -> None:
        """Block until ``predicate()`` holds (checked on every state change)."""
        with self._cond:
            if not self._cond.wait_for(predicate, timeout=timeout_s):
                raise AssertionError(f"fake spacenavd: condition not met within {timeout_s} s")

    def wait_for_clients(self, n: int = 1, timeout_s: float = 5.0) -> None:
        self.wait_until(lambda: len(self._clients) >= n, timeout_s)

    # -- scripted events -------------------------------------------------
    def send_motion(self, x: int, y: int, z: int, rx: int, ry: int, rz: int, period: int = 16) -> None:
        self._broadcast(EVMASK_MOTION, struct.pack("<8i", UEV_MOTION, x, y, z, rx, ry, rz, period))

    def send_button(self, n: int, pressed: bool) -> None:
        kind = UEV_PRESS if pressed else UEV_RELEASE
        self._broadcast(EVMASK_BUTTON, struct.pack("<8i", kind, n, 0, 0, 0, 0, 0, 0))

    def send_device(self, added: bool = True, device_id: int = 0) -> None:
        d = self.device or FakeDevice()
        self._broadcast(EVMASK_DEV, struct.pack("<8i", UEV_DEV, 0 if added else 1, device_id, d.dev_type, *d.usb_id, 0, 0))

    def send_raw(self, data: bytes) -> None:
        """Write ``data`` as is to every client, ignoring event masks."""
        self._broadcast(0, data)

    def close_mid_event(self) -> None:
        """Send the first 13 bytes of a motion event, then close every connection."""
        self._broadcast(0, struct.pack("<8i", UEV_MOTION, 1, 2, 3, 4, 5, 6, 16)[:13])
        with self._cond:
            for c in self._clients:
                c.sock.shutdown(socket.SHUT_RDWR)  # the server thread sees EOF and drops it

    def _broadcast(self, mask: int, data: bytes) -> None:
        self.wait_for_clients(1)
        with self._cond:
            targets = [c for c in self._clients if not mask or c.evmask & mask]
        with self._send_lock:
            for c in targets:
                c.sock.sendall(data)

    # -- server thread ---------------------------------------------------
    def _serve(self) -> None:
        sel = selectors.DefaultSelector()
        sel.register(self._listener, selectors.EVENT_READ, None)
        sel.register(self._wake_r, selectors.EVENT_READ, None)
        while not self._stopping:
            for key, _ in sel.select():
                if key.fileobj is self._listener:
                    conn, _addr = self._listener.accept()
                    client = _Client(conn)
                    if self.preamble:
                        with self._send_lock:
                            conn.sendall(self.preamble)
                    sel.register(conn, selectors.EVENT_READ, client)
                    with self._cond:
                        self._clients.append(client)
                        self.accepted += 1
                        self._cond.notify_all()
                elif key.data is not None:
                    self._on_readable(key.data, sel)
        sel.close()

    def _on_readable(self, c: _Client, sel: selectors.BaseSelector) -> None:
        try:
            data = c.sock.recv(4096)
        except OSError:
            data = b""
        if not data:
            sel.unregister(c.sock)
            with self._cond:
                if c in self._clients:
                    self._clients.remove(c)
                self._cond.notify_all()
            c.sock.close()
            return
        c.buf += data
        while True:
            size = 4 if c.proto == 0 else 32
            if len(c.buf) < size:
                return
            msg, c.buf[:size] = bytes(c.buf[:size]), b""
            if c.proto == 0:
                self._on_v0_message(c, msg)
            else:
                self._on_request(c, list(struct.unpack("<8i", msg)))
            with self._cond:
                self._cond.notify_all()

    def _on_v0_message(self, c: _Client, msg: bytes) -> None:
        (word,) = struct.unpack("<i", msg)
        if self.version >= 1 and word & ~0xFF == TAG | CHANGE_PROTO:
            c.proto = word & 0xFF
            if c.proto > MAX_PROTO:
                c.proto, word = MAX_PROTO, TAG | CHANGE_PROTO | MAX_PROTO
            if c.proto > 0:  # before the reply: once it is out, tests may broadcast
                c.evmask = EVMASK_MOTION | EVMASK_BUTTON | EVMASK_DEV
            self._write(c, struct.pack("<i", word))
            return
        (sens,) = struct.unpack("<f", msg)
        if math.isfinite(sens):
            c.sens = sens
            with self._cond:
                self.sensitivities.append(sens)

    def _on_request(self, c: _Client, req: list[int]) -> None:
        code, d = req[0] & 0xFFFF, self.device
        with self._cond:
            self.requests.append(code)
        if code == 0x1000:  # SET_NAME, chunked, no response
            remaining, first = req[7] & 0xFFFF, not req[7] & CONT
            if first:
                c.name_buf, c.name_expect = bytearray(), remaining
            c.name_buf += struct.pack("<6i", *req[1:7])[: min(remaining, CHUNK)]
            if len(c.name_buf) >= c.name_expect:
                with self._cond:
                    self.client_names.append(c.name_buf.decode())
        elif code == 0x1003:  # SET_EVMASK
            c.evmask = req[1]
            self._respond(c, req, 0)
        elif code in (0x2000, 0x2001) and d is not None:  # DEV_NAME, DEV_PATH
            self._send_str(c, req[0], d.name if code == 0x2000 else d.path)
        elif code in (0x2002, 0x2003, 0x2005) and d is not None:
            req[1] = {0x2002: d.n_axes, 0x2003: d.n_buttons, 0x2005: d.dev_type}[code]
            self._respond(c, req, 0)
        elif code == 0x2004 and d is not None and all(d.usb_id):  # DEV_USBID
            req[1], req[2] = d.usb_id
            self._respond(c, req, 0)
        else:  # unknown request, or no device: status -1
            self._respond(c, req, -1)

    def _respond(self, c: _Client, req: list[int], status: int) -> None:
        req[7] = status
        self._write(c, struct.pack("<8i", *req))

    def _send_str(self, c: _Client, rtype: int, text: str) -> None:
        raw, area = text.encode(), bytearray(CHUNK)  # like proto_send_str: area is not cleared
        remaining, word6 = len(raw), len(raw)
        while remaining > 0:
            start = len(raw) - remaining
            piece = raw[start : start + CHUNK]
            area[: len(piece)] = piece
            self._write(c, struct.pack("<i", rtype) + bytes(area) + struct.pack("<i", word6))
            remaining -= CHUNK
            word6 = remaining | CONT

    def _write(self, c: _Client, data: bytes) -> None:
        with self._send_lock:
            c.sock.sendall(data)
