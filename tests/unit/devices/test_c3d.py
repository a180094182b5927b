"""C3D marker files: the real samples' figures, unit conversion, and errors on corrupt files."""

from __future__ import annotations

import logging
import struct
from pathlib import Path

import numpy as np
import pytest

from ardoise.devices.c3d import MarkerClip, read_c3d
from ardoise.devices.mocap_errors import MocapError
from ardoise.errors import ArdoiseError

MOCAP = Path(__file__).resolve().parents[4] / "shared" / "data" / "mocap"
needs_samples = pytest.mark.skipif(not MOCAP.is_dir(), reason=f"sample mocap files absent: expected them in {MOCAP} (../shared/data/mocap)")
VICON_POINT, VICON_ANALOG = 3, 4  # group ids of POINT and ANALOG in Vicon.c3d
OPTOTRAK_POINT = 1


def sample(name: str) -> bytes:
    return (MOCAP / name).read_bytes()


def param_data(raw: bytes, gid: int, name: bytes) -> int:
    """Byte offset of the data of parameter ``name`` of group ``gid`` (a test helper)."""
    p = record(raw, gid, name) + 2 + len(name)  # offset (2 bytes), type, number of dimensions, dims
    return p + 4 + raw[p + 3]


def record(raw: bytes, gid: int, name: bytes) -> int:
    for length in (len(name), 256 - len(name)):  # a negative name length marks a locked parameter
        at = raw.find(bytes([length, gid & 0xFF]) + name, 512)
        if at >= 0:
            return at
    raise AssertionError(f"no record {name!r} in group {gid}")


def error_of(tmp_path: Path, data: bytes, name: str = "bad.c3d") -> str:
    path = tmp_path / name
    path.write_bytes(data)
    with pytest.raises(MocapError) as info:
        read_c3d(path)
    assert str(path) in str(info.value)
    return str(info.value)


def patched(raw: bytes, at: int, new: bytes) -> bytes:
    out = bytearray(raw)
    out[at : at + len(new)] = new
    return bytes(out)


@needs_samples
def test_vicon_figures() -> None:
    """Vicon.c3d: 51 markers, 580 frames at 100 Hz, mm → m, about 1 % occluded."""
    clip = read_c3d(MOCAP / "Vicon.c3d")
    assert (clip.frames, len(clip.names), clip.rate_hz, clip.first_frame) == (580, 51, 100.0, 0)
    assert clip.units == "mm" and clip.names[0] == "boite:gauche_ext"
    assert clip.positions_m.shape == (580, 51, 3)
    assert clip.occluded_fraction == pytest.approx(0.0103, abs=0.001)
    assert clip.frame(0)[0] == pytest.approx([0.044163, -0.276862, 0.675697], abs=1e-6)


@needs_samples
def test_optotrak_figures(caplog: pytest.LogCaptureFixture) -> None:
    """Optotrak.c3d: 54 markers, per-marker "mm" units, 29 frames held of 1149 declared, ~3.8 % NaN."""
    with caplog.at_level(logging.WARNING, logger="ardoise.devices.c3d"):
        clip = read_c3d(MOCAP / "Optotrak.c3d")
    assert (clip.frames, len(clip.names), clip.rate_hz, clip.first_frame) == (29, 54, 30.0, 0)
    assert clip.names[:2] == ("Marker_1", "Marker_2") and clip.units == "mm"
    assert clip.declared_frames == 1149
    assert clip.occluded_fraction == pytest.approx(0.038, abs=0.002)
    assert "declares 1149 frames, the file ends after 29 whole frames" in caplog.text


@needs_samples
def test_integer_format_eb015pi() -> None:
    """Eb015pi.c3d (integer data): 26 markers, 450 frames at 50 Hz, RFT1 at frame 0 in metres."""
    clip = read_c3d(MOCAP / "Eb015pi.c3d")
    assert (clip.frames, len(clip.names), clip.rate_hz, clip.first_frame) == (450, 26, 50.0, 0)
    assert clip.frame(0)[clip.index("RFT1")] == pytest.approx([0.248583, 0.226833, 0.037417], abs=1e-6)


@needs_samples
def test_occluded_samples_are_nan_on_every_axis() -> None:
    """An occluded sample is NaN in x, y and z together."""
    nan = np.isnan(read_c3d(MOCAP / "Vicon.c3d").positions_m)
    assert nan.any() and (nan.all(axis=2) == nan.any(axis=2)).all()


@needs_samples
def test_clip_is_read_only_and_timed() -> None:
    """Positions cannot be written; time_s(i) = i / rate; frame() checks its range."""
    clip = read_c3d(MOCAP / "Vicon.c3d")
    assert isinstance(clip, MarkerClip)
    with pytest.raises(ValueError):
        clip.positions_m[0, 0, 0] = 1.0
    assert clip.time_s(250) == 2.5
    with pytest.raises(MocapError, match=r"frame 580 out of range, expected 0 <= frame < 580"):
        clip.frame(580)
    with pytest.raises(MocapError, match=r"no marker 'nose'; markers: boite:gauche_ext, "):
        clip.index("nose")


@needs_samples
@pytest.mark.parametrize(("unit", "factor"), [(b"cm", 10.0), (b"m ", 1000.0), (b"MM", 1.0)])
def test_units_convert_to_metres(tmp_path: Path, unit: bytes, factor: float) -> None:
    """POINT:UNITS cm, m and MM scale the same numbers by 10, 1000 and 1 relative to mm."""
    raw = sample("Vicon.c3d")
    path = tmp_path / "units.c3d"
    path.write_bytes(patched(raw, param_data(raw, VICON_POINT, b"UNITS"), unit))
    clip, mm = read_c3d(path), read_c3d(MOCAP / "Vicon.c3d")
    assert clip.units == unit.decode().strip()
    np.testing.assert_allclose(clip.positions_m, factor * mm.positions_m, rtol=1e-12)


@needs_samples
def test_per_marker_units(tmp_path: Path) -> None:
    """A per-marker unit list converts each marker with its own unit."""
    raw = sample("Optotrak.c3d")
    at = param_data(raw, OPTOTRAK_POINT, b"UNITS") + 4 * 3  # entries of 4 characters; marker 3
    path = tmp_path / "mixed.c3d"
    path.write_bytes(patched(raw, at, b"cm  "))
    mixed, original = read_c3d(path), read_c3d(MOCAP / "Optotrak.c3d")
    assert mixed.units == "mm,cm"
    np.testing.assert_allclose(mixed.positions_m[:, 3], 10.0 * original.positions_m[:, 3])
    np.testing.assert_array_equal(mixed.positions_m[:, 4], original.positions_m[:, 4])


@needs_samples
def test_unknown_unit(tmp_path: Path) -> None:
    """POINT:UNITS "in" is rejected, naming the unit and the accepted ones."""
    raw = sample("Vicon.c3d")
    msg = error_of(tmp_path, patched(raw, param_data(raw, VICON_POINT, b"UNITS"), b"in"))
    assert "POINT:UNITS is 'in', expected one of ['cm', 'm', 'mm']" in msg


@needs_samples
def test_mips_big_endian_is_rejected(tmp_path: Path) -> None:
    """A file flagged SGI/MIPS gets an error that says ezc3d cannot read big-endian files."""
    raw = sample("Vicon.c3d")
    msg = error_of(tmp_path, patched(raw, (raw[0] - 1) * 512 + 3, bytes([86])))
    assert "SGI/MIPS (big-endian) C3D file; ezc3d reads only Intel and DEC files" in msg


def test_empty_file(tmp_path: Path) -> None:
    """An empty file is named as empty."""
    assert "empty file (0 bytes), expected a C3D file" in error_of(tmp_path, b"")


def test_text_file(tmp_path: Path) -> None:
    """A text file named .c3d is too short, or lacks the 0x50 key, and says so."""
    assert "too short for a C3D header" in error_of(tmp_path, b"frame,x,y,z\n0,1,2,3\n")
    assert "not a C3D file: header byte 2 is 0x72, expected 0x50" in error_of(tmp_path, b"frame,x,y,z\n" * 60)


def test_missing_file(tmp_path: Path) -> None:
    """A missing file is a MocapError, an ArdoiseError."""
    with pytest.raises(ArdoiseError, match=r"no such file \(expected a C3D file\)"):
        read_c3d(tmp_path / "nope.c3d")


@needs_samples
@pytest.mark.parametrize(
    ("size", "expected"),
    [
        (300, "300 bytes, too short for a C3D header (expected at least 512)"),
        (5000, "parameter section of 27 blocks from byte 512 does not fit in the file (5000 bytes)"),
        (14336, "truncated: the header declares 580 frames from byte 14336, the file ends at byte 14336"),
        (100000, "truncated in frame 22: the header declares 580 frames of 3856 bytes from byte 14336"),
        (2250815, "the file holds 579 whole frames and 3855 bytes of frame 579"),
    ],
)
def test_truncated_vicon(tmp_path: Path, size: int, expected: str) -> None:
    """Vicon.c3d cut anywhere gives an error naming where it was cut (ezc3d alone drops frames)."""
    assert expected in error_of(tmp_path, sample("Vicon.c3d")[:size])


@needs_samples
@pytest.mark.parametrize(
    ("at", "value", "expected"),
    [
        (1, 0x51, "not a C3D file: header byte 2 is 0x51, expected 0x50"),
        (0, 0, "parameter block pointer is 0, expected a block from 2 to 4396"),
        (0, 200, "processor type byte is"),
        (512 + 3, 0, "processor type byte is 0 at byte 515, expected 84 (Intel), 85 (DEC) or 86 (SGI/MIPS)"),
        (2, 0, "POINT:USED is 51, expected the header's 0 markers (word 2)"),
        (16, 0xFF, "truncated in frame 549"),
        (17, 0x7F, "data section starts at byte 16660480, past the end of the file"),
    ],
)
def test_corrupt_header(tmp_path: Path, at: int, value: int, expected: str) -> None:
    """A flipped header byte gives an error naming the field, never a crash."""
    assert expected in error_of(tmp_path, patched(sample("Vicon.c3d"), at, bytes([value])))


@needs_samples
def test_corrupt_parameters_that_crash_ezc3d(tmp_path: Path) -> None:
    """Parameter corruptions that segfault or hang ezc3d 1.7.2 are caught before ezc3d runs."""
    raw = sample("Vicon.c3d")
    scale = record(raw, VICON_ANALOG, b"SCALE")
    msg = error_of(tmp_path, patched(raw, scale + 2, b"Q"))  # ANALOG:SCALE renamed: segfault
    assert "ANALOG:SCALE has 0 values, expected one per analog channel (38)" in msg
    rate = param_data(raw, VICON_ANALOG, b"RATE")
    msg = error_of(tmp_path, patched(raw, rate, struct.pack("<f", 1e9)))  # hang
    assert "ANALOG:RATE is 1e+09 Hz, expected the point rate (100 Hz) x 20 samples per frame" in msg
    labels = record(raw, VICON_POINT, b"DESCRIPTIONS")
    msg = error_of(tmp_path, patched(raw, labels + 1, bytes([256 - 90])))  # parameter turned group: segfault
    assert "(DESCRIPTIONS): description length 255, expected at most 127" in msg
    msg = error_of(tmp_path, patched(raw, record(raw, VICON_POINT, b"LABELS") + 2 + 6 + 3, bytes([96])))
    assert "(LABELS): 96 dimensions, expected at most 7" in msg  # hang
    used = param_data(raw, VICON_POINT, b"USED")
    msg = error_of(tmp_path, patched(raw, used, struct.pack("<h", 52)))
    assert "POINT:USED is 52, expected the header's 51 markers (word 2)" in msg


@needs_samples
def test_corrupt_parameter_chain(tmp_path: Path) -> None:
    """A record whose offset points backwards or whose data overruns the next record is rejected."""
    raw = sample("Vicon.c3d")
    used = record(raw, VICON_POINT, b"USED")
    msg = error_of(tmp_path, patched(raw, used + 2 + 4, struct.pack("<h", -40)))
    assert f"record at byte {used} (USED): offset -40 points backwards" in msg
    msg = error_of(tmp_path, patched(raw, used + 2 + 4 + 3, bytes([3])))  # 3 dims read as data
    assert f"record at byte {used} (USED): its data" in msg and "overruns the next record" in msg


def test_a_capture_with_no_frames_is_refused_in_one_line(tmp_path: Path) -> None:
    """A C3D file whose header declares no frames (written by ezc3d, its last frame set before
    its first) is refused at load, naming the file and the frame range."""
    import struct

    import ezc3d
    import numpy as np

    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [100.0]
    c["parameters"]["POINT"]["LABELS"]["value"] = ("a", "b")
    c["parameters"]["POINT"]["UNITS"]["value"] = ("mm",)
    c["data"]["points"] = np.ones((4, 2, 1))
    one = tmp_path / "one.c3d"
    c.write(str(one))
    raw = one.read_bytes()
    first = struct.unpack_from("<H", raw, 6)[0]
    empty = tmp_path / "empty.c3d"
    empty.write_bytes(raw[:8] + struct.pack("<H", first - 1) + raw[10:])
    assert read_c3d(one).frames == 1
    with pytest.raises(MocapError) as info:
        read_c3d(empty)
    assert str(info.value) == f"{empty}: the header declares no frames (first frame {first}, last frame {first - 1}), expected at least one frame to play"
