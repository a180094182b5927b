"""Replay a recording: re-simulate and verify it, or republish it.

``verify`` re-runs the sim and every agent as processes, the sim fed with the
recording's external inputs (device samples latched, control changes) and its
ledger (which contribution was applied at which tick), records the new run,
and compares both recordings message by message (``verify.py``).
"""

from __future__ import annotations

import time
from pathlib import Path

import msgspec

from ardoise.bus import codec, keys
from ardoise.bus.blackboard import Bus
from ardoise.bus.mcapfile import RecordingError, read
from ardoise.bus.session import BusConfig
from ardoise.launch import launcher
from ardoise.recordings.verify import Verdict, compare
from ardoise.sim.schedule import schedule_of
from ardoise.spec import launch as launchfile


def verify(path: Path, out_dir: Path, quiet: bool = True, view: bool = False) -> tuple[Verdict, Path, launcher.LaunchResult]:
    recorded = read(path)
    schedule_of(recorded)  # fail early, with a clear message, on a recording that cannot be replayed
    try:
        original = launchfile.from_json(recorded.run["launch_json"])
    except (KeyError, msgspec.DecodeError) as exc:
        raise RecordingError(f"{path}: no usable launch description in its metadata ({exc})") from None
    launch = msgspec.structs.replace(original, run_id=launchfile.new_run_id(original.spec.run + "-replay"))
    out = out_dir / f"{launch.run_id}.mcap"
    result = launcher.run(launch, out_dir, recording=out, replay=path, quiet=quiet, view=view)
    if result.code != 0:
        raise RecordingError(f"replay run failed ({result.code}): {'; '.join(result.failures) or 'see its log'}")
    return compare(recorded, read(out)), out, result


def verify_cli(path: Path, out_dir: Path, times: int = 1, view: bool = False) -> int:
    for i in range(times):
        verdict, out, result = verify(path, out_dir, quiet=True, view=view)
        if not verdict.ok:
            print(f"replay {i + 1}/{times}: MISMATCH, {verdict.compared} messages identical before it")
            print(str(verdict.mismatch))
            print(f"replayed recording: {out}")
            return 1
        print(f"replay {i + 1}/{times}: identical: {verdict.compared} messages over {verdict.ticks} ticks, byte for byte ({out})")
    return 0


def play(path: Path, speed: float = 1.0, connect: list[str] | None = None, listen: list[str] | None = None, wait_s: float = 5.0) -> int:
    """Republish every recorded message under its original run id, paced by sim time."""
    rec = read(path)
    run_id = rec.run.get("run_id", "replay")
    conf = BusConfig(mode="peer", listen=listen or ["tcp/127.0.0.1:0"], connect=connect or [])
    records = sorted(rec.records, key=lambda r: r.log_time_ns)
    with Bus(conf, run_id, "player") as bus:
        probe = bus.publisher(keys.TICK)
        end = time.monotonic() + wait_s
        while not probe.matching_status.matching and time.monotonic() < end:
            time.sleep(0.01)  # wait, with a deadline, for someone to listen
        start = time.monotonic()
        t0 = records[0].log_time_ns if records else 0
        for r in records:
            if speed > 0:
                due = start + (r.log_time_ns - t0) / 1e9 / speed
                delay = due - time.monotonic()
                if delay > 0:
                    time.sleep(delay)  # pacing to sim time
            bus.put_raw(keys.lookup(r.topic), r.payload)
    print(f"played {len(records)} messages of run {run_id}")
    return 0


__all__ = ["verify", "verify_cli", "play", "codec"]
