"""NatNet wire format (hand-derived bytes, round trips, errors) and the receiver on loopback.

```
FakeMotive (tests/fakes) --NAT_SERVERINFO, NAT_FRAMEOFDATA--> NatNetReceiver   (127.0.0.1 only)
           <--NAT_CONNECT-------------------------------------
```
"""

from __future__ import annotations

import dataclasses
import math
import socket
from collections.abc import Iterator

import pytest

from ardoise.devices.natnet import (
    NAT_CONNECT,
    NAT_FRAMEOFDATA,
    NAT_SERVERINFO,
    Frame,
    LabeledMarker,
    NatNetError,
    RigidBody,
    ServerInfo,
    Skeleton,
    pack_connect,
    pack_frame,
    pack_message,
    pack_server_info,
    unpack_connect,
    unpack_frame,
    unpack_message,
    unpack_server_info,
)
from ardoise.devices.natnet_receiver import NatNetReceiver
from tests.fakes.natnet_server import FakeMotive


def h(text: str) -> bytes:
    """Bytes from hex written in groups, comments after '#' on each line."""
    return bytes.fromhex("".join(line.split("#")[0] for line in text.splitlines()).replace(" ", ""))


HAND = Frame(
    frame_number=7,
    timestamp_s=0.5,
    rigid_bodies=(RigidBody(3, (1.0, 2.0, -0.5), (0.0, 0.0, 0.0, 1.0), 0.25, True),),
    marker_sets={"a": ((1.0, 0.0, 0.0),)},
    labeled_markers=(LabeledMarker(0x0001_0002, (0.5, 0.5, 0.5), 0.125, True, 0.0, 0x04),),
    timecode=0x01020304,
    timecode_subframe=5,
    camera_mid_exposure_ticks=100,
    camera_data_received_ticks=200,
    transmit_ticks=300,
    params=0x01,
)
# Written out by hand from the SDK layout (NatNetClient.py / PacketClient.cpp), not by the packer.
MARKER_SET = "61 00  01000000  0000803f 00000000 00000000"  # "a\0", 1 marker, (1, 0, 0)
RIGID_BODY = (
    "03000000  0000803f 00000040 000000bf"  # id 3, position (1, 2, -0.5)
    "00000000 00000000 00000000 0000803f"  # orientation x y z w = (0, 0, 0, 1)
    "0000803e  0100"
)  # mean error 0.25, params 0x01 tracking valid: 38 bytes
LABELED = (
    "02000100  0000003f 0000003f 0000003f"  # id model 1 << 16 | marker 2, position
    "0000003e  0500  00000000"
)  # size 0.125, params occluded | model solved, residual 0: 26 bytes
TIMES = (
    "04030201 05000000  000000000000e03f"  # timecode, subframe, timestamp 0.5 (float64)
    "6400000000000000 c800000000000000 2c01000000000000"
)  # mid-exposure, received, transmit
V30 = h(f"""
07000000                 # +0   frame number 7
01000000 {MARKER_SET}    # +4   marker sets: 1
00000000                 # +26  unlabeled markers: 0
01000000 {RIGID_BODY}    # +30  rigid bodies: 1
00000000                 # +72  skeletons: 0
01000000 {LABELED}       # +76  labeled markers: 1
00000000 00000000        # +106 force plates: 0, devices: 0
{TIMES} 0100 00000000    # +114 suffix; params recording, end of data
""")
V41 = h(f"""
07000000                          # +0   frame number 7
01000000 12000000 {MARKER_SET}    # +4   marker sets: 1, 18 bytes
00000000 00000000                 # +30  unlabeled markers: 0, 0 bytes
01000000 26000000 {RIGID_BODY}    # +38  rigid bodies: 1, 38 bytes
00000000 00000000                 # +84  skeletons
00000000 00000000                 # +92  assets (NatNet 4.1)
01000000 1a000000 {LABELED}       # +100 labeled markers: 1, 26 bytes
00000000 00000000 00000000 00000000  # +134 force plates, devices
{TIMES} 0a000000 0b000000 0100 00000000  # +150 suffix with precision timestamp 10 s + 11
""")
HAND_41 = dataclasses.replace(HAND, precision_timestamp_s=10, precision_timestamp_fraction=11)


def test_hand_built_bytes_match_the_sdk_layout() -> None:
    """pack_frame writes, and unpack_frame reads, the hand-derived 3.0 and 4.1 byte sequences."""
    assert (len(V30), len(V41)) == (160, 204)
    assert pack_frame(HAND, (3, 0)) == V30 and unpack_frame(V30, (3, 0)) == HAND
    assert pack_frame(HAND_41, (4, 1)) == V41 and unpack_frame(V41, (4, 1)) == HAND_41
    assert HAND.is_recording and not HAND.tracked_models_changed


@pytest.mark.parametrize("version", [(3, 0), (4, 1)])
def test_force_plates_and_devices_are_counted_and_skipped(version: tuple[int, int]) -> None:
    """A force plate (1 channel of 1 frame, 1 of 2) is skipped by walking it (3.0) or by its byte count (4.1)."""
    plate = "01000000 02000000  01000000 0000803f  02000000 00000000 00000040"  # id, channels, frames
    empty = "00000000 00000000" if version == (4, 1) else "00000000"
    blocks = f"01000000 1c000000 {plate}" if version == (4, 1) else f"01000000 {plate}"
    data = V41 if version == (4, 1) else V30
    offset = 134 if version == (4, 1) else 106
    patched = data[:offset] + h(blocks + empty) + data[offset + 2 * len(h(empty)) :]
    expected = HAND_41 if version == (4, 1) else HAND
    assert unpack_frame(patched, version) == dataclasses.replace(expected, force_plate_count=1)


def rich_frame(number: int, precision: bool) -> Frame:
    bone = RigidBody(9, (0.25, 0.5, 0.75), (0.5, 0.5, 0.5, 0.5), 0.001953125, False)
    return Frame(
        frame_number=number,
        timestamp_s=number / 120.0,
        rigid_bodies=(bone, dataclasses.replace(bone, id=10, tracking_valid=True)),
        marker_sets={"wand": ((0.0, 1.0, 2.0), (3.0, 4.0, 5.0)), "all": ()},
        unlabeled_markers=((-1.0, -2.0, -3.0),),
        skeletons=(Skeleton(1, (bone,)), Skeleton(2)),
        labeled_markers=tuple(LabeledMarker(j, (j / 8, 0.0, 1.0), 0.015625, j % 2 == 0, 0.5, 0x08) for j in range(5)),
        timecode=0x0A0B0C0D,
        timecode_subframe=3,
        camera_mid_exposure_ticks=2**40,
        camera_data_received_ticks=2**40 + 7,
        transmit_ticks=2**63 - 1,
        params=0x02,
        precision_timestamp_s=1_700_000_000 if precision else 0,
        precision_timestamp_fraction=5 if precision else 0,
    )


@pytest.mark.parametrize("version", [(3, 0), (3, 1), (4, 0), (4, 1), (4, 2)])
def test_round_trip(version: tuple[int, int]) -> None:
    """unpack_frame(pack_frame(f)) == f for every block, in every supported version."""
    frame = rich_frame(1234, precision=version >= (4, 1))
    assert unpack_frame(pack_frame(frame, version), version) == frame


def test_truncation_names_field_offset_and_sizes() -> None:
    """A frame cut inside a field says which field, at which offset, and how many bytes came."""
    with pytest.raises(
        NatNetError,
        match=r"^truncated NAT_FRAMEOFDATA at suffix timestamp \(offset 122\): "
        r"expected 8 bytes, 4 arrived$",
    ):
        unpack_frame(V30[:126], (3, 0))
    with pytest.raises(
        NatNetError,
        match=r"^truncated NAT_FRAMEOFDATA at labeled marker count \(offset 76\): "
        r"expected 4 bytes, 2 arrived$",
    ):
        unpack_frame(V30[:78], (3, 0))
    with pytest.raises(
        NatNetError,
        match=r"^truncated NAT_FRAMEOFDATA at marker set 'a' marker count "
        r"\(offset 10\): expected 4 bytes, 3 arrived$",
    ):
        unpack_frame(V30[:13], (3, 0))
    with pytest.raises(
        NatNetError,
        match=r"^truncated NAT_FRAMEOFDATA at marker set 0 name \(offset 8\): "
        r"no NUL terminator in the 6 bytes left$",
    ):
        unpack_frame(h("07000000 01000000") + b"abcdef", (3, 0))
    with pytest.raises(
        NatNetError,
        match=r"^absurd rigid body count 1 at offset 30: needs at least 38 bytes, "
        r"34 remain \(or the packet was cut\)$",
    ):
        unpack_frame(V30[:68], (3, 0))


def test_absurd_count_is_rejected() -> None:
    """A count that needs more bytes than remain is an error naming the count and the offset."""
    data = V30[:30] + (1_000_000).to_bytes(4, "little") + V30[34:]
    with pytest.raises(
        NatNetError,
        match=r"^absurd rigid body count 1000000 at offset 30: "
        r"needs at least 38000000 bytes, 126 remain \(or the packet was cut\)$",
    ):
        unpack_frame(data, (3, 0))


def test_block_byte_count_mismatch_is_rejected() -> None:
    """In 4.1 a block whose announced byte count disagrees with its content is rejected."""
    data = V41[:42] + (37).to_bytes(4, "little") + V41[46:]
    with pytest.raises(NatNetError, match=r"^rigid body block at offset 46 announces 37 bytes, 38 decoded$"):
        unpack_frame(data, (4, 1))


def test_wrong_version_is_an_error_not_a_misread() -> None:
    """A 3.0 frame read as 4.1 fails loudly; so does a 4.1 frame read as 4.0 (bytes left over)."""
    with pytest.raises(NatNetError, match=r"^absurd marker set byte count 65633 at offset 8: 148 remain$"):
        unpack_frame(V30, (4, 1))
    with pytest.raises(NatNetError, match="unsupported NatNet version 2.9: supported are 3.0, 3.1, 4.0, 4.1"):
        unpack_frame(V30, (2, 9))
    with pytest.raises(NatNetError):
        unpack_frame(pack_frame(rich_frame(1, False), (4, 0)) + b"\0\0", (4, 0))


def test_non_finite_rigid_body_rejects_the_frame() -> None:
    """A NaN or infinite pose rejects the whole frame, naming the body, its id and offset."""
    bad = dataclasses.replace(HAND, rigid_bodies=(RigidBody(3, (math.nan, 2.0, -0.5), (0.0, 0.0, 0.0, 1.0)),))
    with pytest.raises(
        NatNetError,
        match=r"^rigid body 0 \(id 3, offset 34\) has a non-finite pose: "
        r"position \(nan, 2.0, -0.5\), orientation \(0.0, 0.0, 0.0, 1.0\); frame rejected$",
    ):
        unpack_frame(pack_frame(bad, (3, 0)), (3, 0))
    bone = RigidBody(1, (0.0, 0.0, 0.0), (0.0, 0.0, math.inf, 1.0))
    with pytest.raises(NatNetError, match=r"^skeleton 0 rigid body 0 \(id 1, offset \d+\) has a non-finite pose"):
        unpack_frame(pack_frame(Frame(1, skeletons=(Skeleton(5, (bone,)),)), (4, 1)), (4, 1))


def test_message_header() -> None:
    """The header is uint16 id, uint16 byte count; short datagrams and short payloads are errors."""
    assert pack_message(NAT_FRAMEOFDATA, b"xyz") == h("0700 0300") + b"xyz"
    assert unpack_message(h("0700 0300") + b"xyz") == (NAT_FRAMEOFDATA, b"xyz")
    with pytest.raises(NatNetError, match=r"^truncated packet: header needs 4 bytes, 3 arrived$"):
        unpack_message(b"\x07\x00\x03")
    with pytest.raises(NatNetError, match=r"^truncated packet: message 7 announces 3 payload bytes, 2 arrived$"):
        unpack_message(h("0700 0300") + b"xy")


def test_connect_and_server_info_layouts() -> None:
    """NAT_CONNECT is the SDK's 271-byte sSender + options; NAT_SERVERINFO is sSender_Server."""
    packet = pack_connect((4, 1, 0, 0))
    assert packet[:4] == h("0000 0f01") and len(packet) == 4 + 271 and packet[4:8] == b"Ping"
    assert packet[4 + 264 : 4 + 269] == h("00 04010000")  # subscribedDataOnly, requested bitstream
    assert unpack_connect(unpack_message(packet)[1]) == ("Ping", (4, 1, 0, 0))
    info = ServerInfo("Motive", (3, 1, 2, 0), (4, 1, 0, 0), 10_000_000, 1511, True, "239.255.42.99")
    payload = pack_server_info(info)
    assert len(payload) == 279 and payload[:7] == b"Motive\0" and payload[256:264] == h("03010200 04010000")
    assert payload[264:] == h("8096980000000000  e705  01  efff2a63")  # clock, port 1511, multicast, group
    assert unpack_server_info(payload) == info and info.version == (4, 1)
    assert unpack_server_info(payload[:264]) == ServerInfo("Motive", (3, 1, 2, 0), (4, 1, 0, 0))
    with pytest.raises(NatNetError, match=r"^truncated NAT_SERVERINFO: expected at least 264 bytes, 10 arrived$"):
        unpack_server_info(payload[:10])
    assert unpack_message(pack_message(NAT_SERVERINFO, payload))[0] == NAT_SERVERINFO


@pytest.fixture
def link() -> Iterator[tuple[FakeMotive, NatNetReceiver]]:
    with FakeMotive(version=(3, 1)) as motive, NatNetReceiver(0, server=motive.command_address) as receiver:
        yield motive, receiver


def body(rb_id: int, i: int) -> RigidBody:
    return RigidBody(rb_id, (i / 8, -i / 16, 1.5), (0.0, 0.0, 0.5, 0.5), 0.0009765625, i % 3 != 0)


def stream_frame(number: int) -> Frame:
    markers = tuple(LabeledMarker(j, (j / 8, number / 8, 0.0), 0.015625, False, 0.25) for j in range(50))
    return Frame(number, number / 240.0, (body(1, number), body(2, number)), labeled_markers=markers)


def test_handshake_learns_the_server_version(link: tuple[FakeMotive, NatNetReceiver]) -> None:
    """NAT_CONNECT gets NAT_SERVERINFO back; the receiver then decodes in the server's 3.1, not its default 4.1."""
    motive, receiver = link
    assert receiver.version == (3, 1) and receiver.server_info == motive.info
    assert motive.wait_connected() == receiver.local_address
    assert set(motive.requested_versions) == {(0, 0, 0, 0)}


def test_hundred_frames_arrive_in_order(link: tuple[FakeMotive, NatNetReceiver]) -> None:
    """100 frames of 2 rigid bodies and 50 labeled markers, increasing numbers, all arrive intact and in order."""
    motive, receiver = link
    for number in range(1, 101):
        motive.send_frame(stream_frame(number))
        assert receiver.recv_frame(timeout_s=2.0) == stream_frame(number)
    assert (receiver.received, receiver.rejected, receiver.out_of_order, receiver.unknown) == (100, 0, 0, 0)


def test_truncated_packets_are_rejected_and_counted(link: tuple[FakeMotive, NatNetReceiver]) -> None:
    """A datagram cut in transit, then one cut with a matching header, are rejected with clear reasons."""
    motive, receiver = link
    full = len(motive.frame_packet(stream_frame(1))) - 4
    motive.send_truncated(stream_frame(1), cut=10)
    motive.send_frame(stream_frame(2))
    assert receiver.recv_frame(2.0) == stream_frame(2)
    assert str(receiver.last_error) == f"truncated packet: message 7 announces {full} payload bytes, {full - 10} arrived"
    motive.send_truncated(stream_frame(3), cut=2, fix_header=True)
    motive.send_frame(stream_frame(4))
    assert receiver.recv_frame(2.0) == stream_frame(4)
    assert str(receiver.last_error) == (f"truncated NAT_FRAMEOFDATA at suffix end_of_data (offset {full - 4}): expected 4 bytes, 2 arrived")
    assert (receiver.received, receiver.rejected) == (2, 2)


def test_unknown_message_id_is_counted_and_skipped(link: tuple[FakeMotive, NatNetReceiver]) -> None:
    """A packet with an undefined message id is counted in `unknown`, not rejected, and the stream goes on."""
    motive, receiver = link
    motive.send_unknown(42)
    motive.send_frame(stream_frame(1))
    assert receiver.recv_frame(2.0) == stream_frame(1)
    assert (receiver.unknown, receiver.rejected, receiver.received) == (1, 0, 1)


def test_out_of_order_frame_is_dropped_and_counted(link: tuple[FakeMotive, NatNetReceiver]) -> None:
    """Frames 10, 11, 5, 12: frame 5 is dropped and counted; a repeated number is kept (paused playback)."""
    motive, receiver = link
    for number in (10, 11, 5, 12, 12):
        motive.send_frame(stream_frame(number))
    got = [receiver.recv_frame(2.0) for _ in range(4)]
    assert [f.frame_number for f in got if f is not None] == [10, 11, 12, 12]
    assert (receiver.out_of_order, receiver.received) == (1, 4)
    receiver.reset_sequence()
    motive.send_frame(stream_frame(1))
    assert receiver.recv_frame(2.0) == stream_frame(1)


def test_nan_frame_is_rejected(link: tuple[FakeMotive, NatNetReceiver]) -> None:
    """A frame with a NaN rigid body position is rejected and counted; the next good frame is delivered."""
    motive, receiver = link
    bad = dataclasses.replace(stream_frame(1), rigid_bodies=(RigidBody(1, (0.0, math.nan, 0.0), (0.0, 0.0, 0.0, 1.0)),))
    motive.send_frame(bad)
    motive.send_frame(stream_frame(2))
    assert receiver.recv_frame(2.0) == stream_frame(2)
    assert receiver.rejected == 1
    assert str(receiver.last_error).startswith("rigid body 0 (id 1, offset 16) has a non-finite pose: position (0.0, nan, 0.0)")


def test_receiver_without_server_uses_its_version() -> None:
    """With no server the receiver just listens and decodes with its configured version; a quiet wait returns None."""
    with FakeMotive(version=(4, 1)) as motive, NatNetReceiver(0) as receiver:
        assert receiver.recv_frame(timeout_s=0.05) is None
        motive.send_frame(HAND_41, to=receiver.local_address)
        assert receiver.recv_frame(2.0) == HAND_41 and receiver.server_info is None


def test_connect_times_out_with_a_clear_message() -> None:
    """A server that never answers NAT_CONNECT gives an error naming it and the wait."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as silent:
        silent.bind(("127.0.0.1", 0))
        port = silent.getsockname()[1]
        with pytest.raises(NatNetError, match=rf"^no NAT_SERVERINFO from 127.0.0.1:{port} within 0.2 s of sending NAT_CONNECT$"):
            NatNetReceiver(0, server=("127.0.0.1", port), connect_timeout_s=0.2).__enter__()
        assert unpack_message(silent.recv(1024))[0] == NAT_CONNECT
