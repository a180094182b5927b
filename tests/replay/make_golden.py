"""Regenerate the golden recording: `python -m tests.replay.make_golden`.

A short run of the trap scenario (80 ticks, lockstep). Regenerate it only when a
change of behaviour is intended, and say so in the commit.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

GOLDEN = Path(__file__).parent / "golden" / "trap-80.mcap"


def main() -> int:
    GOLDEN.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        return subprocess.call(
            [sys.executable, "-m", "ardoise.cli", "run", "trap", "--max-ticks", "80", "--out", tmp, "--record", str(GOLDEN), "--quiet", "--no-report"]
        )


if __name__ == "__main__":
    sys.exit(main())
