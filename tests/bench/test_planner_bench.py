"""The planner benchmark runs end to end on a short horizon and prints its tables (no timing asserted).

bench/planner.py --quick ──launcher──▶ sim + recorder + agents (processes), 3 seeds ──▶ tables, JSON
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_quick_planner_bench_prints_its_tables(tmp_path: Path) -> None:
    """`bench/planner.py --quick --scenarios trap` exits 0, prints both tables and writes its JSON."""
    figures = tmp_path / "planner.json"
    p = subprocess.run(
        [sys.executable, str(ROOT / "bench" / "planner.py"), "--quick", "--scenarios", "trap", "--json", str(figures), "--out", str(tmp_path / "runs")],
        capture_output=True,
        text=True,
        timeout=240,
        cwd=tmp_path,
        check=False,
    )
    assert p.returncode == 0, p.stdout + p.stderr
    assert "wall med [s]" in p.stdout and "start-up [s]" in p.stdout
    assert "median [ms]" in p.stdout and "repulsion" in p.stdout and "attraction" in p.stdout
    rows = json.loads(figures.read_text())
    assert [(r["scenario"], r["operator"], r["seeds"]) for r in rows] == [("trap", "without", 3)]
    assert [a["agent"] for a in rows[0]["agents"]] == ["repulsion", "attraction"]
    assert all(a["snapshots"] > 0 for a in rows[0]["agents"])
