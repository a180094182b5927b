"""`pip install .` is enough for the main job; an optional capability that is not installed
says, in one line, which extra installs it.

    ardoise (core install: no rerun-sdk, fmpy, textual, cryptography, ezc3d, hidapi, pandas)
      run trap ──▶ outcome, recording, report          view / panel / certs / --view ──▶ one line, exit 2

The optional packages are made absent by a ``sitecustomize`` on the children's path that
maps them to None in ``sys.modules`` (what Python does for a module that is not installed).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from ardoise.errors import EXTRAS

from .conftest import TRAP, cli

BLOCK = "import sys\nfor name in {names!r}:\n    sys.modules[name] = None  # as if not installed\n"


@pytest.fixture
def core_only(tmp_path: Path) -> dict[str, str]:
    folder = tmp_path / "site"
    folder.mkdir()
    (folder / "sitecustomize.py").write_text(BLOCK.format(names=sorted(EXTRAS)))
    return {"PYTHONPATH": str(folder)}


def test_the_main_job_runs_on_the_core_install(tmp_path: Path, core_only: dict[str, str]) -> None:
    """A run, its recording and its report need none of the optional packages."""
    p = cli("run", str(TRAP / "launch.yaml"), "--max-ticks", "40", "--out", str(tmp_path / "runs"), env=core_only)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "report.png" in p.stdout and ".mcap" in p.stdout


@pytest.mark.parametrize(
    ("args", "line"),
    [
        (("view", "{rec}", "--rrd", "{tmp}/x.rrd"), "ardoise: error: ardoise view needs rerun-sdk, which is not installed: pip install 'ardoise[view]'"),
        (("panel", "--run", "r", "--connect", "tcp/127.0.0.1:1"), "ardoise: error: ardoise panel needs textual, which is not installed: pip install 'ardoise[panel]'"),
        (("certs", str(TRAP / "launch.yaml"), "--out", "{tmp}/certs"), "ardoise: error: ardoise certs needs cryptography, which is not installed: pip install 'ardoise[multihost]'"),
        (("run", str(TRAP / "launch.yaml"), "--view", "--out", "{tmp}/runs"), "ardoise: error: --view (the live Rerun view) needs rerun-sdk, which is not installed: pip install 'ardoise[view]'"),
    ],
    ids=["view", "panel", "certs", "run --view"],
)
def test_a_missing_extra_is_one_line_naming_it(tmp_path: Path, core_only: dict[str, str], args: tuple[str, ...], line: str) -> None:
    rec = tmp_path / "r.mcap"
    rec.write_bytes(b"")
    p = cli(*(a.format(rec=rec, tmp=tmp_path) for a in args), env=core_only)
    assert p.returncode == 2, p.stdout + p.stderr
    assert p.stderr.strip().splitlines() == [line]
