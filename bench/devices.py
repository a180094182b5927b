"""Device bridges under load: latency from device event to applied contribution, and drops.

Two streams, each through a real run (sim, an agent reading the device, the bridge and
recorder as processes, realtime mode):

* a 1 kHz SpaceMouse-like stream from a fake spacenavd (real byte format);
* a 120 Hz stream of 50 labeled markers and a rigid body from a fake Motive
  (NatNet 4.1 over UDP loopback).

For every latched sample: event sent → bridge reception → latched at a tick
boundary (recorded ``diag/latency``) → the operator's contribution for that
tick applied (the ledger of the next ``tick`` messages). Drops are events sent
that never reached the recording. Target: latency at most two ticks, no drops.

Run: ``python bench/devices.py`` (add ``--seconds`` / ``--tick-hz``).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ardoise.bus.mcapfile import read  # noqa: E402
from ardoise.bus.process import leave  # noqa: E402
from tests.integration.conftest import start_in_thread, write_launch  # noqa: E402


def pace(rate_hz: float, count: int, send) -> list[int]:  # type: ignore[no-untyped-def]
    """Call ``send(i)`` ``count`` times at ``rate_hz`` (busy-waiting the last 200 µs); returns send times."""
    period = 1e9 / rate_hz
    start = time.monotonic_ns()
    sent = []
    for i in range(count):
        due = start + int(i * period)
        while True:
            left = due - time.monotonic_ns()
            if left <= 0:
                break
            if left > 300_000:
                time.sleep((left - 200_000) / 1e9)
        sent.append(time.monotonic_ns())
        send(i)
    return sent


def percentile(values: list[float], q: float) -> float:
    s = sorted(values)
    return s[min(len(s) - 1, int(round(q * (len(s) - 1))))]


def analyse(rec: Path, device: str, topic: str, input_topic: str, sent_ns: list[int], tick_hz: float) -> dict:
    r = read(rec)
    period_ns = 1e9 / tick_hz
    samples = [json.loads(x.payload) for x in r.topic(topic)]
    by_seq = {s["seq"]: s for s in samples}
    latency = {json.loads(x.payload)["seq"]: json.loads(x.payload) for x in r.topic(f"diag/latency/{device}")}
    applied_at: dict[int, int] = {}
    for x in r.topic("tick"):
        t = json.loads(x.payload)
        for agent, tick in t["applied"]:
            if agent == "operator":
                applied_at.setdefault(tick, t["tick"])
    e2e_ms, ticks = [], []
    for x in r.topic(input_topic):
        inp = json.loads(x.payload)
        sample = inp.get("sample") or inp.get("frame")
        seq, t = sample["seq"], inp["tick"]
        if seq not in latency or t not in applied_at or seq - 1 >= len(sent_ns):
            continue
        latched_ns = by_seq[seq]["received_ns"] + latency[seq]["latency_ns"]
        # the contribution of tick t is applied when tick applied_at[t] opens, one period per tick after the latch
        applied_ns = latched_ns + (applied_at[t] - t) * period_ns
        e2e_ms.append((applied_ns - sent_ns[seq - 1]) / 1e6)
        ticks.append((applied_ns - sent_ns[seq - 1]) / period_ns)
    return {
        "sent": len(sent_ns),
        "recorded": len(samples),
        "drops": len(sent_ns) - len(samples),
        "latched": len(e2e_ms),
        "latency_ms_median": statistics.median(e2e_ms) if e2e_ms else None,
        "latency_ms_p99": percentile(e2e_ms, 0.99) if e2e_ms else None,
        "latency_ticks_median": statistics.median(ticks) if ticks else None,
        "latency_ticks_p99": percentile(ticks, 0.99) if ticks else None,
    }


FOLLOW = '''
from ardoise.agents.base import Contribution
from ardoise.bus import keys
from ardoise.bus import messages as m


class Follow:
    """Moves the leading body toward a motion-capture rigid body (what a mocap-driven agent does)."""

    def __init__(self, device: str = "mocap"):
        self.input = keys.MOCAP_INPUT(device)
        self.reads = (self.input,)
        self.writes = (keys.LEADER_MOTION,)

    def step(self, snapshot):
        if self.input not in snapshot:
            return Contribution()
        p = snapshot[self.input].frame.points.get("rb1")
        if p is None:
            return Contribution()
        return Contribution({keys.LEADER_MOTION: m.Motion(translation=p.position)})
'''


def launch_text(name: str, tick_hz: float, ticks: int, device: str) -> str:
    kind = "operator" if device == "spacemouse" else "'bench_agents:Follow'"
    return (
        f"run: {name}\nmode: realtime\ntick_hz: {tick_hz}\nmax_ticks: {ticks}\nstop_on_goal: false\nscene: scene.yaml\n"
        f"agents:\n  - {{name: operator, kind: {kind}, params: {{device: {device}}}}}\n"
        f"devices:\n  - {{name: {device}, {'kind: spacenav, socket: SOCK' if device == 'spacemouse' else 'kind: natnet, port: PORT, server: SERVER'}}}\n"
    )


def wait_ticking(run) -> None:  # type: ignore[no-untyped-def]
    from tests.integration.test_devices import TickWatch

    watch = TickWatch(run.endpoint, run.run_id)
    watch.wait(2)
    watch.close()


def spacemouse(tmp: Path, tick_hz: float, seconds: float) -> dict:
    from tests.fakes.spacenavd import FakeSpacenavd

    sock = tmp / "spnav.sock"
    events = int(1000 * seconds)
    text = launch_text("bench-sm", tick_hz, int(tick_hz * (seconds + 2)), "spacemouse").replace("SOCK", str(sock))
    path = write_launch(tmp / "sm", text)
    rec = tmp / "sm.mcap"
    with FakeSpacenavd(sock, version=1) as daemon:
        run = start_in_thread(path, tmp / "runs", rec)
        daemon.wait_for_clients(1, timeout_s=60)
        wait_ticking(run)
        sent = pace(1000.0, events, lambda i: daemon.send_motion(100 + i % 200, 0, 0, 0, 0, 0, 1))
        result = run.join()
    if result.code != 0:
        raise RuntimeError(f"spacemouse run failed: {result.failures}")
    return analyse(rec, "spacemouse", "device/spacemouse/sample", "input/spacemouse", sent, tick_hz)


def mocap(tmp: Path, tick_hz: float, seconds: float) -> dict:
    import socket

    from ardoise.devices.natnet import Frame, LabeledMarker, RigidBody
    from tests.fakes.natnet_server import FakeMotive

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    frames = int(120 * seconds)
    with FakeMotive() as motive:
        text = launch_text("bench-mocap", tick_hz, int(tick_hz * (seconds + 2)), "mocap")
        text = text.replace("PORT", str(port)).replace("SERVER", f'"127.0.0.1:{motive.command_port}"')
        path = write_launch(tmp / "mc", text, files={"bench_agents.py": FOLLOW})
        rec = tmp / "mc.mcap"
        run = start_in_thread(path, tmp / "runs", rec)
        motive.wait_connected(timeout_s=60)
        wait_ticking(run)

        def send(i: int) -> None:
            markers = tuple(LabeledMarker(id=k, position_m=(0.01 * k, 0.001 * i, 1.0)) for k in range(50))
            motive.send_frame(Frame(frame_number=i + 1, timestamp_s=i / 120, rigid_bodies=(RigidBody(1, (0.0, 0.0, 1.0), (0.0, 0.0, 0.0, 1.0)),), labeled_markers=markers))

        sent = pace(120.0, frames, send)
        result = run.join()
    if result.code != 0:
        raise RuntimeError(f"mocap run failed: {result.failures}")
    return analyse(rec, "mocap", "device/mocap/frame", "input/mocap/frame", sent, tick_hz)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--seconds", type=float, default=3.0)
    p.add_argument("--tick-hz", type=float, default=200.0)
    args = p.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix="ardoise-bench-devices-"))
    period_ms = 1000 / args.tick_hz
    sm = spacemouse(tmp, args.tick_hz, args.seconds)
    print(f"1 kHz SpaceMouse (fake spacenavd), realtime at {args.tick_hz:g} Hz (tick {period_ms:.1f} ms):")
    print(f"  events sent {sm['sent']}, recorded {sm['recorded']}, drops {sm['drops']}, latched {sm['latched']}")
    print(f"  event -> applied contribution: median {sm['latency_ms_median']:.2f} ms ({sm['latency_ticks_median']:.2f} ticks), p99 {sm['latency_ms_p99']:.2f} ms ({sm['latency_ticks_p99']:.2f} ticks)")
    mc = mocap(tmp, args.tick_hz, args.seconds)
    print("120 Hz mocap, 50 markers + 1 rigid body (fake Motive, NatNet 4.1):")
    print(f"  frames sent {mc['sent']}, recorded {mc['recorded']}, drops {mc['drops']}, latched {mc['latched']}")
    print(
        f"  frame -> applied contribution (an agent following rigid body 1): median {mc['latency_ms_median']:.2f} ms "
        f"({mc['latency_ticks_median']:.2f} ticks), p99 {mc['latency_ms_p99']:.2f} ms ({mc['latency_ticks_p99']:.2f} ticks)"
    )
    print(json.dumps({"spacemouse": sm, "mocap": mc, "tick_hz": args.tick_hz}))
    return 0


if __name__ == "__main__":
    leave(main())  # zenoh's native threads must not outlive finalisation (bus/process.py)
