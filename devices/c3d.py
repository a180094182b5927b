"""Read marker trajectories from C3D files (via ezc3d) into metres.

Assumptions, checked on load (every failure is a :class:`MocapError` naming the file):

- the file is a C3D file written by an Intel or DEC processor; ezc3d cannot read
  SGI/MIPS (big-endian) files, so those are rejected with a message that says so;
- the header and the parameter section are walked here before ezc3d sees the
  file, so that a corrupt pointer, length or dimension gives an error rather than
  a crash or a hang inside ezc3d;
- a file cut in the middle of a frame is an error. A file that ends exactly on a
  frame boundary before the declared frame count (``Optotrak.c3d`` declares 1149
  frames and holds 29) is read with the frames it holds and logs a warning;
  ``MarkerClip.declared_frames`` keeps the declared count;
- an occluded sample is NaN (ezc3d writes NaN; a negative residual also counts).
"""

from __future__ import annotations

import logging
import math
import os
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ardoise.devices.mocap_errors import MocapError

log = logging.getLogger(__name__)

UNIT_TO_M = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}  # POINT:UNITS → [m] per unit
_INTEL, _DEC, _MIPS = 84, 85, 86  # processor byte of the parameter section header
_BLOCK = 512  # [byte] a C3D block
_HEAD = 510 * _BLOCK  # [byte] enough for the header and the largest parameter section
_TYPES = (-1, 1, 2, 4)  # parameter data types: char, byte, int16, float32


@dataclass(frozen=True, eq=False)
class MarkerClip:
    """Marker trajectories of one C3D file.

    ``positions_m[i, k]`` is marker ``names[k]`` at frame ``i`` [m], NaN where occluded.
    ``first_frame`` is 0-based (C3D header word 4 minus 1, as ezc3d reports it).
    """

    source: str
    rate_hz: float  # [Hz] point (video) frame rate
    first_frame: int
    names: tuple[str, ...]
    positions_m: NDArray[np.float64]  # (frames, markers, 3) [m], read-only
    units: str  # POINT:UNITS as written in the file, e.g. "mm" ("mm,cm" if mixed)
    declared_frames: int | None = None  # frames the header declares; None if unknown

    @property
    def frames(self) -> int:
        return int(self.positions_m.shape[0])

    @property
    def occluded_fraction(self) -> float:
        """Fraction of (frame, marker) samples with no position, in [0, 1]."""
        return float(np.isnan(self.positions_m).any(axis=2).mean()) if self.positions_m.size else 0.0

    def frame(self, i: int) -> NDArray[np.float64]:
        """Marker positions at frame ``i``, shape (markers, 3) [m]."""
        if not 0 <= i < self.frames:
            raise MocapError(f"{self.source}: frame {i} out of range, expected 0 <= frame < {self.frames}")
        return self.positions_m[i]

    def time_s(self, i: int) -> float:
        """Time of frame ``i`` from the first frame of the clip [s]."""
        return i / self.rate_hz

    def index(self, name: str) -> int:
        """Column of marker ``name``; the error lists the markers present."""
        try:
            return self.names.index(name)
        except ValueError:
            raise MocapError(f"{self.source}: no marker {name!r}; markers: {', '.join(self.names)}") from None


class _Layout(NamedTuple):
    """What the header and parameter section say about the data section."""

    points: int
    declared_frames: int | None
    whole_frames: int  # frames the file is long enough to hold


def _s8(b: int) -> int:
    return b - 256 if b > 127 else b


class _Param(NamedTuple):
    kind: int  # -1 char, 1 byte, 2 int16, 4 float32
    data: bytes


def _walk_parameters(raw: bytes, start: int, end: int, src: str) -> dict[tuple[str, str], _Param]:
    """Check every record lies in ``[start, end)`` and chains forward; return the parameters."""
    pos, groups, items = start + 4, {}, []
    while pos + 2 <= end:
        name_len, gid = abs(_s8(raw[pos])), _s8(raw[pos + 1])
        if name_len == 0:
            break
        where = f"{src}: parameter section, record at byte {pos}"
        if gid == 0:
            raise MocapError(f"{where}: group id 0, expected a non-zero id (file corrupt)")
        name = raw[pos + 2 : pos + 2 + name_len]
        if any(c < 0x20 or c == 0x7F for c in name):
            raise MocapError(f"{where}: name {name[:24]!r} holds control bytes (file corrupt)")
        label = name.decode("ascii", "replace").upper()
        p = pos + 2 + name_len
        if p + 4 > end:
            raise MocapError(f"{where}: runs past the parameter section end (byte {end})")
        (off,) = struct.unpack_from("<h", raw, p)
        if gid > 0:
            kind, ndims = _s8(raw[p + 2]), raw[p + 3]
            if kind not in _TYPES:
                raise MocapError(f"{where} ({label}): data type {kind}, expected one of {_TYPES}")
            if ndims > 7:
                raise MocapError(f"{where} ({label}): {ndims} dimensions, expected at most 7")
            q = p + 4 + ndims
            n = math.prod(raw[p + 4 : q]) * abs(kind)
            desc = q + n
            items.append((gid, label, _Param(kind, raw[q : q + n])))
        else:
            groups[-gid] = label
            desc = p + 2
        desc_len = raw[desc] if desc < end else 0
        if desc_len > 127:  # ezc3d reads it as a signed byte and crashes on a negative length
            raise MocapError(f"{where} ({label}): description length {desc_len}, expected at most 127")
        rec_end = desc + 1 + desc_len
        nxt = p + off
        if off != 0 and nxt <= pos:
            raise MocapError(f"{where} ({label}): offset {off} points backwards (file corrupt)")
        if rec_end > end or (off != 0 and rec_end > nxt):
            raise MocapError(f"{where} ({label}): its data (to byte {rec_end}) overruns the next record (byte {nxt if off else end}): file corrupt")
        if off == 0:
            break
        pos = nxt
    for gid, label, _ in items:
        if gid not in groups:
            raise MocapError(f"{src}: parameter {label} belongs to group {gid}, which is not defined (groups: {sorted(groups)}): file corrupt")
    return {(groups[gid], label): param for gid, label, param in items}


def _values(params: dict[tuple[str, str], _Param], key: str, dec: bool) -> list[float] | None:
    """The numbers of parameter ``GROUP:NAME``, or None when it is absent or text."""
    group, _, name = key.partition(":")
    p = params.get((group, name))
    if p is None or p.kind == -1:
        return None
    if p.kind in (1, 2):
        return [float(v) for v in struct.unpack(f"<{len(p.data) // p.kind}{'BH'[p.kind - 1]}", p.data)]
    return [_float(p.data, 4 * i, dec) for i in range(len(p.data) // 4)]


def _float(raw: bytes, at: int, dec: bool) -> float:
    """A 32-bit float: Intel IEEE, or DEC F-float (16-bit words swapped, value / 4)."""
    if dec:
        return struct.unpack("<f", raw[at + 2 : at + 4] + raw[at : at + 2])[0] / 4.0
    return struct.unpack_from("<f", raw, at)[0]


def _check_parameters(raw: bytes, params: dict[tuple[str, str], _Param], dec: bool, src: str) -> None:
    """Cross-check the counts ezc3d trusts (it crashes or hangs on some mismatches)."""
    points, analog_total = struct.unpack_from("<2H", raw, 2)
    per_channel = struct.unpack_from("<H", raw, 18)[0]
    rate = _float(raw, 20, dec)
    used = _values(params, "POINT:USED", dec)
    if not used or int(used[0]) != points:
        raise MocapError(f"{src}: POINT:USED is {used and int(used[0])}, expected the header's {points} markers (word 2): file corrupt")
    scale = _values(params, "POINT:SCALE", dec)
    if not scale or (scale[0] < 0.0) != (_float(raw, 12, dec) < 0.0):
        raise MocapError(f"{src}: POINT:SCALE is {scale and scale[0]}, the header's scale is {_float(raw, 12, dec):g}: expected the same sign (negative = float data)")
    channels = int((_values(params, "ANALOG:USED", dec) or [0.0])[0])
    if analog_total != channels * per_channel:
        raise MocapError(f"{src}: header declares {analog_total} analog samples per frame, expected ANALOG:USED ({channels}) x samples per channel ({per_channel}): file corrupt")
    for key in ("ANALOG:SCALE", "ANALOG:OFFSET"):
        found = len(_values(params, key, dec) or [])
        if channels and found < channels:
            raise MocapError(f"{src}: {key} has {found} values, expected one per analog channel ({channels}): file corrupt")
    analog_rate = _values(params, "ANALOG:RATE", dec)
    if channels and analog_rate and abs(analog_rate[0] - rate * per_channel) > 1e-3 * rate * per_channel + 1e-6:
        raise MocapError(f"{src}: ANALOG:RATE is {analog_rate[0]:g} Hz, expected the point rate ({rate:g} Hz) x {per_channel} samples per frame: file corrupt")


def _check_layout(raw: bytes, size: int, src: str) -> _Layout:
    """Validate header, parameter section and data size before handing the file to ezc3d.

    ``raw`` is the start of the file (at least ``_HEAD`` bytes, or all of it), ``size`` its length.
    """
    if size == 0:
        raise MocapError(f"{src}: empty file (0 bytes), expected a C3D file")
    if size < _BLOCK:
        raise MocapError(f"{src}: {size} bytes, too short for a C3D header (expected at least {_BLOCK})")
    if raw[1] != 0x50:
        raise MocapError(f"{src}: not a C3D file: header byte 2 is 0x{raw[1]:02X}, expected 0x50")
    pstart = (raw[0] - 1) * _BLOCK
    if raw[0] < 2 or pstart + 4 > size:
        raise MocapError(f"{src}: parameter block pointer is {raw[0]}, expected a block from 2 to {size // _BLOCK} (file of {size} bytes)")
    nblocks, proc = raw[pstart + 2], raw[pstart + 3]
    if proc == _MIPS:
        raise MocapError(f"{src}: SGI/MIPS (big-endian) C3D file; ezc3d reads only Intel and DEC files: convert it first (for example with the pure-Python `c3d` package)")
    if proc not in (_INTEL, _DEC):
        raise MocapError(f"{src}: processor type byte is {proc} at byte {pstart + 3}, expected {_INTEL} (Intel), {_DEC} (DEC) or {_MIPS} (SGI/MIPS)")
    pend = pstart + nblocks * _BLOCK
    if nblocks == 0 or pend > size:
        raise MocapError(f"{src}: parameter section of {nblocks} blocks from byte {pstart} does not fit in the file ({size} bytes): truncated or corrupt")
    _check_parameters(raw, _walk_parameters(raw, pstart, pend, src), proc == _DEC, src)
    points, analog, first, last = struct.unpack_from("<4H", raw, 2)
    data_block = struct.unpack_from("<H", raw, 16)[0]
    data_start = (data_block - 1) * _BLOCK
    if data_block * _BLOCK <= pend:
        raise MocapError(f"{src}: data section starts at block {data_block}, inside the parameter section (blocks {raw[0]} to {raw[0] + nblocks - 1}): file corrupt")
    if data_start > size:
        raise MocapError(f"{src}: data section starts at byte {data_start}, past the end of the file ({size} bytes): truncated")
    frame_bytes = (4 * points + analog) * (4 if _float(raw, 12, proc == _DEC) < 0.0 else 2)
    declared = None if last == 0xFFFF else max(last - first + 1, 0)
    if declared == 0:
        raise MocapError(f"{src}: the header declares no frames (first frame {first}, last frame {last}), expected at least one frame to play")
    whole, rest = divmod(size - data_start, frame_bytes) if frame_bytes else (0, 0)
    if declared and whole == 0:
        raise MocapError(f"{src}: truncated: the header declares {declared} frames from byte {data_start}, the file ends at byte {size} before the first frame")
    if declared is not None and whole < declared and rest:
        raise MocapError(
            f"{src}: truncated in frame {whole}: the header declares {declared} frames "
            f"of {frame_bytes} bytes from byte {data_start}, the file holds {whole} "
            f"whole frames and {rest} bytes of frame {whole}"
        )
    return _Layout(points, declared, whole)


def _labels(point: dict[str, Any], n: int, src: str) -> tuple[str, ...]:
    """POINT:LABELS, then LABELS2, LABELS3... (files with more than 255 markers)."""
    names = [str(s).strip() for s in point.get("LABELS", {}).get("value", [])]
    for i in range(2, 100):
        if f"LABELS{i}" not in point:
            break
        names += [str(s).strip() for s in point[f"LABELS{i}"]["value"]]
    if len(names) < n:
        raise MocapError(f"{src}: POINT:LABELS has {len(names)} names, expected one per marker ({n})")
    return tuple(names[:n])


def _unit_factors(point: dict[str, Any], n: int, src: str) -> tuple[NDArray[np.float64], str]:
    if "UNITS" not in point:
        raise MocapError(f"{src}: no POINT:UNITS parameter, expected one of {sorted(UNIT_TO_M)}")
    units = [str(u).strip() for u in point["UNITS"]["value"]]
    if len(units) not in (1, n):
        raise MocapError(f"{src}: POINT:UNITS has {len(units)} entries, expected 1 or one per marker ({n})")
    for k, u in enumerate(units):
        if u.lower() not in UNIT_TO_M:
            which = "" if len(units) == 1 else f" (marker {k})"
            raise MocapError(f"{src}: POINT:UNITS{which} is {u!r}, expected one of {sorted(UNIT_TO_M)}")
    factors = np.array([UNIT_TO_M[u.lower()] for u in units], dtype=float)
    return np.broadcast_to(factors, (n,)), ",".join(dict.fromkeys(units))


def read_c3d(path: str | Path) -> MarkerClip:
    """Read the 3-D points of a C3D file; positions in metres, occluded samples NaN."""
    src = str(path)
    try:
        with open(path, "rb") as f:
            raw, size = f.read(_HEAD), os.fstat(f.fileno()).st_size
    except FileNotFoundError:
        raise MocapError(f"{src}: no such file (expected a C3D file)") from None
    except OSError as exc:
        raise MocapError(f"{src}: cannot read: {exc}") from None
    layout = _check_layout(raw, size, src)
    try:
        import ezc3d  # optional (the devices extra): only reading a C3D file needs it
    except ImportError:
        raise MocapError(f"{src}: reading C3D files needs ezc3d, which is not installed: pip install 'ardoise[devices]'") from None
    try:
        c = ezc3d.c3d(src)
        pts = np.asarray(c["data"]["points"], dtype=float)
        residuals = np.asarray(c["data"]["meta_points"]["residuals"], dtype=float)
        point, rate = c["parameters"]["POINT"], float(c["header"]["points"]["frame_rate"])
        first_frame = int(c["header"]["points"]["first_frame"])
    except Exception as exc:  # ezc3d raises RuntimeError, OSError, ValueError, IndexError...
        raise MocapError(f"{src}: ezc3d could not read it: {type(exc).__name__}: {exc}") from None
    n_markers, n_frames = pts.shape[1], pts.shape[2]
    if n_frames == 0:
        raise MocapError(f"{src}: no frames (the header declares {layout.declared_frames}), expected at least one frame to play")
    if n_markers != layout.points:
        raise MocapError(f"{src}: header declares {layout.points} markers, ezc3d read {n_markers}")
    declared, whole = layout.declared_frames, layout.whole_frames
    expected = whole if declared is None else min(declared, whole)
    if n_frames != expected and not (declared is None and n_frames <= expected):
        raise MocapError(f"{src}: ezc3d read {n_frames} frames, expected {expected} (header declares {declared}, the file holds {whole} whole frames)")
    if declared is not None and n_frames < declared:
        log.warning("%s: header declares %d frames, the file ends after %d whole frames: read %d", src, declared, n_frames, n_frames)
    if not (math.isfinite(rate) and rate > 0.0):
        raise MocapError(f"{src}: point frame rate is {rate} Hz, expected a positive number")
    names = _labels(point, n_markers, src)
    factors, units = _unit_factors(point, n_markers, src)
    positions = np.ascontiguousarray(pts[:3].transpose(2, 1, 0)) * factors[None, :, None]
    if residuals.shape == (1, n_markers, n_frames):
        positions[residuals[0].T < 0.0] = np.nan
    positions.setflags(write=False)
    return MarkerClip(src, rate, first_frame, names, positions, units, declared)
