"""The FMU benchmark runs end to end on a short horizon and prints its table (no timing asserted).

bench/fmu.py --quick ──▶ the test FMU in process, through its worker, and in two short lockstep runs
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_quick_fmu_bench_prints_its_table(tmp_path: Path) -> None:
    """`bench/fmu.py --quick` exits 0, prints the in-process and worker rows and the run loop, and writes its JSON."""
    figures = tmp_path / "fmu.json"
    p = subprocess.run(
        [sys.executable, str(ROOT / "bench" / "fmu.py"), "--quick", "--json", str(figures)],
        capture_output=True,
        text=True,
        timeout=240,
        cwd=tmp_path,
        check=False,
        env={**os.environ, "TMPDIR": str(tmp_path)},
    )
    assert p.returncode == 0, p.stdout + p.stderr
    for row in ("in process (fmpy doStep)", "worker process (sim's path)", "worker - in process", "without FMU", "with the FMU"):
        assert row in p.stdout
    data = json.loads(figures.read_text())
    assert data["ticks"] == 500 and data["worker_us"]["median"] > 0 and set(data["run_loop_us_per_tick"]) == {"without", "with"}
