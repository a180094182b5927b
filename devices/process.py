"""The device process: replays a recorded input track onto the bus.

In lockstep it answers each tick t with the sample in force at sim time t·dt
(one sample per tick, ``seq = t``); the master waits for it and latches it at
t+1. In realtime it publishes at the track's own timing against the wall
clock, and the master latches the latest sample at each tick boundary.
"""

from __future__ import annotations

import threading
import time

from ardoise.bus import keys
from ardoise.bus import messages as m
from ardoise.bus.blackboard import Bus
from ardoise.devices.track import Track


class TrackDevice:
    def __init__(self, bus: Bus, name: str, track: Track, lockstep: bool, dt_ns: int) -> None:
        self.bus, self.name, self.track, self.lockstep, self.dt_ns = bus, name, track, lockstep, dt_ns
        self.key = keys.DEVICE(name)
        self._done = threading.Event()
        self._last_tick = -1
        self._lock = threading.Lock()

    def _sample(self, seq: int, tick: int, time_ns: int) -> m.DeviceSample:
        row = self.track.at(time_ns / 1e9)
        return m.DeviceSample(
            tick=tick, device=self.name, seq=seq, device_time_ns=time_ns,
            translation=row.translation, rotation=row.rotation, buttons=row.buttons,
        )

    def _on_tick(self, key: keys.Key, tick: m.Tick, writer: str) -> None:
        with self._lock:
            if tick.tick <= self._last_tick:
                return
            self._last_tick = tick.tick
        if tick.stop:
            self._done.set()
            return
        if self.lockstep:
            self.bus.put(self.key, self._sample(tick.tick, tick.tick, tick.sim_time_ns), express=True)

    def run(self) -> int:
        self.bus.subscribe(keys.TICK, self._on_tick)
        self.bus.declare_alive()
        if self.lockstep:
            self._done.wait()
            return 0
        start = time.monotonic_ns()
        seq = 0
        for row in self.track.rows:
            due = start + int(row.time_s * 1e9)
            while not self._done.is_set() and time.monotonic_ns() < due:
                self._done.wait(max(0.0, (due - time.monotonic_ns()) / 1e9))
            if self._done.is_set():
                return 0
            seq += 1
            self.bus.put(self.key, self._sample(seq, max(self._last_tick, 0), int(row.time_s * 1e9)), express=True)
        self._done.wait()
        return 0


def main(argv: list[str] | None = None) -> int:
    import logging
    import sys

    from ardoise.bus import launch as launchfile
    from ardoise.bus import process
    from ardoise.errors import ArdoiseError

    p = process.parser("ardoise device", "a device bridge: replays an input track")
    p.add_argument("name")
    args = p.parse_args(argv)
    process.setup_logging(args.log_level)
    log = logging.getLogger("ardoise.device")
    launch = process.read_launch(args.launch_json)
    entry = next((d for d in launch.spec.devices if d.name == args.name), None)
    if entry is None:
        log.error("no device %r in %s", args.name, launch.source)
        return 2
    try:
        track = Track.load(entry.file)
    except ArdoiseError as exc:
        log.error("%s", exc)
        return 2
    dt_ns = round(1e9 / launch.spec.tick_hz)
    with Bus(process.bus_from_args(args), launch.run_id, entry.name) as bus:
        dev = TrackDevice(bus, entry.name, track, launchfile.device_lockstep(launch.spec, entry), dt_ns)
        process.on_signals(dev._done.set)
        return dev.run()


if __name__ == "__main__":
    import sys

    sys.exit(main())
