"""The lockstep benchmark runs briefly, dora-rs row included, and prints its table in its fixed format (no timing asserted).

bench/lockstep.py --agents 6 --ticks 200 ──▶ raw, raw+codec, dora (`dora run`), ardoise off / rec ──▶ rows `N=6 off|rec … ratio_raw=… ratio_dora=…`
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _bench():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location("bench_lockstep", ROOT / "bench" / "lockstep.py")
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


lockstep = _bench()


def _run(tmp_path: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, str(ROOT / "bench" / "lockstep.py"), "--out", str(tmp_path / "runs"), *args],
        capture_output=True,
        text=True,
        timeout=240,
        cwd=tmp_path,
        check=False,
        env={**os.environ, "TMPDIR": str(tmp_path)},
    )


def test_lockstep_bench_with_dora_prints_its_rows(tmp_path: Path) -> None:
    """With dora installed, `bench/lockstep.py --agents 6 --ticks 200` exits 0 and prints `N=6 off` and `N=6 rec` with figures for every system and both ratios."""
    missing = lockstep.dora_missing()
    if missing is not None:
        pytest.skip(f"dora cannot run: {missing}")
    p = _run(tmp_path, "--agents", "6", "--ticks", "200")
    assert p.returncode == 0, p.stdout + p.stderr
    rows = {(m[1], m[2]): m for m in lockstep.ROW.finditer(p.stdout)}
    assert set(rows) == {("6", "off"), ("6", "rec")}, p.stdout
    rec = rows[("6", "rec")]
    assert rec[0].startswith("N=6 rec ") and "ratio_raw=" in rec[0] and "ratio_dora=" in rec[0]
    assert all(float(rec[i]) > 0 for i in range(3, 10)), rec[0]  # raw, raw+codec, dora, ardoise, the three ratios
    data = json.loads(p.stdout.strip().splitlines()[-1])
    assert data[0]["agents"] == 6 and data[0]["dora"] > 0 and data[0]["ratio_dora_recording"] > 0 and data[0]["dora_skipped"] is None


def test_lockstep_bench_no_dora_prints_ratio_dora_na(tmp_path: Path) -> None:
    """`--no-dora` leaves dora out: the rows carry `dora=n/a` and `ratio_dora=n/a` and the header says why."""
    p = _run(tmp_path, "--no-dora", "--agents", "1", "--ticks", "100")
    assert p.returncode == 0, p.stdout + p.stderr
    assert "dora: skipped (--no-dora), ratio_dora=n/a" in p.stdout
    rows = list(lockstep.ROW.finditer(p.stdout))
    assert [(m[1], m[2], m[5], m[9]) for m in rows] == [("1", "off", "n/a", "n/a"), ("1", "rec", "n/a", "n/a")], p.stdout


def test_committed_dora_dataflow_is_the_benchs() -> None:
    """bench/dora_lockstep/dataflow.yml (for running by hand) is what the bench writes for N=6, 3000 ticks."""
    assert (ROOT / "bench" / "dora_lockstep" / "dataflow.yml").read_text() == lockstep.dora_dataflow(6, 3000)
