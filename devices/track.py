"""Recorded 6-DOF input tracks: a CSV of device axes over time.

```
time_s,tx,ty,tz,rx,ry,rz,buttons
0.0,0.6,-0.4,-0.2,0,0,0,0
1.5,0.2,0.0,0.0,0,0,0,0
```

Axes are normalised to [-1, 1] (a full deflection of a SpaceMouse); a value
holds until the next row (sample and hold). ``buttons`` is optional.
"""

from __future__ import annotations

import bisect
import csv
import math
from dataclasses import dataclass
from pathlib import Path

from ardoise.errors import SpecError

COLUMNS = ("time_s", "tx", "ty", "tz", "rx", "ry", "rz")


@dataclass(frozen=True)
class TrackRow:
    time_s: float
    translation: tuple[float, float, float]
    rotation: tuple[float, float, float]
    buttons: int = 0


class Track:
    def __init__(self, rows: list[TrackRow], source: str = "") -> None:
        if not rows:
            raise SpecError(f"{source}: empty track, expected at least one row")
        self.rows = rows
        self.source = source
        self._times = [r.time_s for r in rows]

    @property
    def duration_s(self) -> float:
        return self._times[-1]

    def at(self, time_s: float) -> TrackRow:
        """The row in force at ``time_s`` (the last one at or before it)."""
        i = bisect.bisect_right(self._times, time_s) - 1
        return self.rows[max(i, 0)]

    @classmethod
    def load(cls, path: str | Path) -> Track:
        p = Path(path)
        try:
            text = p.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise SpecError(f"{p}: no such track file (expected a CSV with columns {','.join(COLUMNS)}[,buttons])") from None
        reader = csv.reader(text.splitlines())
        header = next(reader, None)
        if header is None or tuple(h.strip() for h in header[:7]) != COLUMNS:
            raise SpecError(f"{p}:1: expected header {','.join(COLUMNS)}[,buttons], got {','.join(header or [])!r}")
        has_buttons = len(header) > 7
        rows: list[TrackRow] = []
        for lineno, cells in enumerate(reader, start=2):
            if not cells or not "".join(cells).strip():
                continue
            want = 8 if has_buttons else 7
            if len(cells) != want:
                raise SpecError(f"{p}:{lineno}: expected {want} values, got {len(cells)}")
            try:
                values = [float(c) for c in cells[:7]]
                buttons = int(cells[7]) if has_buttons else 0
            except ValueError as exc:
                raise SpecError(f"{p}:{lineno}: expected numbers, got {cells!r} ({exc})") from None
            if not all(math.isfinite(v) for v in values):
                raise SpecError(f"{p}:{lineno}: expected finite values, got {cells!r}")
            if any(abs(v) > 1.0 for v in values[1:]):
                raise SpecError(f"{p}:{lineno}: axes must be in [-1, 1], got {values[1:]}")
            if rows and values[0] < rows[-1].time_s:
                raise SpecError(f"{p}:{lineno}: time_s must not decrease, got {values[0]} after {rows[-1].time_s}")
            rows.append(TrackRow(values[0], tuple(values[1:4]), tuple(values[4:7]), buttons))
        return cls(rows, str(p))
