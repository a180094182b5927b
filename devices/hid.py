"""SpaceMouse over raw HID, for when no spacenavd runs: the decoding pyspacemouse does.

Input reports, as pyspacemouse's ``DeviceSpec`` tables read them (byte 0 is the
report id, values are int16 little-endian, about +-350 at full deflection):

* report 1, 7 bytes: x y z; report 2, 7 bytes: rx ry rz (SpaceNavigator,
  SpaceMouse Pro/Compact: every movement sends both, one after the other);
* report 1, 13 bytes: x y z rx ry rz at once (SpaceMouse Wireless, Enterprise,
  Universal Receiver);
* report 3: button bits, little-endian from byte 1 (button n = bit n % 8 of
  byte 1 + n // 8). For the two-button models this is pyspacemouse's order;
  for the many-button models pyspacemouse renames bits, we keep the bit number.

Each axis is ``sign * value / 350`` (pyspacemouse's ``axis_scale``), then, unlike
pyspacemouse, clipped to [-1, 1]. The default signs are pyspacemouse's
(+x, -y, -z, -rx, -ry, +rz: its y, z, pitch and roll are flipped); pass
``RAW_SIGNS`` for the device's own HID convention. Axes hold their value until
the next report that carries them (sample and hold).
"""

from __future__ import annotations

import os
import struct
import time
from collections.abc import Callable, Collection, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any, Protocol

from ardoise.devices.device_errors import DeviceUnavailable, ProtocolError
from ardoise.errors import SpecError

AXIS_SCALE = 350.0  # [counts] for a normalised deflection of 1
PYSPACEMOUSE_SIGNS = (1, -1, -1, -1, -1, 1)
RAW_SIGNS = (1, 1, 1, 1, 1, 1)
VENDOR_3DCONNEXION, VENDOR_LOGITECH = 0x256F, 0x046D
# 3Dconnexion products sold under Logitech's vendor id (spacenavd src/dev.c devid_list).
LOGITECH_3DCONNEXION = frozenset({0xC603, 0xC605, 0xC606, 0xC621, 0xC623, 0xC625, 0xC626, 0xC627, 0xC628, 0xC629, 0xC62B, 0xC640})
Axes = tuple[float, float, float, float, float, float]


class HidDevice(Protocol):
    """hidapi's ``hid.device`` as far as we use it."""

    def read(self, size: int, timeout_ms: int = 0) -> list[int] | bytes: ...


@dataclass(frozen=True)
class HidSample:
    """The device state after one report."""

    axes: Axes  # (x, y, z, rx, ry, rz) in [-1, 1]
    buttons: frozenset[int]  # held down
    pressed: tuple[int, ...]  # went down with this report
    released: tuple[int, ...]  # went up with this report
    report_id: int
    received_ns: int  # [ns] clock_ns() when the report was read


class HidSpaceMouse:
    """Decode the reports of ``device``; ``read(timeout_ms)`` returns a HidSample or None."""

    def __init__(
        self,
        device: HidDevice,
        signs: Sequence[int] = PYSPACEMOUSE_SIGNS,
        axis_scale: float = AXIS_SCALE,
        ignore_reports: Collection[int] = (),
        clock_ns: Callable[[], int] = time.monotonic_ns,
        report_size: int = 64,
    ) -> None:
        if len(signs) != 6 or any(s not in (-1, 1) for s in signs):
            raise ValueError(f"signs must be six values of +1 or -1, got {tuple(signs)}")
        if not axis_scale > 0:
            raise ValueError(f"axis_scale must be > 0 counts, got {axis_scale}")
        self._device, self._signs, self._scale = device, tuple(signs), float(axis_scale)
        self._ignore, self._clock_ns, self._size = frozenset(ignore_reports), clock_ns, report_size
        self._axes: list[float] = [0.0] * 6
        self._buttons: frozenset[int] = frozenset()

    def __enter__(self) -> HidSpaceMouse:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        self.close()

    def close(self) -> None:
        close = getattr(self._device, "close", None)
        if close is not None:
            close()

    @property
    def axes(self) -> Axes:
        a = self._axes
        return (a[0], a[1], a[2], a[3], a[4], a[5])

    @property
    def buttons(self) -> frozenset[int]:
        return self._buttons

    def read(self, timeout_ms: int = 0) -> HidSample | None:
        """Read one report; None if none came (hidapi: 0 ms polls a non-blocking device)."""
        report = self._device.read(self._size, timeout_ms)
        if not report:
            return None
        return self.decode(report)

    def decode(self, report: bytes | Sequence[int]) -> HidSample:
        """Apply one input report to the state; ProtocolError if it is truncated or unknown."""
        data = bytes(report)
        if not data:
            raise ProtocolError("empty HID report; expected a report id and its payload")
        rid, n = data[0], len(data)
        before = self._buttons
        if rid == 1 and (n == 7 or n >= 13):
            self._set_axes(0, struct.unpack_from("<6h" if n >= 13 else "<3h", data, 1))
        elif rid == 1:
            raise ProtocolError(f"HID report 1 has {n} bytes ({data.hex(' ')}); expected 7 (x y z) or 13 (x y z rx ry rz)")
        elif rid == 2:
            if n < 7:
                raise ProtocolError(f"HID report 2 has {n} bytes ({data.hex(' ')}); expected 7 (rx ry rz)")
            self._set_axes(3, struct.unpack_from("<3h", data, 1))
        elif rid == 3:
            if n < 2:
                raise ProtocolError("HID report 3 has 1 byte; expected at least 2 (id, button bits)")
            bits = int.from_bytes(data[1:], "little")
            self._buttons = frozenset(i for i in range(bits.bit_length()) if bits >> i & 1)
        elif rid not in self._ignore:
            raise ProtocolError(f"unknown HID report id {rid} ({n} bytes: {data.hex(' ')}); expected 1 (translation), 2 (rotation) or 3 (buttons)")
        return HidSample(
            axes=self.axes, buttons=self._buttons, pressed=tuple(sorted(self._buttons - before)), released=tuple(sorted(before - self._buttons)), report_id=rid, received_ns=self._clock_ns()
        )

    def _set_axes(self, first: int, counts: tuple[int, ...]) -> None:
        for i, count in enumerate(counts, start=first):
            value = self._signs[i] * count / self._scale
            self._axes[i] = min(1.0, max(-1.0, value)) + 0.0  # + 0.0 turns -0.0 into 0.0


def _is_3dconnexion(info: dict[str, Any]) -> bool:
    vendor, product = info.get("vendor_id"), info.get("product_id")
    return vendor == VENDOR_3DCONNEXION or (vendor == VENDOR_LOGITECH and product in LOGITECH_3DCONNEXION) or "3dconnexion" in str(info.get("manufacturer_string") or "").lower()


def open_hid(vendor_id: int | None = None, product_id: int | None = None, **kwargs: Any) -> HidSpaceMouse:
    """Open the first 3Dconnexion HID device with hidapi (``pip install hidapi``).

    Without ids, 3Dconnexion means vendor 0x256f, or vendor 0x046d (Logitech)
    with one of the 3Dconnexion product ids, as spacenavd matches them: plain
    0x046d would also match Logitech mice and keyboards. ``kwargs`` go to
    :class:`HidSpaceMouse`. The device is set non-blocking.
    """
    try:
        import hid  # type: ignore[import-not-found]  # optional (the devices extra): only a live HID SpaceMouse needs hidapi
    except ImportError as exc:
        raise DeviceUnavailable("hidapi is not installed: pip install 'ardoise[devices]' (Debian: apt install libhidapi-hidraw0), or run spacenavd and use SpnavClient") from exc
    if not hasattr(hid, "device") or not hasattr(hid, "enumerate"):
        raise DeviceUnavailable(f"the 'hid' module at {getattr(hid, '__file__', '?')} is not hidapi's (no hid.device / hid.enumerate): pip uninstall hid; pip install hidapi")
    every = list(hid.enumerate())
    if vendor_id is None and product_id is None:
        found = [d for d in every if _is_3dconnexion(d)]
        wanted = "a 3Dconnexion device (vendor 0x256f, or 0x046d with a 3Dconnexion product)"
    else:
        found = [d for d in every if vendor_id in (None, d.get("vendor_id")) and product_id in (None, d.get("product_id"))]
        wanted = f"vendor {'any' if vendor_id is None else hex(vendor_id)}, product {'any' if product_id is None else hex(product_id)}"
    if not found:
        raise DeviceUnavailable(f"no HID device found for {wanted} among {len(every)} HID devices: is it plugged in, or held by spacenavd (then use SpnavClient)?")
    info = found[0]
    device = hid.device()
    try:
        device.open_path(info["path"])
    except OSError as exc:
        raise DeviceUnavailable(
            f"found {info.get('product_string') or 'a device'} "
            f"({info.get('vendor_id', 0):04x}:{info.get('product_id', 0):04x}) at {info['path']!r} but "
            f"cannot open it: {exc} (permissions on /dev/hidraw*? add a udev rule)"
        ) from exc
    device.set_nonblocking(1)
    return HidSpaceMouse(device, **kwargs)


@dataclass(frozen=True)
class RecordedReport:
    time_s: float | None  # [s] as recorded, if the line had a timestamp
    data: bytes
    line: int


class RecordedHid:
    """A fake ``hid.device`` replaying reports from a text file, one per line.

    ``[time_s] 01 5e 01 00 00 00 00``: hex bytes separated by spaces, with an
    optional leading timestamp in seconds, written with a decimal point. Blank
    lines and ``#`` comments are skipped. ``read`` returns the next report (cut
    to ``size`` bytes, as hidapi does) or ``[]`` once the file is exhausted, and
    never waits; ``clock_ns`` gives the timestamp of the report last read, to
    pass as ``HidSpaceMouse(clock_ns=...)`` for deterministic replay.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self.reports = tuple(self._parse(self.path.read_text()))
        self._next = 0

    def _parse(self, text: str) -> list[RecordedReport]:
        reports = []
        for number, raw in enumerate(text.splitlines(), start=1):
            tokens = raw.split("#", 1)[0].split()
            if not tokens:
                continue
            stamp = None
            if "." in tokens[0]:
                try:
                    stamp = float(tokens.pop(0))
                except ValueError:
                    raise SpecError(f"{self.path}:{number}: expected a timestamp in seconds, got {tokens[0]!r}") from None
            bad = [t for t in tokens if len(t) != 2 or any(ch not in "0123456789abcdefABCDEF" for ch in t)]
            if bad or not tokens:
                raise SpecError(f"{self.path}:{number}: expected hex bytes like '01 5e 01', got {bad[0] if bad else 'nothing after the timestamp'!r}")
            reports.append(RecordedReport(stamp, bytes.fromhex("".join(tokens)), number))
        return reports

    @property
    def next_time_s(self) -> float | None:
        """[s] timestamp of the next report to read (None: no timestamp, or none left)."""
        return None if self.exhausted else self.reports[self._next].time_s

    @property
    def exhausted(self) -> bool:
        return self._next >= len(self.reports)

    def read(self, size: int, timeout_ms: int = 0) -> list[int]:
        if self.exhausted:
            return []
        report = self.reports[self._next]
        self._next += 1
        return list(report.data[:size])

    def clock_ns(self) -> int:
        """[ns] timestamp of the report last read (0 if it had none)."""
        stamp = self.reports[self._next - 1].time_s if self._next else None
        return round((stamp or 0.0) * 1e9)

    def close(self) -> None:
        """Nothing to release; present because hid.device has it."""
