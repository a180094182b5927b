"""A foreign client sends on every key of a lockstep run, a realtime run and a replay.

    sim ◀──▶ agents, device, recorder          (sealed with the run's key: bus/seal.py)
     ▲
     └── intruder (tests/fakes/intruder.py): copies of real messages, forgeries from wrong
         writers, out-of-window ticks, journals, seqs and contributions, garbage, a flood

Lockstep and replay: the recording's deterministic channels equal an undisturbed run's byte
for byte, the outcome is the same, ``replay --verify`` passes and every rejection is recorded.
Realtime: the run completes with every tick recorded. No run hangs.
"""

from __future__ import annotations

import json
import threading
from pathlib import Path

import msgspec
import pytest

from ardoise.bus import keys
from ardoise.bus.mcapfile import read
from ardoise.bus.session import BusConfig, free_port
from ardoise.launch import launcher
from ardoise.launch.load import load as load_launch
from ardoise.recordings.verify import compare
from ardoise.spec import launch as launchfile

from ..fakes.intruder import Intruder
from .conftest import cli, scenario_variant

AGENTS = ["repulsion", "attraction", "operator"]
DEVICES = ["spacemouse"]
WRITERS = ["sim", "recorder", "launcher", *AGENTS, *DEVICES]


def every_key_name() -> list[str]:
    names = [k.name for k in keys.KEYS]
    owners = [*AGENTS, *DEVICES, "sim", "recorder"]
    names += [f.pattern.format(o) for f in keys.FAMILIES for o in owners]
    return names


def run_attacked(launch: launchfile.Launch, out: Path, recording: Path, replay: Path | None = None, attack: bool = True) -> tuple[launcher.LaunchResult, int]:
    """Run ``launch`` (or replay ``replay``) on a known endpoint while an intruder attacks it."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    launch = msgspec.structs.replace(launch, spec=msgspec.structs.replace(launch.spec, bus=BusConfig(listen=[endpoint])))
    result: list[launcher.LaunchResult] = []
    t = threading.Thread(target=lambda: result.append(launcher.run(launch, out, recording=recording, replay=replay, quiet=True)), daemon=True)
    t.start()
    sent = 0
    if attack:
        intruder = None
        for _ in range(600):  # the sim listens once its process is up: connect when it does
            if not t.is_alive():
                break
            try:
                intruder = Intruder(endpoint, launch.run_id)
                break
            except Exception:
                threading.Event().wait(0.05)
        assert intruder is not None, "the intruder could not connect"
        try:
            assert intruder.wait_tick(10, 120), "the run never reached tick 10"
            intruder.garbage(every_key_name(), WRITERS)
            intruder.forgeries(AGENTS, DEVICES)
            intruder.flood(500)
            rounds = 0
            while t.is_alive() and rounds < 40:  # keep re-publishing what it hears until the run ends
                intruder.copies()
                rounds += 1
                t.join(0.05)
        finally:
            sent = intruder.sent
            intruder.close()
    t.join(240)
    assert not t.is_alive(), "the run hung"
    return result[0], sent


def deterministic(path: Path) -> list[tuple[str, int, bytes]]:
    return [(r.topic, r.log_time_ns, r.payload) for r in read(path).records if keys.lookup(r.topic).deterministic]


def rejections(path: Path) -> list[dict]:
    return [json.loads(r.payload) for r in read(path).records if r.topic.startswith("diag/rejected/")]


@pytest.fixture(scope="module")
def trap(tmp_path_factory: pytest.TempPathFactory) -> tuple[launchfile.Launch, Path]:
    """The trap scenario for 600 ticks (goal or not), and its undisturbed recording."""
    tmp = tmp_path_factory.mktemp("trap")
    launch = load_launch(scenario_variant(tmp, "trap", max_ticks=600, stop_on_goal=False))
    rec = tmp / "clean.mcap"
    result, _ = run_attacked(launch, tmp / "runs", rec, attack=False)
    assert result.code == 0, result.failures
    return launch, rec


def test_lockstep_under_foreign_traffic_records_the_undisturbed_bytes(trap: tuple[launchfile.Launch, Path], tmp_path: Path) -> None:
    """Every deterministic channel equals the undisturbed run's, the outcome too, replay --verify passes,
    and each process recorded what it refused, naming the unauthenticated writer."""
    launch, clean = trap
    rec = tmp_path / "attacked.mcap"
    result, sent = run_attacked(msgspec.structs.replace(launch, run_id=launchfile.new_run_id("trap")), tmp_path / "runs", rec)
    assert result.code == 0, result.failures
    assert sent > 2000
    assert deterministic(rec) == deterministic(clean)
    assert read(rec).topic("run/outcome")[0].payload == read(clean).topic("run/outcome")[0].payload
    verdict = compare(read(clean), read(rec))
    assert verdict.ok, str(verdict.mismatch)
    rejected = rejections(rec)
    by = {r["by"] for r in rejected}
    counts = {b: sum(1 for r in rejected if r["by"] == b) for b in sorted(by)}
    print(f"intruder sent {sent} messages; {len(deterministic(rec))} deterministic messages equal the undisturbed run's; rejections recorded: {counts}")
    assert {"sim", "recorder", *AGENTS, *DEVICES} <= by, by
    texts = " | ".join(f"{r['by']}: {r['key']} from {r['writer']}: {r['expected']} / {r['got']}" for r in rejected)
    assert "sim (unauthenticated)" in texts  # forged ticks, journals, state
    assert "recorder (unauthenticated)" in texts  # forged acknowledgements
    assert "an old copy" in texts  # re-published ticks, refused by agents and the device
    assert "a copy" in texts  # re-published state, kept out of the deterministic channels
    p = cli("replay", str(rec), "--verify", "--out", str(tmp_path / "replays"))
    assert p.returncode == 0, p.stdout + p.stderr
    assert "identical" in p.stdout


def test_replay_under_foreign_traffic_reproduces_the_recording(trap: tuple[launchfile.Launch, Path], tmp_path: Path) -> None:
    """A replay attacked the same way still re-simulates the recording byte for byte, to its last tick."""
    launch, clean = trap
    original = launchfile.from_json(read(clean).run["launch_json"])
    replay_launch = msgspec.structs.replace(original, run_id=launchfile.new_run_id("trap-replay"))
    out = tmp_path / "replayed.mcap"
    result, _ = run_attacked(replay_launch, tmp_path / "runs", out, replay=clean)
    assert result.code == 0, result.failures
    verdict = compare(read(clean), read(out))
    assert verdict.ok, str(verdict.mismatch)
    assert {r["by"] for r in rejections(out)} >= {"sim", "recorder"}


def test_realtime_under_foreign_traffic_loses_no_tick(tmp_path: Path) -> None:
    """A realtime run under the same traffic ends on its own, complete: every tick recorded once."""
    launch = load_launch(scenario_variant(tmp_path, "trap", max_ticks=400, stop_on_goal=False, mode="realtime", tick_hz=100))
    rec = tmp_path / "rt.mcap"
    result, _ = run_attacked(launch, tmp_path / "runs", rec)
    assert result.code == 0, result.failures
    r = read(rec)
    ticks = [json.loads(x.payload)["tick"] for x in r.topic("tick")]
    assert ticks == list(range(401))
    assert r.summary.get("complete") == "true" and r.complete
    assert {x["by"] for x in rejections(rec)} >= {"sim", "recorder", *AGENTS}
