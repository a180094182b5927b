"""Recorded 6-DOF input tracks: CSV loading, sample and hold, and errors with line numbers."""

from __future__ import annotations

from pathlib import Path

import pytest

from ardoise.devices.track import Track, TrackRow
from ardoise.errors import SpecError

SCENARIOS = Path(__file__).resolve().parents[3] / "scenarios"
HEADER = "time_s,tx,ty,tz,rx,ry,rz,buttons\n"
GOOD = HEADER + "0.0,0.5,0,0,0,0,0,1\n\n1.0,-1,0.25,0,0,0,0.5,0\n2.5, 0 ,0,0,0,0,0,2\n"


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "track.csv"
    path.write_text(text)
    return path


def error_of(tmp_path: Path, text: str) -> tuple[str, Path]:
    path = write(tmp_path, text)
    with pytest.raises(SpecError) as info:
        Track.load(path)
    return str(info.value), path


def test_loads_rows(tmp_path: Path) -> None:
    """A good CSV gives one row per line (blank lines skipped), axes as triples, buttons as ints."""
    track = Track.load(write(tmp_path, GOOD))
    assert track.rows == [
        TrackRow(0.0, (0.5, 0.0, 0.0), (0.0, 0.0, 0.0), 1),
        TrackRow(1.0, (-1.0, 0.25, 0.0), (0.0, 0.0, 0.5), 0),
        TrackRow(2.5, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 2),
    ]
    assert track.duration_s == 2.5


def test_buttons_column_is_optional(tmp_path: Path) -> None:
    """Without a buttons column every row has buttons 0."""
    track = Track.load(write(tmp_path, "time_s,tx,ty,tz,rx,ry,rz\n0,0.1,0,0,0,0,0\n"))
    assert track.rows == [TrackRow(0.0, (0.1, 0.0, 0.0), (0.0, 0.0, 0.0), 0)]


@pytest.mark.parametrize(("time_s", "expected"), [(-1.0, 0.0), (0.0, 0.0), (0.99, 0.0), (1.0, 1.0), (2.0, 1.0), (2.5, 2.5), (100.0, 2.5)])
def test_at_samples_and_holds(tmp_path: Path, time_s: float, expected: float) -> None:
    """at(t) is the last row at or before t; before the first row, the first row."""
    assert Track.load(write(tmp_path, GOOD)).at(time_s).time_s == expected


def test_bad_header(tmp_path: Path) -> None:
    """A header other than time_s,tx,ty,tz,rx,ry,rz[,buttons] is refused at line 1."""
    message, path = error_of(tmp_path, "time,tx,ty,tz,rx,ry,rz\n0,0,0,0,0,0,0\n")
    assert message == f"{path}:1: expected header time_s,tx,ty,tz,rx,ry,rz[,buttons], got 'time,tx,ty,tz,rx,ry,rz'"


def test_wrong_column_count(tmp_path: Path) -> None:
    """A row with a value missing is refused at its line, with both counts."""
    message, path = error_of(tmp_path, HEADER + "0,0,0,0,0,0,0,0\n1,0,0,0,0,0,0\n")
    assert message == f"{path}:3: expected 8 values, got 7"


def test_non_number(tmp_path: Path) -> None:
    """A cell that is not a number is refused at its line, quoting the row."""
    message, path = error_of(tmp_path, HEADER + "0,abc,0,0,0,0,0,0\n")
    assert message.startswith(f"{path}:2: expected numbers, got ['0', 'abc', '0', '0', '0', '0', '0', '0']")
    assert "could not convert string to float: 'abc'" in message


def test_non_finite(tmp_path: Path) -> None:
    """nan or inf is refused at its line."""
    message, path = error_of(tmp_path, HEADER + "0,0,0,0,0,0,0,0\ninf,0,0,0,0,0,0,0\n")
    assert message == f"{path}:3: expected finite values, got ['inf', '0', '0', '0', '0', '0', '0', '0']"


def test_axis_outside_unit_range(tmp_path: Path) -> None:
    """An axis beyond [-1, 1] is refused at its line, listing the axes."""
    message, path = error_of(tmp_path, HEADER + "0,0,0,0,0,-1.5,0,0\n")
    assert message == f"{path}:2: axes must be in [-1, 1], got [0.0, 0.0, 0.0, 0.0, -1.5, 0.0]"


def test_decreasing_time(tmp_path: Path) -> None:
    """A time earlier than the row before is refused at its line."""
    message, path = error_of(tmp_path, HEADER + "1,0,0,0,0,0,0,0\n0.5,0,0,0,0,0,0,0\n")
    assert message == f"{path}:3: time_s must not decrease, got 0.5 after 1.0"


def test_repeated_time_is_allowed(tmp_path: Path) -> None:
    """Two rows at the same time are accepted; the later one holds from then on."""
    track = Track.load(write(tmp_path, HEADER + "0,0,0,0,0,0,0,0\n0,1,0,0,0,0,0,0\n"))
    assert track.at(0.0).translation == (1.0, 0.0, 0.0)


def test_missing_file(tmp_path: Path) -> None:
    """A track file that does not exist is named, with the columns expected."""
    path = tmp_path / "none.csv"
    with pytest.raises(SpecError) as info:
        Track.load(path)
    assert str(info.value) == f"{path}: no such track file (expected a CSV with columns time_s,tx,ty,tz,rx,ry,rz[,buttons])"


def test_empty_track(tmp_path: Path) -> None:
    """A header without rows is refused as an empty track."""
    message, path = error_of(tmp_path, HEADER)
    assert message == f"{path}: empty track, expected at least one row"


def test_empty_file(tmp_path: Path) -> None:
    """An empty file is refused at line 1 for its missing header."""
    message, path = error_of(tmp_path, "")
    assert message == f"{path}:1: expected header time_s,tx,ty,tz,rx,ry,rz[,buttons], got ''"


def test_trap_operator_track_loads() -> None:
    """scenarios/trap/operator.csv loads and holds its first row from t = 0."""
    track = Track.load(SCENARIOS / "trap" / "operator.csv")
    assert track.rows[0].time_s == 0.0 and track.duration_s > 0.0
    assert all(abs(v) <= 1.0 for r in track.rows for v in r.translation + r.rotation)
