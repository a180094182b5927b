"""``ardoise view --run <id> --connect <endpoint>``: watch a live run in Rerun.

The bus callback never blocks and never logs to Rerun: it keeps the latest payload of
each key (a conflating buffer, one slot per key, so bounded by the number of keys) and
counts what it overwrote. A worker thread takes the buffer at most ``hz`` times per wall
second and logs it through :class:`~ardoise.recordings.view.SceneView`, so intermediate
poses are dropped rather than queued, and the run is never slowed down by the view.

Sinks: an ``.rrd`` file (``--rrd``) and/or a Rerun viewer (``--spawn``) started by this
process, listening on 127.0.0.1 unless ``--bind`` says otherwise, with ``--memory-limit``
(it drops the oldest data past it).
"""

from __future__ import annotations

import logging
import shutil
import subprocess
import sys
import threading
from pathlib import Path

import rerun as rr

from ardoise.bus import keys
from ardoise.recordings.view import SceneView, recording_stream

log = logging.getLogger("ardoise.view")

MAX_KEYS = 4096  # the buffer's bound: a run with more distinct keys has the extra ones dropped


class Conflator:
    """Latest payload per key, taken in batches. ``offer`` is safe from any thread and O(1)."""

    def __init__(self, max_keys: int = MAX_KEYS) -> None:
        self._lock = threading.Lock()
        self._pending: dict[str, bytes] = {}
        self._max_keys = max_keys
        self.received = 0
        self.dropped = 0  # overwritten before they were logged, or over the key bound
        self.ended = threading.Event()  # run/outcome seen

    def offer(self, name: str, payload: bytes, _writer: str = "") -> None:
        with self._lock:
            self.received += 1
            if name in self._pending:
                self.dropped += 1
            elif len(self._pending) >= self._max_keys:
                self.dropped += 1
                return
            self._pending[name] = payload
        if name == keys.OUTCOME.name:
            self.ended.set()

    def take(self) -> list[tuple[str, bytes]]:
        with self._lock:
            items, self._pending = self._pending, {}
        # the scene first (the rest refers to it), then the tick (it carries the sim time)
        order = {keys.SCENE.name: 0, keys.TICK.name: 1}
        return sorted(items.items(), key=lambda kv: order.get(kv[0], 2))


def drain(view: SceneView, buffer: Conflator) -> int:
    n = 0
    for name, payload in buffer.take():
        try:
            view.handle_payload(name, payload)
            n += 1
        except Exception as exc:  # noqa: BLE001 - one bad message must not end the view
            log.warning("view: %s not shown: %s", name, exc)
    return n


def viewer_executable() -> str:
    exe = Path(sys.executable).parent / "rerun"
    return str(exe) if exe.exists() else (shutil.which("rerun") or "rerun")


def spawn_viewer(port: int, bind: str, memory_limit: str) -> subprocess.Popen:
    """The native Rerun viewer as a child, its gRPC server on ``bind:port`` (loopback by default)."""
    return subprocess.Popen([viewer_executable(), "--port", str(port), "--bind", bind, "--memory-limit", memory_limit])


def run(bus_config, run_id: str, rrd: Path | None, spawn: bool, hz: float = 30.0, bind: str = "127.0.0.1", port: int = 9876, memory_limit: str = "25%", stop: threading.Event | None = None) -> int:  # type: ignore[no-untyped-def]
    from ardoise.bus import process
    from ardoise.bus.blackboard import Bus

    stop = stop or threading.Event()
    rec = recording_stream("ardoise", run_id)
    sinks = []
    viewer = None
    if rrd is not None:
        rrd.parent.mkdir(parents=True, exist_ok=True)
        sinks.append(rr.FileSink(str(rrd)))
    if spawn:
        viewer = spawn_viewer(port, bind, memory_limit)
        host = "127.0.0.1" if bind in ("0.0.0.0", "::", "127.0.0.1") else bind
        sinks.append(rr.GrpcSink(f"rerun+http://{host}:{port}/proxy"))
    if not sinks:
        raise ValueError("nothing to show the run on: give --rrd FILE and/or --spawn")
    rec.set_sinks(*sinks)
    view = SceneView(rec)
    buffer = Conflator()
    exprs = [f"{keys.PREFIX}/{run_id}/{name}" for name in (keys.SCENE.name, keys.POSES.name, keys.JOINTS.name, keys.COLLISION.name, keys.CONTROL.name, keys.TICK.name, keys.OUTCOME.name)]
    exprs += [keys.CONTRIBUTION.wildcard(run_id), keys.AGENT_MEMO.wildcard(run_id)]
    period = 1.0 / hz if hz > 0 else 0.0
    try:
        process.on_signals(stop.set)
    except ValueError:  # not the main thread (tests)
        pass
    with Bus(bus_config, run_id, "view") as bus:
        bus.subscribe_exprs(exprs, buffer.offer)
        for name, (payload, writer) in bus.query_latest().items():  # late join: the current blackboard
            if SceneView.shows(name):
                buffer.offer(name, payload, writer)
        bus.declare_alive()
        while not stop.is_set():
            drain(view, buffer)
            if buffer.ended.is_set():
                drain(view, buffer)
                break
            stop.wait(period)
        drain(view, buffer)
    rec.flush()
    rec.disconnect()
    log.info("view of %s: %d messages received, %d logged, %d dropped (rate limit %g Hz)", run_id, buffer.received, view.logged, buffer.dropped, hz)
    print(f"view: {buffer.received} messages received, {view.logged} logged, {buffer.dropped} dropped" + (f"; {rrd}" if rrd else ""))
    if viewer is not None and viewer.poll() is None:
        print("view: the viewer stays open (close it to quit)")
    return 0
