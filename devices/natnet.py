"""Live motion capture from OptiTrack Motive over NatNet (UDP): wire format and receiver.

Layout taken from NaturalPoint's NatNet SDK samples: ``PythonClient/NatNetClient.py``
(``__unpack_mocap_data``, ``__unpack_rigid_body``, ``__unpack_frame_suffix_data``,
``__unpack_server_info``, ``send_request``) and ``PacketClient.cpp`` (SDK 4.0, and the 4.1
decoder with ``UnpackDataSize``). Everything is little-endian. Supported: NatNet 3.0, 3.1,
4.0 and 4.1 (later 4.x is read as 4.1). Positions are in metres, Motive's default.

Every datagram: ``+0 uint16 message id, +2 uint16 payload byte count n, +4 payload (n)``.

NAT_FRAMEOFDATA payload, NatNet 3.0 to 4.0, blocks in this order::

    int32 frame number
    int32 marker set count;  each: name (NUL-terminated), int32 n, n x float32[3]
    int32 unlabeled ("other") marker count;  each float32[3]
    int32 rigid body count;  each RIGID_BODY (38 bytes)
    int32 skeleton count;  each: int32 id, int32 n, n x RIGID_BODY
    int32 labeled marker count;  each LABELED_MARKER (26 bytes)
    int32 force plate count;  each: int32 id, int32 channels, per channel int32 n, n x float32
    int32 device count;  same layout as force plates
    suffix (46 bytes): +0 uint32 timecode, +4 uint32 timecode subframe, +8 float64 timestamp [s],
      +16 uint64 camera mid-exposure, +24 uint64 camera data received, +32 uint64 transmit [ticks],
      +40 int16 params (0x01 recording, 0x02 tracked models changed), +42 int32 end of data (0)

NatNet 4.1 adds, after every count, an int32 byte count of the block's content; an asset
block after the skeletons (int32 count, int32 bytes; each: int32 id, int32 n, n x RIGID_BODY,
int32 m, m x LABELED_MARKER); and, in the suffix before params, uint32 precision timestamp
seconds and uint32 fraction (suffix 54 bytes). The SDK's Python client reads those two for
any major >= 4; we follow the C++ decoders, where they start at 4.1 and 4.0 has none.

RIGID_BODY: +0 int32 id, +4 float32[3] position, +16 float32[4] qx qy qz qw,
+32 float32 mean marker error [m], +36 int16 params (0x01 tracking valid).
LABELED_MARKER: +0 int32 id (model id << 16 | marker id), +4 float32[3] position,
+16 float32 size [m], +20 int16 params (0x01 occluded, 0x02 point-cloud solved, 0x04 model
solved, 0x08 has model, 0x10 unlabeled, 0x20 active), +22 float32 residual [m].

NAT_SERVERINFO: +0 char[256] app name, +256 uint8[4] app version, +260 uint8[4] NatNet version,
+264 uint64 clock [ticks/s], +272 uint16 data port, +274 uint8 multicast, +275 uint8[4] group
(279 bytes; servers before these fields send 264).

Policy: a non-finite rigid body position or orientation rejects the whole frame (Motive
reports a lost body with tracking_valid False, never NaN, so NaN means a broken sender).
"""

from __future__ import annotations

import logging
import math
import socket
import struct
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TypeVar

from ardoise.errors import ArdoiseError

log = logging.getLogger(__name__)

NAT_CONNECT, NAT_SERVERINFO, NAT_REQUEST, NAT_RESPONSE = 0, 1, 2, 3
NAT_REQUEST_MODELDEF, NAT_MODELDEF, NAT_REQUEST_FRAMEOFDATA, NAT_FRAMEOFDATA = 4, 5, 6, 7
NAT_MESSAGESTRING, NAT_DISCONNECT, NAT_KEEPALIVE, NAT_UNRECOGNIZED_REQUEST = 8, 9, 10, 100
MESSAGE_IDS = frozenset(range(11)) | {NAT_UNRECOGNIZED_REQUEST}
SUPPORTED_VERSIONS = ((3, 0), (3, 1), (4, 0), (4, 1))

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]  # x, y, z, w
Version4 = tuple[int, int, int, int]
T = TypeVar("T")


class NatNetError(ArdoiseError):
    """A NatNet packet is malformed, truncated or from an unsupported version."""


@dataclass(frozen=True)
class RigidBody:
    id: int
    position_m: Vec3
    orientation: Quat  # x, y, z, w
    mean_error_m: float = 0.0
    tracking_valid: bool = True


@dataclass(frozen=True)
class LabeledMarker:
    id: int  # model id << 16 | marker id
    position_m: Vec3
    size_m: float = 0.0
    occluded: bool = False
    residual_m: float = 0.0
    params: int = 0  # the other flag bits (0x02 .. 0x20); 0x01 is `occluded`


@dataclass(frozen=True)
class Skeleton:
    id: int
    rigid_bodies: tuple[RigidBody, ...] = ()


@dataclass(frozen=True)
class Frame:
    """One NAT_FRAMEOFDATA. Asset, force plate and device contents are skipped; their counts kept."""

    frame_number: int
    timestamp_s: float = 0.0
    rigid_bodies: tuple[RigidBody, ...] = ()
    marker_sets: dict[str, tuple[Vec3, ...]] = field(default_factory=dict)
    unlabeled_markers: tuple[Vec3, ...] = ()
    skeletons: tuple[Skeleton, ...] = ()
    labeled_markers: tuple[LabeledMarker, ...] = ()
    asset_count: int = 0
    force_plate_count: int = 0
    device_count: int = 0
    timecode: int = 0  # hh mm ss ff, one byte each, from the top
    timecode_subframe: int = 0
    camera_mid_exposure_ticks: int = 0
    camera_data_received_ticks: int = 0
    transmit_ticks: int = 0
    precision_timestamp_s: int = 0  # NatNet 4.1+ (PTP), else 0
    precision_timestamp_fraction: int = 0
    params: int = 0

    @property
    def is_recording(self) -> bool:
        return bool(self.params & 0x01)

    @property
    def tracked_models_changed(self) -> bool:
        return bool(self.params & 0x02)


@dataclass(frozen=True)
class ServerInfo:
    """NAT_SERVERINFO, the sSender_Server struct (layout in the module docstring)."""

    app_name: str
    app_version: Version4
    natnet_version: Version4
    high_res_clock_hz: int = 0
    data_port: int = 0
    multicast: bool = False
    multicast_group: str = "0.0.0.0"

    @property
    def version(self) -> tuple[int, int]:
        return self.natnet_version[0], self.natnet_version[1]


class _Fmt:
    """A fixed struct with named fields, so that a truncation can name the missing field."""

    def __init__(self, *fields: tuple[str, str]) -> None:
        self.fields = fields
        self.struct = struct.Struct("<" + "".join(code for _, code in fields))
        self.size = self.struct.size


_HEADER = struct.Struct("<HH")
_I32 = struct.Struct("<i")
_INT = _Fmt(("", "i"))
_V3 = _Fmt(("x", "f"), ("y", "f"), ("z", "f"))
_RB = _Fmt(("id", "i"), ("position", "3f"), ("orientation", "4f"), ("mean_error", "f"), ("params", "H"))
_LM = _Fmt(("id", "i"), ("position", "3f"), ("size", "f"), ("params", "H"), ("residual", "f"))
_TIMES = (("timecode", "I"), ("timecode_subframe", "I"), ("timestamp", "d"), ("mid_exposure", "Q"), ("data_received", "Q"), ("transmit", "Q"))
_PRECISION = (("precision_s", "I"), ("precision_fraction", "I"))
_END = (("params", "H"), ("end_of_data", "i"))
_SUFFIX = {False: _Fmt(*_TIMES, *_END), True: _Fmt(*_TIMES, *_PRECISION, *_END)}
_SERVER_BASE, _SERVER_EXT = struct.Struct("<256s4B4B"), struct.Struct("<QHB4B")


class _Reader:
    def __init__(self, data: bytes) -> None:
        self.data, self.offset = memoryview(data), 0

    def remaining(self) -> int:
        return len(self.data) - self.offset

    def take(self, fmt: _Fmt, what: str) -> tuple:
        if self.remaining() < fmt.size:
            start = self.offset
            for name, code in fmt.fields:
                size = struct.calcsize("<" + code)
                if start + size > len(self.data):
                    label = f"{what} {name}" if name else what
                    raise NatNetError(f"truncated NAT_FRAMEOFDATA at {label} (offset {start}): expected {size} bytes, {len(self.data) - start} arrived")
                start += size
        values = fmt.struct.unpack_from(self.data, self.offset)
        self.offset += fmt.size
        return values

    def count(self, what: str, min_item: int) -> int:
        (n,) = self.take(_INT, f"{what} count")
        if n < 0 or n * min_item > self.remaining():
            raise NatNetError(f"absurd {what} count {n} at offset {self.offset - 4}: needs at least {max(n, 0) * min_item} bytes, {self.remaining()} remain (or the packet was cut)")
        return n

    def skip(self, size: int, what: str) -> None:
        if size < 0 or size > self.remaining():
            raise NatNetError(f"absurd {what} byte count {size} at offset {self.offset}: {self.remaining()} remain")
        self.offset += size

    def cstring(self, what: str) -> str:
        end = bytes(self.data[self.offset :]).find(b"\0")
        if end < 0:
            raise NatNetError(f"truncated NAT_FRAMEOFDATA at {what} (offset {self.offset}): no NUL terminator in the {self.remaining()} bytes left")
        text = bytes(self.data[self.offset : self.offset + end]).decode("utf-8", errors="replace")
        self.offset += end + 1
        return text


def _check_version(version: tuple[int, ...]) -> tuple[int, int]:
    major, minor = int(version[0]), int(version[1])
    if (major, minor) not in SUPPORTED_VERSIONS and not (major == 4 and minor > 1):
        names = ", ".join(f"{a}.{b}" for a, b in SUPPORTED_VERSIONS)
        raise NatNetError(f"unsupported NatNet version {major}.{minor}: supported are {names} (and later 4.x)")
    return major, minor


def _open_block(r: _Reader, what: str, min_item: int, sized: bool) -> tuple[int, int | None, int]:
    n = r.count(what, min_item)
    size = r.take(_INT, f"{what} byte count")[0] if sized else None
    if size is not None and not 0 <= size <= r.remaining():
        raise NatNetError(f"absurd {what} byte count {size} at offset {r.offset - 4}: {r.remaining()} remain")
    return n, size, r.offset


def _close_block(r: _Reader, what: str, size: int | None, start: int) -> None:
    if size is not None and r.offset - start != size:
        raise NatNetError(f"{what} block at offset {start} announces {size} bytes, {r.offset - start} decoded")


def _rigid_body(r: _Reader, what: str) -> RigidBody:
    at = r.offset
    i, x, y, z, qx, qy, qz, qw, err, params = r.take(_RB, what)
    if not all(math.isfinite(v) for v in (x, y, z, qx, qy, qz, qw)):
        raise NatNetError(f"{what} (id {i}, offset {at}) has a non-finite pose: position ({x}, {y}, {z}), orientation ({qx}, {qy}, {qz}, {qw}); frame rejected")
    return RigidBody(i, (x, y, z), (qx, qy, qz, qw), err, bool(params & 0x01))


def _items(r: _Reader, what: str, min_item: int, sized: bool, read: Callable[[int], T]) -> tuple[T, ...]:
    n, size, start = _open_block(r, what, min_item, sized)
    items = tuple(read(j) for j in range(n))
    _close_block(r, what, size, start)
    return items


def _skip(r: _Reader, what: str, sized: bool) -> int:
    """Skip an asset, force plate or device block by its byte count (4.1+) or by walking it."""
    n, size, _ = _open_block(r, what, 8, sized)
    if size is not None:
        r.skip(size, what)
    else:  # each: int32 id, int32 channels, per channel int32 frames and as many float32
        for i in range(n):
            r.take(_INT, f"{what} {i} id")
            for c in range(r.count(f"{what} {i} channel", 4)):
                r.skip(4 * r.count(f"{what} {i} channel {c} frame", 4), f"{what} {i} channel {c}")
    return n


def _marker_set(r: _Reader, j: int) -> tuple[str, tuple[Vec3, ...]]:
    name = r.cstring(f"marker set {j} name")
    k = r.count(f"marker set {name!r} marker", 12)
    return name, tuple(r.take(_V3, f"marker set {name!r} marker {i}") for i in range(k))


def _skeleton(r: _Reader, j: int) -> Skeleton:
    (sid,) = r.take(_INT, f"skeleton {j} id")
    bones = range(r.count(f"skeleton {j} rigid body", _RB.size))
    return Skeleton(sid, tuple(_rigid_body(r, f"skeleton {j} rigid body {b}") for b in bones))


def _labeled(r: _Reader, j: int) -> LabeledMarker:
    i, x, y, z, size, params, residual = r.take(_LM, f"labeled marker {j}")
    return LabeledMarker(i, (x, y, z), size, bool(params & 1), residual, params & ~1)


def unpack_frame(payload: bytes, version: tuple[int, int] = (4, 1)) -> Frame:
    """Decode a NAT_FRAMEOFDATA payload (after the 4-byte header) sent in NatNet ``version``."""
    major, minor = _check_version(version)
    sized = (major, minor) >= (4, 1)
    r = _Reader(payload)
    (number,) = r.take(_INT, "frame number")
    sets = dict(_items(r, "marker set", 5, sized, lambda j: _marker_set(r, j)))
    unlabeled = _items(r, "unlabeled marker", 12, sized, lambda j: r.take(_V3, f"unlabeled marker {j}"))
    bodies = _items(r, "rigid body", _RB.size, sized, lambda j: _rigid_body(r, f"rigid body {j}"))
    skeletons = _items(r, "skeleton", 8, sized, lambda j: _skeleton(r, j))
    assets = _skip(r, "asset", sized) if sized else 0
    labeled = _items(r, "labeled marker", _LM.size, sized, lambda j: _labeled(r, j))
    plates, devices = _skip(r, "force plate", sized), _skip(r, "device", sized)
    suffix = dict(zip((name for name, _ in _SUFFIX[sized].fields), r.take(_SUFFIX[sized], "suffix")))
    if r.remaining():
        raise NatNetError(f"NAT_FRAMEOFDATA decoded as NatNet {major}.{minor} ends at offset {r.offset} but the payload has {len(payload)} bytes: wrong version?")
    return Frame(
        number,
        suffix["timestamp"],
        bodies,
        sets,
        unlabeled,
        skeletons,
        labeled,
        assets,
        plates,
        devices,
        suffix["timecode"],
        suffix["timecode_subframe"],
        suffix["mid_exposure"],
        suffix["data_received"],
        suffix["transmit"],
        suffix.get("precision_s", 0),
        suffix.get("precision_fraction", 0),
        suffix["params"],
    )


def _pack_rb(b: RigidBody) -> bytes:
    return _RB.struct.pack(b.id, *b.position_m, *b.orientation, b.mean_error_m, int(b.tracking_valid))


def pack_frame(frame: Frame, version: tuple[int, int] = (4, 1)) -> bytes:
    """Encode ``frame`` as a NAT_FRAMEOFDATA payload in NatNet ``version`` (layout in the module doc)."""
    major, minor = _check_version(version)
    sized = (major, minor) >= (4, 1)
    if frame.asset_count or frame.force_plate_count or frame.device_count:
        raise NatNetError(f"pack_frame writes empty asset, force plate and device blocks, got counts {frame.asset_count}, {frame.force_plate_count}, {frame.device_count}")
    out = [_I32.pack(frame.frame_number)]

    def block(count: int, content: bytes) -> None:
        out.append(_I32.pack(count) + (_I32.pack(len(content)) if sized else b"") + content)

    sets = []
    for name, markers in frame.marker_sets.items():
        if "\0" in name:
            raise NatNetError(f"marker set name {name!r} contains a NUL byte")
        sets.append(name.encode() + b"\0" + _I32.pack(len(markers)) + b"".join(_V3.struct.pack(*m) for m in markers))
    block(len(sets), b"".join(sets))
    block(len(frame.unlabeled_markers), b"".join(_V3.struct.pack(*m) for m in frame.unlabeled_markers))
    block(len(frame.rigid_bodies), b"".join(_pack_rb(b) for b in frame.rigid_bodies))
    block(len(frame.skeletons), b"".join(_I32.pack(s.id) + _I32.pack(len(s.rigid_bodies)) + b"".join(_pack_rb(b) for b in s.rigid_bodies) for s in frame.skeletons))
    if sized:
        block(0, b"")  # assets
    block(len(frame.labeled_markers), b"".join(_LM.struct.pack(m.id, *m.position_m, m.size_m, (m.params & ~1) | int(m.occluded), m.residual_m) for m in frame.labeled_markers))
    block(0, b"")  # force plates
    block(0, b"")  # devices
    precision = (frame.precision_timestamp_s, frame.precision_timestamp_fraction) if sized else ()
    out.append(
        _SUFFIX[sized].struct.pack(
            frame.timecode, frame.timecode_subframe, frame.timestamp_s, frame.camera_mid_exposure_ticks, frame.camera_data_received_ticks, frame.transmit_ticks, *precision, frame.params, 0
        )
    )
    return b"".join(out)


def pack_message(message_id: int, payload: bytes) -> bytes:
    """Prefix ``payload`` with the header: uint16 message id, uint16 payload byte count."""
    if len(payload) > 0xFFFF:
        raise NatNetError(f"payload of {len(payload)} bytes does not fit the uint16 byte count")
    return _HEADER.pack(message_id, len(payload)) + payload


def unpack_message(data: bytes) -> tuple[int, bytes]:
    """Split a datagram into (message id, payload); bytes past the announced count are ignored."""
    if len(data) < _HEADER.size:
        raise NatNetError(f"truncated packet: header needs 4 bytes, {len(data)} arrived")
    message_id, n = _HEADER.unpack_from(data)
    if len(data) - 4 < n:
        raise NatNetError(f"truncated packet: message {message_id} announces {n} payload bytes, {len(data) - 4} arrived")
    return message_id, bytes(data[4 : 4 + n])


def pack_connect(requested: Version4 = (0, 0, 0, 0), client_name: str = "Ping") -> bytes:
    """NAT_CONNECT as the SDK's Python client sends it: sSender (name[256], 8 version bytes, zeros),
    +264 subscribedDataOnly, +265 uint8[4] requested bitstream (0.0.0.0: the server's), then
    zeros to 271 bytes."""
    payload, name = bytearray(271), client_name.encode()[:255]
    payload[: len(name)] = name
    payload[265:269] = bytes(requested)
    return pack_message(NAT_CONNECT, bytes(payload))


def unpack_connect(payload: bytes) -> tuple[str, Version4 | None]:
    """(client name, requested bitstream version or None when the packet is too short to say)."""
    name = payload[:256].split(b"\0", 1)[0].decode("utf-8", errors="replace")
    if len(payload) < 269:
        return name, None
    v = payload[265:269]
    return name, (v[0], v[1], v[2], v[3])


def pack_server_info(info: ServerInfo) -> bytes:
    """NAT_SERVERINFO payload (279 bytes, layout in :class:`ServerInfo`)."""
    group = socket.inet_aton(info.multicast_group)
    return _SERVER_BASE.pack(info.app_name.encode()[:255], *info.app_version, *info.natnet_version) + _SERVER_EXT.pack(info.high_res_clock_hz, info.data_port, int(info.multicast), *group)


def unpack_server_info(payload: bytes) -> ServerInfo:
    if len(payload) < _SERVER_BASE.size:
        raise NatNetError(f"truncated NAT_SERVERINFO: expected at least {_SERVER_BASE.size} bytes, {len(payload)} arrived")
    raw = _SERVER_BASE.unpack_from(payload)
    name = raw[0].split(b"\0", 1)[0].decode("utf-8", errors="replace")
    info = ServerInfo(name, tuple(raw[1:5]), tuple(raw[5:9]))
    if len(payload) >= _SERVER_BASE.size + _SERVER_EXT.size:
        clock, port, multicast, *group = _SERVER_EXT.unpack_from(payload, _SERVER_BASE.size)
        info = ServerInfo(info.app_name, info.app_version, info.natnet_version, clock, port, bool(multicast), socket.inet_ntoa(bytes(group)))
    return info
