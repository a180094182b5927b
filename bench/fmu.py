"""FMU step overhead per tick: in-process doStep against the worker process, side by side.

On the project's test FMU (a damped joint, built from ``tests/fmu`` with gcc, or ``--fmu``):

* **in process**: ``sim.fmu.Slave.step`` (fmpy: set the input, doStep, get the outputs) in this process;
* **worker**: ``sim.fmu_plant.Plant.step``, what the sim does each tick: read the input from a
  blackboard payload, one request and one answer over the worker's pipes, the same fmpy calls there;
* **lockstep run**: ``ardoise launch`` of a small scene with one idle agent, recording off, without
  and with the FMU: the sim's own run-loop time per tick (process start-up excluded).

Run: ``python bench/fmu.py`` (``--quick`` for a short check). The machine is shared and noisy:
compare the rows of one run, not absolute figures across runs.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import statistics
import sys
import tempfile
import textwrap
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

SCENE = """\
name: box
leader: body
bodies:
  - {name: body, shape: {type: sphere, radius: 0.1}, position: [0.0, 0.0, 0.0], static: false}
target: {position: [1.0, 0.0, 0.0]}
"""


def _percentile(xs: list[float], q: float) -> float:
    s = sorted(xs)
    return s[min(len(s) - 1, int(q * len(s)))]


def _board(tau: float) -> dict[str, bytes]:
    from ardoise.bus import codec, keys
    from ardoise.bus import messages as m

    sample = m.DeviceSample(tick=0, device="knob", seq=1, device_time_ns=0, received_ns=0, translation=(tau, 0.0, 0.0), rotation=(0.0, 0.0, 0.0))
    return {keys.INPUT("knob").name: codec.encode(m.Input(tick=0, sample=sample))}


def time_in_process(fmu: Path, ticks: int) -> list[float]:
    from ardoise.sim.fmu.slave import Slave, describe

    s = Slave(describe(fmu), "joint", ["torque"], ["angle", "velocity"], {"inertia": 0.05}, 0.01)
    out = []
    try:
        for t in range(ticks):
            tau = math.sin(t / 50.0)
            t0 = time.perf_counter_ns()
            s.step(t, [tau])
            out.append((time.perf_counter_ns() - t0) / 1e3)
    finally:
        s.close()
    return out


class _Entry:
    def __init__(self, fmu: Path) -> None:
        self.name, self.file, self.step_s, self.timeout_s = "joint", str(fmu), None, 10.0
        self.inputs = {"torque": "input/knob.sample.translation[0]"}
        self.outputs = ["angle", "velocity"]
        self.parameters = {"inertia": 0.05}


def time_worker(fmu: Path, ticks: int) -> list[float]:
    from ardoise.sim.fmu.plant import Plant

    plant = Plant([_Entry(fmu)], tick_hz=100.0)
    boards = [_board(math.sin(t / 50.0)) for t in range(ticks)]  # encoded beforehand, as the sim has them
    out = []
    try:
        plant.start()
        for t in range(ticks):
            latest = boards[t].get
            t0 = time.perf_counter_ns()
            plant.step(t, latest)
            out.append((time.perf_counter_ns() - t0) / 1e3)
    finally:
        plant.close()
    return out


def time_runs(fmu: Path, ticks: int, folder: Path, repeat: int = 3) -> dict[str, float]:
    """The sim's run-loop time per tick [µs], without and with the FMU: the median of ``repeat``
    runs of each, alternated so that both see the same load."""
    from ardoise.launch import launcher
    from ardoise.launch.load import load as load_launch

    folder.mkdir(parents=True, exist_ok=True)
    (folder / "scene.yaml").write_text(SCENE)
    (folder / "torque.csv").write_text("time_s,tx,ty,tz,rx,ry,rz\n0.0,0.5,0,0,0,0,0\n")
    shutil.copy(fmu, folder / "joint.fmu")
    base = f"""\
        run: bench-fmu
        mode: lockstep
        tick_hz: 100
        max_ticks: {ticks}
        stop_on_goal: false
        scene: scene.yaml
        agents:
          - {{name: idle, kind: idle}}
        record: {{enabled: false}}
        """
    fmus = """\
        fmus:
          - {name: joint, file: joint.fmu, inputs: {torque: "control/state.delta_pos"}, outputs: [angle, velocity], parameters: {inertia: 0.05}}
        """
    per_tick: dict[str, list[float]] = {"without": [], "with": []}
    texts = {"without": textwrap.dedent(base), "with": textwrap.dedent(base) + textwrap.dedent(fmus)}
    for _ in range(repeat):
        for label, text in texts.items():
            path = folder / f"{label}.yaml"
            path.write_text(text)
            result = launcher.run(load_launch(path), folder / "runs", quiet=True)
            if result.code != 0 or result.outcome is None or result.loop_s is None:
                raise SystemExit(f"the {label}-FMU run failed ({result.code}): {result.failures}")
            per_tick[label].append(result.loop_s / result.outcome.ticks * 1e6)
    return {label: statistics.median(xs) for label, xs in per_tick.items()}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--fmu", type=Path, default=None, help="a co-simulation FMU with input torque, outputs angle and velocity (default: build tests/fmu)")
    p.add_argument("--ticks", type=int, default=5000)
    p.add_argument("--quick", action="store_true", help="500 ticks, short runs")
    p.add_argument("--no-runs", action="store_true", help="skip the two lockstep runs")
    p.add_argument("--json", type=Path, default=None, help="write the figures here")
    args = p.parse_args(argv)
    ticks = 500 if args.quick else args.ticks
    with tempfile.TemporaryDirectory(prefix="ardoise-bench-fmu-") as tmp:
        fmu = args.fmu
        if fmu is None:
            sys.path.insert(0, str(ROOT))
            from tests.fmu.build import build

            fmu = build("fmi2", Path(tmp) / "fmu")
        inproc = time_in_process(fmu, ticks)
        worker = time_worker(fmu, ticks)
        runs = None if args.no_runs else time_runs(fmu, 300 if args.quick else 3000, Path(tmp) / "runs", 1 if args.quick else 3)
    rows = [
        ("in process (fmpy doStep)", statistics.median(inproc), _percentile(inproc, 0.9)),
        ("worker process (sim's path)", statistics.median(worker), _percentile(worker, 0.9)),
    ]
    print(f"FMU step overhead per tick: {fmu.name}, {ticks} ticks")
    print(f"  {'path':<32} {'median [µs]':>12} {'p90 [µs]':>10}")
    for label, med, p90 in rows:
        print(f"  {label:<32} {med:>12.1f} {p90:>10.1f}")
    print(f"  {'worker - in process':<32} {rows[1][1] - rows[0][1]:>12.1f} {rows[1][2] - rows[0][2]:>10.1f}")
    figures = {"ticks": ticks, "in_process_us": {"median": rows[0][1], "p90": rows[0][2]}, "worker_us": {"median": rows[1][1], "p90": rows[1][2]}}
    if runs is not None:
        print(f"lockstep run loop per tick (1 idle agent, recording off; median of {1 if args.quick else 3} runs each) [µs]")
        print(f"  {'without FMU':<32} {runs['without']:>12.1f}")
        print(f"  {'with the FMU':<32} {runs['with']:>12.1f}")
        print(f"  {'difference':<32} {runs['with'] - runs['without']:>12.1f}")
        figures["run_loop_us_per_tick"] = runs
    if args.json:
        args.json.write_text(json.dumps(figures, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
