"""The live Rerun view's cost on a lockstep run's tick rate, side by side.

The same scenario (``trap`` by default: attraction, repulsion and a replayed operator,
lockstep, recording off, ``stop_on_goal`` off so that every run makes ``--ticks`` ticks)
runs through the real launcher without and with ``view=True`` (``ardoise run --view``: one
more process that watches the run and writes ``<out>/<run-id>/view.rrd``, at its default
rate limit). The two alternate, in pairs whose order flips each time (A B, B A, ...), so that
the machine's drift hits both alike. It prints ticks per second of each run (the sim's own
measurement of its run loop, process start-up excluded), the median of the pairs' ratios
with / without, and the cost, 1 − ratio. Target: a cost of at most 5 %. Nothing is asserted.

The view starts beside the agents and is ready about when the run begins, so a short run
mostly measures its start-up: the default of 20000 ticks (about 20 s of trap here) measures
its steady cost. The view's summary line says how many samples it took, in how long, and
its own CPU time.

Run: ``python bench/view_cost.py`` or ``python bench/view_cost.py --scenario visibility --ticks 10000``.
:func:`measure` is imported by ``bench/distributed.py``. The machine is shared and noisy:
compare figures within one run.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
from pathlib import Path

import msgspec

from ardoise.bus.process import leave
from ardoise.cli import scenario_path
from ardoise.launch import launcher
from ardoise.launch.load import load as load_launch

TARGET_COST = 0.05  # the view may cost at most 5 % of the tick rate


def one_run(scenario: str, ticks: int, view: bool, out: Path) -> tuple[float, str]:
    """(ticks per second, the view's summary line or "") of one lockstep run of ``scenario``."""
    launch = load_launch(scenario_path(scenario))
    spec = msgspec.structs.replace(launch.spec, mode="lockstep", max_ticks=ticks, stop_on_goal=False, record=msgspec.structs.replace(launch.spec.record, enabled=False))
    launch = msgspec.structs.replace(launch, spec=spec)
    result = launcher.run(launch, out, quiet=True, view=view)
    if result.code != 0 or result.ticks_per_s is None:
        raise RuntimeError(f"{scenario} (view={view}) failed: {result.failures}\n" + "\n".join(f"[{n}] {text}" for n, text in result.lines[-20:]))
    summary = next((text for n, text in reversed(result.lines) if n == "view" and text.startswith("view:")), "")
    if view and not summary:
        raise RuntimeError(f"{scenario}: the view did not report\n" + "\n".join(f"[{n}] {text}" for n, text in result.lines[-20:]))
    return result.ticks_per_s, summary


def measure(ticks: int = 20000, repeat: int = 3, scenario: str = "trap", out: Path | None = None) -> dict:
    """Ticks per second of ``repeat`` pairs of runs without and with the live view, alternating.

    Returns ``{"scenario", "ticks", "repeat", "without": [ticks/s...], "with": [...],
    "ratios": [with / without per pair], "ratio": their median, "cost": 1 − ratio,
    "meets": cost <= 5 %, "view": the view's last summary line}``."""
    out = out or Path(tempfile.mkdtemp(prefix="ardoise-bench-view-"))
    one_run(scenario, min(ticks, 200), False, out)  # warm-up: caches, compiled files
    without: list[float] = []
    with_view: list[float] = []
    summary = ""
    for i in range(repeat):
        for view in (False, True) if i % 2 == 0 else (True, False):
            rate, line = one_run(scenario, ticks, view, out)
            (with_view if view else without).append(rate)
            summary = line or summary
    ratios = [b / a for a, b in zip(without, with_view)]
    ratio = statistics.median(ratios)
    return {
        "scenario": scenario,
        "ticks": ticks,
        "repeat": repeat,
        "without": without,
        "with": with_view,
        "ratios": ratios,
        "ratio": ratio,
        "cost": 1.0 - ratio,
        "meets": 1.0 - ratio <= TARGET_COST,
        "view": summary,
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", default="trap", help="a built-in scenario or a launch file (run in lockstep)")
    p.add_argument("--ticks", type=int, default=20000)
    p.add_argument("--repeat", type=int, default=3, help="pairs of runs, alternating")
    p.add_argument("--out", default=None, help="where the runs' folders go (default: a temporary folder)")
    args = p.parse_args(argv)
    r = measure(args.ticks, args.repeat, args.scenario, Path(args.out) if args.out else None)
    print(f"live view cost, {r['scenario']} lockstep, {r['ticks']} ticks, {r['repeat']} pairs alternating; ratio = with / without (same pair)")
    print(f"{'pair':>4} {'without':>9} {'with view':>10} {'ratio':>6}")
    for i, (a, b, q) in enumerate(zip(r["without"], r["with"], r["ratios"])):
        print(f"{i:>4} {a:>9.0f} {b:>10.0f} {q:>6.3f}")
    print(f"median ratio {r['ratio']:.3f}: the view costs {r['cost']:.1%} of the tick rate ({'meets' if r['meets'] else 'misses'} the target of at most {TARGET_COST:.0%})")
    print(f"the view: {r['view']}")
    print(json.dumps(r))
    return 0


if __name__ == "__main__":
    leave(main())  # zenoh's native threads must not outlive finalisation (bus/process.py)
