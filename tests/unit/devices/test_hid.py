"""HID path: recorded SpaceMouse reports through HidSpaceMouse, and open_hid without hardware.

spacemouse_reports.txt ──RecordedHid.read──▶ HidSpaceMouse.read ──▶ HidSample
"""

from __future__ import annotations

import sys
import types
from pathlib import Path
from typing import Any

import pytest

from ardoise.devices.device_errors import DeviceUnavailable, ProtocolError
from ardoise.devices.hid import RAW_SIGNS, HidSample, HidSpaceMouse, RecordedHid, open_hid
from ardoise.errors import SpecError

REPORTS = Path(__file__).resolve().parents[2] / "fakes" / "spacemouse_reports.txt"


def replay(path: Path, **kwargs: Any) -> list[HidSample]:
    recording = RecordedHid(path)
    mouse = HidSpaceMouse(recording, clock_ns=recording.clock_ns, **kwargs)
    samples = []
    while (sample := mouse.read()) is not None:
        samples.append(sample)
    return samples


def recorded(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "reports.txt"
    path.write_text(text)
    return path


class Silent:
    """A device that never has a report."""

    def read(self, size: int, timeout_ms: int = 0) -> list[int]:
        return []


def decode_error(report: str) -> str:
    with pytest.raises(ProtocolError) as info:
        HidSpaceMouse(Silent()).decode(bytes.fromhex(report))
    return str(info.value)


def test_recorded_push_along_x_reaches_full_scale() -> None:
    """The recorded push saturates x at 350 counts = 1.0 and returns to rest."""
    samples = replay(REPORTS)
    xs = [s.axes[0] for s in samples if s.report_id == 1]
    assert xs[:4] == pytest.approx([80 / 350, 190 / 350, 310 / 350, 1.0])
    assert samples[15].axes == (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def test_recorded_twist_uses_pyspacemouse_signs() -> None:
    """rz keeps the HID sign (yaw +1) while y, z, rx, ry are flipped, as in pyspacemouse."""
    samples = replay(REPORTS)
    deepest = min(samples, key=lambda s: s.axes[5])
    assert deepest.axes[5] == pytest.approx(-330 / 350)
    assert deepest.axes[3] == pytest.approx(-6 / 350) and deepest.axes[4] == pytest.approx(4 / 350)
    assert deepest.axes[2] == pytest.approx(-3 / 350)  # z comes from the report 1 before it


def test_raw_signs_keep_the_hid_convention() -> None:
    """With RAW_SIGNS the axes are the report values / 350, signs untouched."""
    deepest = min(replay(REPORTS, signs=RAW_SIGNS), key=lambda s: s.axes[5])
    assert deepest.axes[2:] == pytest.approx((3 / 350, 6 / 350, -4 / 350, -330 / 350))


def test_recorded_buttons_press_and_release() -> None:
    """Report 3 bit 0 then bit 1: presses and releases come out once each."""
    buttons = [s for s in replay(REPORTS) if s.report_id == 3]
    assert [(s.pressed, s.released, s.buttons) for s in buttons] == [((0,), (), frozenset({0})), ((), (0,), frozenset()), ((1,), (), frozenset({1})), ((), (1,), frozenset())]


def test_timestamps_feed_received_ns() -> None:
    """RecordedHid.clock_ns gives the recorded time of the report last read."""
    samples = replay(REPORTS)
    assert samples[0].received_ns == 0 and samples[2].received_ns == 8_000_000
    assert samples[-1].received_ns == 464_000_000


def test_combined_13_byte_report_carries_six_axes(tmp_path: Path) -> None:
    """A 13-byte report 1 (SpaceMouse Wireless) sets all six axes at once."""
    path = recorded(tmp_path, "01 5e 01 a2 fe af 00 00 00 51 ff 10 27\n")
    (sample,) = replay(path)
    assert sample.axes == pytest.approx((1.0, 1.0, -0.5, 0.0, 0.5, 1.0))


def test_split_7_byte_reports_hold_the_other_half(tmp_path: Path) -> None:
    """Report 1 sets x y z, report 2 sets rx ry rz; each keeps the other's values."""
    path = recorded(tmp_path, "01 af 00 00 00 00 00\n02 00 00 00 00 af 00\n01 00 00 00 00 00 00\n")
    samples = replay(path, signs=RAW_SIGNS)
    assert [s.axes for s in samples] == [(0.5, 0, 0, 0, 0, 0), (0.5, 0, 0, 0, 0, 0.5), (0, 0, 0, 0, 0, 0.5)]


def test_values_beyond_full_scale_are_clipped(tmp_path: Path) -> None:
    """Counts past +-350 (devices reach about 500) clip to +-1 instead of exceeding it."""
    (sample,) = replay(recorded(tmp_path, "01 f4 01 0c fe ff 7f\n"), signs=RAW_SIGNS)
    assert sample.axes[:3] == (1.0, -1.0, 1.0)


def test_truncated_report_1_is_rejected() -> None:
    """A report 1 of 5 bytes names its length, its bytes and the two layouts."""
    assert decode_error("015e010000") == ("HID report 1 has 5 bytes (01 5e 01 00 00); expected 7 (x y z) or 13 (x y z rx ry rz)")


def test_truncated_report_2_and_3_are_rejected() -> None:
    """Report 2 needs 7 bytes and report 3 at least 2."""
    assert decode_error("020000") == "HID report 2 has 3 bytes (02 00 00); expected 7 (rx ry rz)"
    assert decode_error("03") == "HID report 3 has 1 byte; expected at least 2 (id, button bits)"


def test_unknown_report_is_rejected_unless_ignored() -> None:
    """Report 0x17 is rejected with the ids expected, or skipped when listed in ignore_reports."""
    assert decode_error("1764") == ("unknown HID report id 23 (2 bytes: 17 64); expected 1 (translation), 2 (rotation) or 3 (buttons)")
    mouse = HidSpaceMouse(Silent(), ignore_reports={0x17})
    assert mouse.decode(b"\x17\x64").axes == (0.0,) * 6


def test_recording_with_bad_hex_names_the_line(tmp_path: Path) -> None:
    """A bad token in a recording is a SpecError with file, line and token."""
    path = recorded(tmp_path, "# comment\n0.000 01 00 00\n0.008 01 zz 00\n")
    with pytest.raises(SpecError) as info:
        RecordedHid(path)
    assert str(info.value) == f"{path}:3: expected hex bytes like '01 5e 01', got 'zz'"


def test_recorded_read_cuts_to_size_like_hidapi(tmp_path: Path) -> None:
    """read(size) returns at most size bytes, then [] when the recording is exhausted."""
    recording = RecordedHid(recorded(tmp_path, "01 5e 01 00 00 00 00\n"))
    assert recording.read(3) == [1, 0x5E, 1]
    assert recording.read(64) == [] and recording.exhausted


def test_open_hid_without_hidapi(monkeypatch: pytest.MonkeyPatch) -> None:
    """No hidapi module: DeviceUnavailable says what to install."""
    monkeypatch.setitem(sys.modules, "hid", None)  # makes `import hid` raise ImportError
    with pytest.raises(DeviceUnavailable) as info:
        open_hid()
    assert str(info.value).startswith("hidapi is not installed: pip install 'ardoise[devices]'")


class FakeHidDevice:
    def __init__(self) -> None:
        self.opened: bytes | None = None
        self.nonblocking = 0

    def open_path(self, path: bytes) -> None:
        self.opened = path

    def set_nonblocking(self, flag: int) -> None:
        self.nonblocking = flag

    def read(self, size: int, timeout_ms: int = 0) -> list[int]:
        return [3, 1, 0]


def fake_hidapi(monkeypatch: pytest.MonkeyPatch, devices: list[dict[str, Any]]) -> types.ModuleType:
    module = types.ModuleType("hid")
    module.enumerate = lambda: devices  # type: ignore[attr-defined]
    module.device = FakeHidDevice  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "hid", module)
    return module


def test_open_hid_with_no_3dconnexion_device(monkeypatch: pytest.MonkeyPatch) -> None:
    """A Logitech mouse (046d:c077) is not taken for a SpaceMouse."""
    fake_hidapi(monkeypatch, [{"vendor_id": 0x046D, "product_id": 0xC077, "path": b"/dev/hidraw0"}])
    with pytest.raises(DeviceUnavailable) as info:
        open_hid()
    assert str(info.value) == (
        "no HID device found for a 3Dconnexion device (vendor 0x256f, or 0x046d with a 3Dconnexion product) among 1 HID devices: is it plugged in, or held by spacenavd (then use SpnavClient)?"
    )


def test_open_hid_opens_the_first_3dconnexion_device(monkeypatch: pytest.MonkeyPatch) -> None:
    """The SpaceNavigator entry is opened by path, set non-blocking, and decodes reports."""
    fake_hidapi(monkeypatch, [{"vendor_id": 0x046D, "product_id": 0xC077, "path": b"/dev/hidraw0"}, {"vendor_id": 0x046D, "product_id": 0xC626, "path": b"/dev/hidraw3"}])
    with open_hid() as mouse:
        device = mouse._device
        sample = mouse.read()
    assert isinstance(device, FakeHidDevice) and device.opened == b"/dev/hidraw3" and device.nonblocking == 1
    assert sample is not None and sample.pressed == (0,)
