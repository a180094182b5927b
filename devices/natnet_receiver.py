"""Receive OptiTrack NatNet frames over UDP (the wire format is in ``natnet.py``)."""

from __future__ import annotations

import logging
import socket
import time
from collections import deque
from types import TracebackType

from ardoise.devices.natnet import (
    MESSAGE_IDS,
    NAT_FRAMEOFDATA,
    NAT_SERVERINFO,
    Frame,
    NatNetError,
    ServerInfo,
    _check_version,
    pack_connect,
    pack_message,
    unpack_frame,
    unpack_message,
    unpack_server_info,
)

log = logging.getLogger(__name__)


class NatNetReceiver:
    """Receive NAT_FRAMEOFDATA on ``local_ip:local_port`` (or a multicast group on that port).

    With ``server`` (Motive's command address) it sends NAT_CONNECT from the same socket,
    where Motive in unicast mode then streams, and decodes with the NatNet version of the
    NAT_SERVERINFO reply. Nothing is fatal: undecodable packets count in ``rejected``
    (``last_error`` keeps why), unknown message ids in ``unknown``, frames whose number went
    down in ``out_of_order``. A Motive playback loop restarts the numbering: call
    :meth:`reset_sequence`.
    """

    def __init__(
        self, local_port: int, server: tuple[str, int] | None = None, multicast_group: str | None = None, version: tuple[int, int] = (4, 1), local_ip: str = "127.0.0.1", connect_timeout_s: float = 2.0
    ) -> None:
        self._version = _check_version(version)
        self._port, self._server, self._group, self._ip = local_port, server, multicast_group, local_ip
        self._connect_timeout_s = connect_timeout_s
        self._sock: socket.socket | None = None
        self._last: int | None = None
        self._received = self._rejected = self._out_of_order = self._unknown = 0
        self.server_info: ServerInfo | None = None
        self._backlog: deque[bytes] = deque()
        self.last_error: NatNetError | None = None

    received = property(lambda self: self._received, doc="Frames accepted.")
    rejected = property(lambda self: self._rejected, doc="Packets that failed to decode.")
    out_of_order = property(lambda self: self._out_of_order, doc="Frames dropped: number went down.")
    unknown = property(lambda self: self._unknown, doc="Packets with an unknown message id.")
    version = property(lambda self: self._version, doc="NatNet (major, minor) used to decode.")

    @property
    def local_address(self) -> tuple[str, int]:
        return self._open_socket().getsockname()

    def __enter__(self) -> NatNetReceiver:
        sock = self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)  # Motive bursts at 100s of Hz
            if self._group:
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                sock.bind((self._group, self._port))
                sock.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, socket.inet_aton(self._group) + socket.inet_aton(self._ip))
            else:
                sock.bind((self._ip, self._port))
            if self._server is not None:
                self._connect(sock, self._server)
        except OSError as e:
            self.close()
            raise NatNetError(f"cannot open NatNet socket on {self._group or self._ip}:{self._port}: {e}") from e
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None, tb: TracebackType | None) -> None:
        self.close()

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None

    def reset_sequence(self) -> None:
        """Forget the last frame number (after a playback loop or a Motive restart)."""
        self._last = None

    def _open_socket(self) -> socket.socket:
        if self._sock is None:
            raise NatNetError("NatNetReceiver is not open: use it in a `with` block")
        return self._sock

    def _connect(self, sock: socket.socket, server: tuple[str, int]) -> None:
        deadline, resend_at = time.monotonic() + self._connect_timeout_s, 0.0
        while (now := time.monotonic()) < deadline:
            if now >= resend_at:  # UDP may lose the request: repeat it
                sock.sendto(pack_connect(), server)
                resend_at = now + 0.25
            sock.settimeout(max(min(deadline, resend_at) - now, 1e-3))
            try:
                message_id, payload = unpack_message(sock.recv(65536))
            except (TimeoutError, ConnectionRefusedError):
                continue
            except NatNetError as e:  # a stray datagram (stale stream, multicast): not the reply
                self._rejected, self.last_error = self._rejected + 1, e
                continue
            if message_id == NAT_FRAMEOFDATA:  # streaming already: keep it for recv_frame
                self._backlog.append(pack_message(message_id, payload))
                continue
            if message_id == NAT_SERVERINFO:
                self.server_info = unpack_server_info(payload)
                self._version = _check_version(self.server_info.version)
                return
        raise NatNetError(f"no NAT_SERVERINFO from {server[0]}:{server[1]} within {self._connect_timeout_s} s of sending NAT_CONNECT")

    def recv_frame(self, timeout_s: float) -> Frame | None:
        """The next accepted frame, or None once ``timeout_s`` has passed without one."""
        sock = self._open_socket()
        while self._backlog:  # frames that came during the handshake, decoded with the server's version
            frame = self._accept(self._backlog.popleft())
            if frame is not None:
                return frame
        deadline = time.monotonic() + timeout_s
        while True:
            sock.settimeout(max(deadline - time.monotonic(), 0.0))
            try:
                frame = self._accept(sock.recv(65536))
            except (TimeoutError, BlockingIOError, ConnectionRefusedError):
                return None
            if frame is not None or time.monotonic() >= deadline:
                return frame

    def _accept(self, data: bytes) -> Frame | None:
        try:
            message_id, payload = unpack_message(data)
            if message_id not in MESSAGE_IDS:
                self._unknown += 1
                return None
            if message_id != NAT_FRAMEOFDATA:
                return None
            frame = unpack_frame(payload, self._version)
        except NatNetError as e:
            self._rejected, self.last_error = self._rejected + 1, e
            log.debug("rejected a NatNet packet: %s", e)
            return None
        if self._last is not None and frame.frame_number < self._last:
            self._out_of_order += 1
            return None
        self._last, self._received = frame.frame_number, self._received + 1
        return frame
