"""A fake OptiTrack Motive on 127.0.0.1 that speaks the NatNet wire format.

```
NatNetReceiver --NAT_CONNECT-------> FakeMotive command socket (command_port)
NatNetReceiver <--NAT_SERVERINFO---- command socket
NatNetReceiver <--NAT_FRAMEOFDATA--- data socket (data_port): send_frame / send_truncated / ...
```

Like Motive in unicast mode, frames go to the address that sent NAT_CONNECT, unless a
call names another with ``to``. One thread answers commands; it is stopped by an event
and a wake-up datagram, never by a sleep or a polling timeout.
"""

from __future__ import annotations

import socket
import threading
from types import TracebackType

from ardoise.devices.natnet import (
    NAT_CONNECT,
    NAT_FRAMEOFDATA,
    NAT_KEEPALIVE,
    NAT_SERVERINFO,
    NAT_UNRECOGNIZED_REQUEST,
    Frame,
    NatNetError,
    ServerInfo,
    Version4,
    pack_frame,
    pack_message,
    pack_server_info,
    unpack_connect,
    unpack_message,
)

Address = tuple[str, int]
LOOPBACK = "127.0.0.1"


class FakeMotive:
    """Answer NAT_CONNECT with NAT_SERVERINFO and send frames packed for ``version``."""

    def __init__(self, data_port: int = 0, command_port: int = 0, version: tuple[int, int] = (4, 1), app_name: str = "Motive", app_version: Version4 = (3, 1, 0, 0)) -> None:
        self.version = version
        self._command = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._data = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._command.bind((LOOPBACK, command_port))
        self._data.bind((LOOPBACK, data_port))
        self.info = ServerInfo(app_name, app_version, (version[0], version[1], 0, 0), high_res_clock_hz=10_000_000, data_port=self.data_port)
        self.connected = threading.Event()
        self.client: Address | None = None
        self.requested_versions: list[Version4 | None] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, name="fake-motive", daemon=True)

    @property
    def command_port(self) -> int:
        return self._command.getsockname()[1]

    @property
    def data_port(self) -> int:
        return self._data.getsockname()[1]

    @property
    def command_address(self) -> Address:
        return LOOPBACK, self.command_port

    def __enter__(self) -> FakeMotive:
        self._thread.start()
        return self

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None, tb: TracebackType | None) -> None:
        self.close()

    def close(self) -> None:
        if self._thread.is_alive():
            self._stop.set()
            self._data.sendto(b"", self._command.getsockname())  # wakes the blocked recvfrom
            self._thread.join(timeout=5.0)
        self._command.close()
        self._data.close()

    def _serve(self) -> None:
        while True:
            data, sender = self._command.recvfrom(65536)
            if self._stop.is_set():
                return
            try:
                message_id, payload = unpack_message(data)
            except NatNetError:
                continue
            if message_id == NAT_CONNECT:
                self.requested_versions.append(unpack_connect(payload)[1])
                self.client = sender  # set before replying: the reply may trigger send_frame
                self.connected.set()
                self._command.sendto(pack_message(NAT_SERVERINFO, pack_server_info(self.info)), sender)
            elif message_id != NAT_KEEPALIVE:
                self._command.sendto(pack_message(NAT_UNRECOGNIZED_REQUEST, b""), sender)

    def wait_connected(self, timeout_s: float = 2.0) -> Address:
        """The receiver's address once a NAT_CONNECT has arrived; fails after ``timeout_s``."""
        if not self.connected.wait(timeout_s) or self.client is None:
            raise AssertionError(f"no NAT_CONNECT on {self.command_address} within {timeout_s} s")
        return self.client

    def frame_packet(self, frame: Frame) -> bytes:
        """The whole NAT_FRAMEOFDATA datagram (header and payload) for ``frame``."""
        return pack_message(NAT_FRAMEOFDATA, pack_frame(frame, self.version))

    def send_frame(self, frame: Frame, to: Address | None = None) -> None:
        """Send ``frame``; an out-of-order frame is just one with a lower frame number."""
        self.send_raw(self.frame_packet(frame), to)

    def send_truncated(self, frame: Frame, cut: int, fix_header: bool = False, to: Address | None = None) -> bytes:
        """Send ``frame``'s datagram less its last ``cut`` bytes; returns what was sent.

        Without ``fix_header`` the header still announces the full payload (a datagram cut
        in transit); with it the byte count matches, so the error surfaces inside the frame.
        """
        packet = self.frame_packet(frame)[:-cut]
        if fix_header:
            packet = pack_message(NAT_FRAMEOFDATA, packet[4:])
        self.send_raw(packet, to)
        return packet

    def send_unknown(self, message_id: int = 42, payload: bytes = b"\x00" * 8, to: Address | None = None) -> None:
        """Send a well-formed packet whose message id NatNet does not define."""
        self.send_raw(pack_message(message_id, payload), to)

    def send_raw(self, packet: bytes, to: Address | None = None) -> None:
        destination = to or self.client
        if destination is None:
            raise AssertionError("no receiver address: pass `to` or wait for a NAT_CONNECT")
        self._data.sendto(packet, destination)
