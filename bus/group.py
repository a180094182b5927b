"""A supervised group of OS processes: start, prefix logs, restart, stop with no orphan.

Each child gets ``PR_SET_PDEATHSIG`` (SIGKILL) so that even a launcher killed
with SIGKILL leaves nothing behind. Stopping sends SIGINT, then SIGTERM, then
SIGKILL, each after a grace period. A child that exits with an error is
restarted per its policy (``never``, ``on-failure``, ``always``) with
exponential back-off, up to ``max_restarts``.
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

_PR_SET_PDEATHSIG = 1


def _die_with_parent() -> None:
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    except OSError:
        pass
    os.setpgid(0, 0)  # Ctrl-C in the terminal reaches the launcher only; it stops the children in order


@dataclass
class Child:
    name: str
    argv: list[str]
    restart: str = "never"
    max_restarts: int = 3
    env: dict[str, str] = field(default_factory=dict)
    essential: bool = False  # the group ends when an essential child exits
    popen: subprocess.Popen | None = None
    restarts: int = 0
    returncode: int | None = None
    next_start: float = 0.0
    tail: deque = field(default_factory=lambda: deque(maxlen=50))


def describe_exit(code: int) -> str:
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code}"


class Group:
    def __init__(self, children: list[Child], out: Callable[[str], None] | None = None, backoff_s: float = 0.2) -> None:
        self.children = {c.name: c for c in children}
        self._out = out or (lambda line: print(line, flush=True))
        self._backoff_s = backoff_s
        self._lock = threading.Lock()
        self._stopping = False
        self._wake = threading.Event()
        self.failures: list[str] = []
        self.started = threading.Event()  # set once every child is alive: the run is on
        self.aborted = False  # a child failed before the run started
        self.lines: list[tuple[str, str]] = []
        self.on_line: Callable[[str, str], None] | None = None
        self.started_pids: dict[str, int] = {}  # name -> pid, as started (they are gone once the group has stopped)

    def say(self, text: str) -> None:
        self._out(f"[launch] {text}")

    def _pump(self, child: Child, stream) -> None:
        for raw in iter(stream.readline, b""):
            line = raw.decode("utf-8", "replace").rstrip("\n")
            child.tail.append(line)
            with self._lock:
                self.lines.append((child.name, line))
            if self.on_line is not None:
                self.on_line(child.name, line)
            self._out(f"[{child.name}] {line}")
        stream.close()
        self._wake.set()

    def _spawn(self, child: Child) -> None:
        env = dict(os.environ)
        env.update(child.env)
        env.setdefault("PYTHONUNBUFFERED", "1")
        child.popen = subprocess.Popen(
            child.argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
            env=env, preexec_fn=_die_with_parent,
        )
        child.returncode = None
        threading.Thread(target=self._pump, args=(child, child.popen.stdout), daemon=True).start()

    def start_one(self, child: Child) -> None:
        self._spawn(child)

    def start(self) -> None:
        """Start every child not started yet."""
        for child in self.children.values():
            if child.popen is None and child.returncode is None:
                self._spawn(child)
        self.say("started " + ", ".join(f"{c.name} (pid {c.popen.pid})" for c in self.children.values() if c.popen))

    def pids(self) -> dict[str, int]:
        return {n: c.popen.pid for n, c in self.children.items() if c.popen is not None}

    def _reap(self) -> bool:
        """Handle exits and restarts; True when an essential child has ended."""
        essential_done = False
        now = time.monotonic()
        for child in self.children.values():
            p = child.popen
            if p is None:
                if child.next_start and now >= child.next_start and not self._stopping:
                    child.next_start = 0.0
                    self._spawn(child)
                    self.say(f"{child.name} restarted (pid {child.popen.pid}, restart {child.restarts}/{child.max_restarts})")
                continue
            code = p.poll()
            if code is None:
                continue
            child.returncode = code
            child.popen = None
            failed = code != 0
            if self._stopping and code in (-signal.SIGINT, -signal.SIGTERM):
                failed = False
            wants = child.restart == "always" or (child.restart == "on-failure" and failed)
            if failed:
                self.say(f"{child.name} failed: {describe_exit(code)}")
            if wants and not self._stopping and child.restarts < child.max_restarts and not child.essential:
                child.restarts += 1
                child.next_start = now + self._backoff_s * (2 ** (child.restarts - 1))
                continue
            if failed:
                self.failures.append(f"{child.name}: {describe_exit(code)}")
                if not self.started.is_set() and not self._stopping:
                    self.say(f"{child.name} failed before the run started: stopping the group")
                    self.aborted = True
                    essential_done = True
            if child.essential:
                essential_done = True
        return essential_done

    def running(self) -> list[str]:
        return [n for n, c in self.children.items() if c.popen is not None or c.next_start]

    def wait(self, stop_requested: threading.Event, linger_s: float = 10.0) -> None:
        """Supervise until an essential child ends (or a stop is requested), then stop the rest."""
        while True:
            if stop_requested.is_set():
                break
            if self._reap():
                break
            if not self.running():
                break
            self._wake.wait(0.05)
            self._wake.clear()
        if stop_requested.is_set() or self.aborted:
            if stop_requested.is_set():
                self.say("stopping the group")
            self.stop(first=["sim"])
            return
        end = time.monotonic() + linger_s
        while self.running() and time.monotonic() < end:
            self._reap()
            self._wake.wait(0.05)
            self._wake.clear()
        self.stop()

    def _signal_all(self, sig: int, names: list[str] | None = None) -> None:
        for name, c in self.children.items():
            if c.popen is not None and (names is None or name in names):
                try:
                    c.popen.send_signal(sig)
                except ProcessLookupError:
                    pass

    def _wait_exit(self, timeout_s: float, names: list[str] | None = None) -> None:
        """Wait until the children ``names`` (default: all) have exited, at most ``timeout_s``."""
        end = time.monotonic() + timeout_s
        while any(c.popen is not None for n, c in self.children.items() if names is None or n in names) and time.monotonic() < end:
            self._reap()
            self._wake.wait(0.05)
            self._wake.clear()
        self._reap()

    def stop(self, first: list[str] | None = None, grace_s: float = 5.0) -> None:
        self._stopping = True
        for c in self.children.values():
            c.next_start = 0.0
        if first:
            self._signal_all(signal.SIGINT, first)
            self._wait_exit(grace_s, first)
            self._wait_exit(1.0)  # the others end by themselves at the sim's stop tick
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            if not any(c.popen is not None for c in self.children.values()):
                break
            self._signal_all(sig)
            self._wait_exit(grace_s if sig != signal.SIGKILL else 2.0)


def python_argv(*args: str) -> list[str]:
    return [sys.executable, "-m", "ardoise.cli", *args]
