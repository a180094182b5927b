"""The golden recording replays bit for bit, three times in a row.

    recording (trap, 80 ticks) ──inputs, control, ledger──▶ sim + agents (processes) ──▶ new recording == old
"""

from __future__ import annotations

from pathlib import Path

from ..integration.conftest import cli

GOLDEN = Path(__file__).parent / "golden" / "trap-80.mcap"


def test_golden_recording_verifies_three_times(tmp_path: Path) -> None:
    """`ardoise replay --verify --times 3` re-simulates the golden run three times, identical each time."""
    p = cli("replay", str(GOLDEN), "--verify", "--times", "3", "--out", str(tmp_path))
    assert p.returncode == 0, p.stdout + p.stderr
    lines = [l for l in p.stdout.splitlines() if l.startswith("replay ")]
    assert len(lines) == 3
    assert all("identical" in l and "byte for byte" in l for l in lines)
