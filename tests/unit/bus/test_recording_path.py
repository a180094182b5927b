"""A directory or a missing file where a recording is expected: one line naming the path and the .mcap file expected, exit 2.

::

    ardoise info|repair|report|physics-report|replay|view  DIR or NONE.mcap ──recording_path──▶ "ardoise: error: PATH: ..." (stderr), 2
"""

from __future__ import annotations

from pathlib import Path

import pytest

from ardoise.bus.mcapfile import RecordingError, read, recording_path, scan
from ardoise.cli import main
from ardoise.recordings.repair import repair

COMMANDS = [
    ["info"],
    ["info", "--json"],
    ["repair"],
    ["repair", "--force"],
    ["report"],
    ["physics-report"],
    ["replay", "--verify"],
    ["replay", "--play"],
    ["view"],
    ["view", "--rrd", "out.rrd"],
]


def is_dir(p: Path) -> str:
    return f"{p}: is a directory (expected an .mcap file written by ardoise)"


def missing(p: Path) -> str:
    return f"{p}: no such recording (expected an .mcap file written by ardoise)"


@pytest.mark.parametrize("argv", COMMANDS, ids=" ".join)
@pytest.mark.parametrize("what", ["directory", "missing"])
def test_every_command_refuses_a_path_that_is_not_a_recording(argv: list[str], what: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The error is the one line, on stderr, with the path; nothing is written beside it."""
    path = tmp_path / "runs" if what == "directory" else tmp_path / "none.mcap"
    if what == "directory":
        path.mkdir()
    assert main([argv[0], str(path), *argv[1:]]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert err == f"ardoise: error: {is_dir(path) if what == 'directory' else missing(path)}\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == (["runs"] if what == "directory" else [])


def test_physics_report_names_the_first_path_that_is_not_a_recording(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "a").mkdir()
    assert main(["physics-report", str(tmp_path / "none.mcap"), str(tmp_path / "a")]) == 2
    assert capsys.readouterr().err == f"ardoise: error: {missing(tmp_path / 'none.mcap')}\n"


@pytest.mark.parametrize("call", [recording_path, read, scan, repair], ids=lambda f: f.__name__)
def test_the_library_says_the_same(call, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """recording_path is the one check: read, scan and repair raise its RecordingError."""
    with pytest.raises(RecordingError) as exc:
        call(tmp_path)
    assert str(exc.value) == is_dir(tmp_path)
    with pytest.raises(RecordingError) as exc:
        call(tmp_path / "none.mcap")
    assert str(exc.value) == missing(tmp_path / "none.mcap")


def test_a_recording_passes(tmp_path: Path) -> None:
    path = tmp_path / "r.mcap"
    path.write_bytes(b"")
    assert recording_path(str(path)) == path
