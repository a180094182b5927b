"""Regenerate this processor's golden recording: `python -m tests.replay.make_golden`.

A short run of the trap scenario (80 ticks, lockstep), named after the processor it was
recorded on (``golden/trap-80.<processor>.mcap``): floating-point kernels differ between
processor types, so a run replays bit for bit on its own type. Regenerate one only when a
change of behaviour is intended, and say so in the commit.
"""

from __future__ import annotations

import re
import subprocess
import sys
import tempfile
from pathlib import Path

from ardoise.recordings.process import cpu

FOLDER = Path(__file__).parent / "golden"


def slug(processor: str) -> str:
    """``Intel(R) Xeon(R) Processor`` -> ``intel-r-xeon-r-processor``."""
    return re.sub(r"[^a-z0-9]+", "-", processor.lower()).strip("-")


def golden_path(processor: str | None = None) -> Path:
    return FOLDER / f"trap-80.{slug(processor or cpu())}.mcap"


def main() -> int:
    FOLDER.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        return subprocess.call([sys.executable, "-m", "ardoise.cli", "run", "trap", "--max-ticks", "80", "--out", tmp, "--record", str(golden_path()), "--quiet", "--no-report"])


if __name__ == "__main__":
    sys.exit(main())
