"""The golden recordings: this processor's replays bit for bit, three times in a row; every
other processor's replays here to the same messages, its floats within 1e-5.

    recording (trap, 80 ticks) ──inputs, control, ledger──▶ sim + agents (processes) ──▶ new recording == old
"""

from __future__ import annotations

import math
from pathlib import Path

import msgspec
import pytest

from ardoise.bus import keys
from ardoise.bus.mcapfile import read
from ardoise.recordings.process import cpu

from ..integration.conftest import cli
from .make_golden import FOLDER, golden_path

GOLDENS = sorted(FOLDER.glob("trap-80.*.mcap"))


def test_there_is_a_golden_recording_for_this_processor() -> None:
    """A processor type without one: `python -m tests.replay.make_golden` makes it (and says so in the commit)."""
    assert golden_path().exists(), f"no golden recording for this processor ({cpu()!r}): run python -m tests.replay.make_golden; there are {[p.name for p in GOLDENS]}"
    assert read(golden_path()).run["cpu"] == cpu()


def test_golden_recording_verifies_three_times(tmp_path: Path) -> None:
    """`ardoise replay --verify --times 3` re-simulates this processor's golden run three times, identical each time."""
    p = cli("replay", str(golden_path()), "--verify", "--times", "3", "--out", str(tmp_path))
    assert p.returncode == 0, p.stdout + p.stderr
    lines = [line for line in p.stdout.splitlines() if line.startswith("replay ")]
    assert len(lines) == 3
    assert all("identical" in line and "byte for byte" in line for line in lines)


def _close(a: object, b: object) -> bool:
    """Equal, floats within 1e-5 (relative, or absolute near zero): another processor's kernels
    differ in the last bits, and 80 ticks of feedback grow that to ~1e-8 m in the poses and ~3e-6 in the agents' requests here."""
    if isinstance(a, float) and isinstance(b, float):
        return math.isclose(a, b, rel_tol=1e-5, abs_tol=1e-5)
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_close(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_close(x, y) for x, y in zip(a, b))
    return a == b


@pytest.mark.parametrize("golden", [g for g in GOLDENS if g != golden_path()], ids=lambda g: g.name)
def test_another_processors_golden_replays_to_the_same_run(golden: Path, tmp_path: Path) -> None:
    """Replayed here, a golden recorded on another processor gives the same messages on every
    deterministic channel, tick by tick, with floats within 1e-5 (replay says why they differ)."""
    p = cli("replay", str(golden), "--verify", "--out", str(tmp_path))
    replayed = sorted(tmp_path.glob("*.mcap"))
    assert replayed, p.stdout + p.stderr
    if p.returncode != 0:
        assert "processor: recorded with" in p.stdout, p.stdout

    def channels(path: Path) -> dict[str, list[tuple[int, object]]]:
        out: dict[str, list[tuple[int, object]]] = {}
        for r in read(path).records:
            if keys.lookup(r.topic).deterministic:
                out.setdefault(r.topic, []).append((r.log_time_ns, msgspec.json.decode(r.payload)))
        return out

    a, b = channels(golden), channels(replayed[-1])
    assert a.keys() == b.keys()
    for topic in a:
        assert [t for t, _ in a[topic]] == [t for t, _ in b[topic]], topic
        assert all(_close(x, y) for (_, x), (_, y) in zip(a[topic], b[topic])), topic
