"""What every ardoise child process shares: flags, logging, signals."""

from __future__ import annotations

import argparse
import gc
import logging
import signal
import sys
from collections.abc import Callable
from pathlib import Path

from ardoise.bus import launch as launchfile
from ardoise.bus.session import add_bus_flags, bus_from_args


def parser(prog: str, description: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=prog, description=description)
    p.add_argument("--launch-json", required=True, help="the resolved launch (written by `ardoise launch`)")
    add_bus_flags(p)
    p.add_argument("--log-level", default="INFO")
    return p


def setup_logging(level: str) -> None:
    logging.basicConfig(level=level.upper(), stream=sys.stderr, format="%(levelname)s %(name)s: %(message)s")


def settle() -> None:
    """After start-up: move what was imported out of the cyclic GC's way.

    Per-tick messages are acyclic and freed by reference counting; freezing the
    start-up heap and collecting the young generation less often keeps the
    collector off the tick path (cycles are still collected, later).
    """
    gc.collect()
    gc.freeze()
    gc.set_threshold(50_000, 50, 100)


def read_launch(path: str) -> launchfile.Launch:
    return launchfile.from_json(Path(path).read_bytes())


def on_signals(stop: Callable[[], None]) -> None:
    """Call ``stop`` on SIGINT and SIGTERM (the launcher's way to end a run)."""

    def handler(signum: int, frame: object) -> None:
        stop()

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)


__all__ = ["parser", "setup_logging", "read_launch", "on_signals", "bus_from_args"]
