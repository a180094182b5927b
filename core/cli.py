"""The ``ardoise`` command: one entry point, one subcommand per job.

Imports: only what every invocation needs (the parser, its ranges and bus flags) is imported
at the top; each command imports its own modules inside its function, and a process command
(``ardoise sim``, ``agent``, ...) its process module by name, so that ``ardoise --help`` and a
short command do not pay for the others' (the sim, the reports, matplotlib, rerun).
"""

from __future__ import annotations

import argparse
import importlib
import json
import subprocess
import sys
import time
from collections.abc import Callable
from importlib import resources
from pathlib import Path
from typing import Any

import msgspec

from ardoise.bus.process import leave
from ardoise.bus.session import add_bus_flags
from ardoise.errors import ArdoiseError, require
from ardoise.spec import limits

PROCESS_COMMANDS = {
    "sim": "ardoise.sim.process",
    "agent": "ardoise.agents.process",
    "device": "ardoise.devices.process",
    "record": "ardoise.recordings.process",
    "panel": "ardoise.panel",
}


def scenario_path(name: str) -> Path:
    """The launch file of a built-in scenario, or ``name`` itself if it is a file."""
    p = Path(name)
    if p.suffix in (".yaml", ".yml") and p.exists():
        return p
    root = resources.files("ardoise.scenarios")
    candidate = Path(str(root)) / name / "launch.yaml"
    if not candidate.exists():
        known = sorted(d.name for d in Path(str(root)).iterdir() if (d / "launch.yaml").exists())
        raise ArdoiseError(f"unknown scenario {name!r}: expected one of {', '.join(known)} or a launch .yaml file")
    return candidate


def _print_outcome(result, out, report: list[str] | None = None) -> None:
    o = result.outcome  # the sim's run/outcome (bus.messages.Outcome), None when the run did not end

    def field(name: str, digits: int | None = None) -> object:
        value = getattr(o, name) if o is not None else None
        return round(value, digits) if digits is not None and value is not None else value

    loop = f"{result.loop_s:.3f} s (run loop, {result.ticks_per_s:.1f} ticks/s)" if result.loop_s and result.ticks_per_s else "None s (run loop)"
    out(
        "\n".join(
            [
                "",
                "outcome",
                f"  reached          {field('reached')}",
                f"  ticks            {field('ticks')}",
                f"  wall time        {loop}, {result.wall_s:.2f} s with process start-up",
                f"  min clearance    {field('min_clearance_m')} m",
                f"  max penetration  {field('max_penetration_m')} m",
                f"  path length      {field('path_length_m', 4)} m",
                f"  recording        {result.recording if result.recording else 'off'}",
                *(report or []),
                *([f"  aborted          {result.reason}"] if result.reason else []),
                f"  exit code        {result.code}" + (f" ({'; '.join(result.failures)})" if result.failures else ""),
            ]
        )
    )


def cmd_launch(args: argparse.Namespace) -> int:
    if args.view:
        require("rerun", "--view (the live Rerun view)")
    from ardoise.launch import launcher
    from ardoise.launch.load import load as load_launch
    from ardoise.sim.scene import load_scene
    from ardoise.spec import launch as launchfile

    path = scenario_path(args.file)
    launch = load_launch(path)
    load_scene(launch.spec.scene)  # a broken scene fails here, before any process starts
    overrides = {}
    if args.max_ticks is not None:
        overrides["max_ticks"] = args.max_ticks
    if args.mode is not None:
        overrides["mode"] = args.mode
    if args.seed is not None:
        overrides["seed"] = args.seed
    if args.no_record:
        overrides["record"] = launchfile.RecordEntry(enabled=False)
    if args.listen or args.connect or args.bus_config:
        from ardoise.bus.session import BusConfig

        base = launch.spec.bus or BusConfig()
        overrides["bus"] = BusConfig(
            mode=base.mode,
            listen=args.listen or base.listen,
            connect=args.connect or base.connect,
            multicast=base.multicast,
            config_file=args.bus_config or base.config_file,
        )
    if overrides:
        launch = msgspec.structs.replace(launch, spec=msgspec.structs.replace(launch.spec, **overrides))
    out_dir = Path(args.out)
    recording = Path(args.record) if args.record else None  # default: the launch file's record path, with the run id
    result = launcher.run(launch, out_dir, recording=recording, quiet=args.quiet, view=args.view, host=args.host, run_id=args.run_id)
    if args.host is not None and launchfile.placement(launch.spec).get("sim") != args.host:  # another host than the sim's: no outcome here
        print(f"\nhost {args.host}: its share of the run ended, exit code {result.code}" + (f" ({'; '.join(result.failures)})" if result.failures else ""))
        return result.code
    report = None if args.no_report else _write_report(result)
    _print_outcome(result, print, report)
    if args.require_goal and not (result.outcome is not None and result.outcome.reached):
        return 4 if result.code == 0 else result.code
    return result.code


def _write_report(result) -> list[str]:
    """Write the report beside the recording; its outcome lines (an error is printed, never raised)."""
    if result.recording is None or not Path(result.recording).is_file():
        return []
    try:
        from ardoise.recordings.report.scenario import write

        files = write(result.recording, wall_s=result.loop_s, wall_source="the run loop, tick 0 to the outcome as the launcher saw them on the bus (not in the recording)")
    except Exception as exc:  # noqa: BLE001 - the report must not change the run's exit code
        return [f"  report           failed: {type(exc).__name__}: {exc}"]
    return [f"  report           {files.json}", f"                   {files.png}", *_physics_report(result.recording)]


def _physics_report(recording) -> list[str]:
    """The physics mode's figures beside the recording, when it has world/physics (an error is printed, never raised)."""
    from ardoise.bus import keys
    from ardoise.bus.mcapfile import read

    try:
        if not read(recording).topic(keys.PHYSICS.name):
            return []
        from ardoise.recordings.report import physics as physics_report

        files = physics_report.write([recording])
    except Exception as exc:  # noqa: BLE001 - the report must not change the run's exit code
        return [f"  physics report   failed: {type(exc).__name__}: {exc}"]
    return [f"  physics report   {files.json}", f"                   {files.png}", *physics_report.lines(files.summaries[0])]


def cmd_physics_report(args: argparse.Namespace) -> int:
    from ardoise.bus.mcapfile import recording_path

    paths = [recording_path(f) for f in args.files]  # a directory or a missing file: said before the heavy imports
    from ardoise.recordings.report import physics as physics_report

    files = physics_report.write(paths, out_dir=args.out)
    print(f"report      {files.json}\nfigure      {files.png}")
    for s in files.summaries:
        print(s["run"])
        print("\n".join(physics_report.lines(s)))
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    from ardoise.bus.mcapfile import recording_path

    path = recording_path(args.file)
    from ardoise.recordings.report.scenario import write

    files = write(path, out_dir=args.out, fov_half_angle_deg=args.fov)
    print("\n".join([f"report      {files.json}", f"figure      {files.png}", *files.report.lines()]))
    return 0


def cmd_info(args: argparse.Namespace) -> int:
    from ardoise.bus.mcapfile import read, recording_path
    from ardoise.recordings.info import info

    i = info(read(recording_path(args.file)))
    if args.json:
        print(json.dumps(i.__dict__, indent=2, default=str))
    else:
        print("\n".join(i.lines()))
    return 0


def cmd_repair(args: argparse.Namespace) -> int:
    from ardoise.bus.mcapfile import recording_path
    from ardoise.recordings.repair import repair

    print("\n".join(repair(recording_path(args.file), args.out, force=args.force).lines()))
    return 0


def cmd_certs(args: argparse.Namespace) -> int:
    require("cryptography", "ardoise certs")
    from ardoise.launch import access, security
    from ardoise.launch.load import load as load_launch

    launch = load_launch(scenario_path(args.file))
    out = Path(args.out) if args.out else security.certs_dir(launch)
    users = list(access.of_launch(launch))
    files = security.generate(launch, out, users, days=args.days)
    print(f"certs: {len(files)} files in {out} (CA, {len(launch.spec.hosts) or 1} host certificate(s), {len(users)} users); copy the folder to every host, keep it private")
    return 0


def cmd_replay(args: argparse.Namespace) -> int:
    if getattr(args, "view", False):
        require("rerun", "--view (the live Rerun view)")
    from ardoise.bus.mcapfile import recording_path

    path = recording_path(args.file)  # before the bus is imported
    from ardoise.recordings import replay

    if args.play:
        return replay.play(path, speed=args.speed, connect=args.connect)
    return replay.verify_cli(path, Path(args.out), times=args.times, view=args.view)


def cmd_control(args: argparse.Namespace) -> int:
    from ardoise.bus import keys
    from ardoise.bus import messages as m
    from ardoise.bus.blackboard import Bus
    from ardoise.bus.session import BusConfig

    req = m.ControlRequest(
        tick=-1,
        sender="cli",
        agent=args.agent,
        rate=args.rate,
        paused=True if args.pause else (False if args.work else None),
        delta_pos=args.delta_pos,
        delta_or=args.delta_or,
        guide=args.guide,
        guide_on=True if args.guide_on else (False if args.guide_off else None),
    )
    with Bus(BusConfig(mode="peer", connect=args.connect), args.run, "control-cli") as bus:
        pub = bus.publisher(keys.CONTROL_REQUEST)
        end = time.monotonic() + 5.0
        while pub.matching_status.matching is False and time.monotonic() < end:
            time.sleep(0.02)  # waiting for the master's subscription to be known, with a deadline
        bus.put(keys.CONTROL_REQUEST, req)
    print(f"sent {req}")
    return 0


def cmd_view(args: argparse.Namespace) -> int:
    """A recording (every tick) or a live run (rate-limited) in Rerun: an .rrd and/or a viewer."""
    require("rerun", "ardoise view")
    if args.file:
        from ardoise.bus.mcapfile import recording_path

        recording_path(args.file)  # a directory or a missing file: said before anything else
        from ardoise.recordings.view import from_recording

        if not args.rrd and not args.spawn:
            raise ArdoiseError("ardoise view FILE.mcap: give --rrd OUT.rrd and/or --spawn")
        rrd = Path(args.rrd) if args.rrd else Path(args.file).with_suffix(".rrd")
        view = from_recording(args.file, rrd)
        print(f"view: {view.logged} messages logged, {view.skipped} not shown; {rrd}")
        if args.spawn:
            from ardoise.recordings.view_live import viewer_executable

            subprocess.Popen([viewer_executable(), str(rrd), "--bind", args.bind, "--memory-limit", args.memory_limit])
        return 0
    if not args.run or not (args.connect or args.multicast or args.bus_config):
        raise ArdoiseError("ardoise view: give a recording (FILE.mcap), or --run RUN-ID with --connect ENDPOINT (the sim's)")
    from ardoise.bus.session import bus_from_args
    from ardoise.recordings import view_live

    return view_live.run(bus_from_args(args), args.run, Path(args.rrd) if args.rrd else None, args.spawn, hz=args.hz, bind=args.bind, port=args.port, memory_limit=args.memory_limit)


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {value}")
    if value > limits.SEED.hi:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0 and <= {limits.SEED.hi}, got {value}")
    return value


def _number(name: str, lo: float | None = None, hi: float | None = None, **kw: Any) -> Callable[[str], float | int]:  # kw: limits.Range's other fields
    """An argparse type: a number in a range of core/spec/limits.py (``name``), or in ``lo``..``hi``;
    a refusal says what was expected and what arrived, on one line."""
    r = getattr(limits, name) if lo is None else limits.Range(lo, hi, **kw)

    def parse(text: str) -> float | int:
        try:
            value: float | int | None = int(text) if r.integer else float(text)
        except ValueError:
            value = None
        if value is None or r.problem(value):
            raise argparse.ArgumentTypeError(f"expected {r.describe()}, got {text!r}")
        return value

    parse.__name__ = name.lower() if lo is None else "number"
    return parse


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="ardoise", description=__doc__.partition("\n")[0] if __doc__ else None)
    sub = p.add_subparsers(dest="command", required=True)

    for name in ("launch", "run"):
        sp = sub.add_parser(name, help="run a launch file" if name == "launch" else "run a built-in scenario (e.g. trap)")
        sp.add_argument("file", help="launch .yaml file" if name == "launch" else "scenario name or launch file")
        sp.add_argument("--out", default="runs", help="folder for recordings and run files (default: runs/)")
        sp.add_argument("--record", default=None, help="recording path (default: <out>/<run-id>.mcap)")
        sp.add_argument("--no-record", action="store_true")
        sp.add_argument("--max-ticks", type=_number("MAX_TICKS"), default=None, metavar="N")
        sp.add_argument("--mode", choices=["lockstep", "realtime"], default=None)
        sp.add_argument("--seed", type=_seed, default=None, metavar="N", help="draw the leader's start within the scene's start_jitter (0: as written)")
        sp.add_argument("--quiet", action="store_true", help="do not echo the processes' logs")
        sp.add_argument("--require-goal", action="store_true", help="exit 4 when the goal is not reached")
        sp.add_argument("--no-report", action="store_true", help="do not write the outcome report beside the recording")
        sp.add_argument("--listen", action="append", default=None, metavar="ENDPOINT", help="the sim's endpoint (default: a free loopback port)")
        sp.add_argument("--connect", action="append", default=None, metavar="ENDPOINT", help="join an existing zenoh router or peer instead")
        sp.add_argument("--bus-config", default=None, metavar="FILE", help="a zenoh JSON5 configuration file for every process")
        sp.add_argument("--view", action="store_true", help="also run the Rerun view (rate-limited) into <out>/<run-id>/view.rrd")
        sp.add_argument("--host", default=None, metavar="NAME", help="a launch file with hosts: start this machine's share")
        sp.add_argument("--run-id", default=None, metavar="ID", help="--host on another host than the sim's: join this run (default: the one the sim's host announces)")
        sp.set_defaults(func=cmd_launch)

    sp = sub.add_parser("certs", help="write a launch file's TLS certificates and users' passwords (multi-host security)")
    sp.add_argument("file", help="launch .yaml file (or built-in scenario)")
    sp.add_argument("--out", default=None, metavar="DIR", help="where (default: the launch file's security.certs folder)")
    sp.add_argument("--days", type=_number("", 1, 36_500, integer=True), default=365, help="validity of the certificates (default: 365)")
    sp.set_defaults(func=cmd_certs)

    sp = sub.add_parser("info", help="summarise a recording")
    sp.add_argument("file")
    sp.add_argument("--json", action="store_true")
    sp.set_defaults(func=cmd_info)

    sp = sub.add_parser("repair", help="rewrite a recording cut mid-write (a killed recorder) complete and indexed")
    sp.add_argument("file", help="the cut .mcap recording (never overwritten)")
    sp.add_argument("-o", "--out", default=None, metavar="OUT.mcap", help="where to write it (default: FILE.repaired.mcap beside it)")
    sp.add_argument("--force", action="store_true", help="rewrite a recording that is complete already")
    sp.set_defaults(func=cmd_repair)

    sp = sub.add_parser("report", help="the outcome report of a recording: <stem>.report.json and <stem>.report.png")
    sp.add_argument("file", help="an .mcap recording")
    sp.add_argument("--out", default=None, metavar="DIR", help="where to write the report (default: beside the recording)")
    sp.add_argument("--fov", type=_number("", 0, 180, lo_open=True, unit="deg"), default=30.0, metavar="DEG", help="field-of-view half angle for the visibility of the target (default: 30)")
    sp.set_defaults(func=cmd_report)

    sp = sub.add_parser("physics-report", help="the physics mode's figures of recordings: guide axis errors, heights against obstacles, self-collision, feasibility")
    sp.add_argument("files", nargs="+", help=".mcap recordings of physics runs (several: on the same axes, e.g. guide off and on)")
    sp.add_argument("--out", default=None, metavar="DIR", help="where to write <stem>.physics.png and .json (default: beside the first recording)")
    sp.set_defaults(func=cmd_physics_report)

    sp = sub.add_parser("replay", help="re-run a recording and verify it, or republish it")
    sp.add_argument("file")
    g = sp.add_mutually_exclusive_group(required=True)
    g.add_argument("--verify", action="store_true", help="re-simulate with processes and compare byte for byte")
    g.add_argument("--play", action="store_true", help="republish the recording on the bus")
    sp.add_argument("--speed", type=_number("", 0, 1e6, note="0: as fast as possible"), default=1.0, help="--play: sim seconds per wall second (0: as fast as possible)")
    sp.add_argument("--connect", action="append", default=[], help="--play: endpoints to connect to")
    sp.add_argument("--out", default="runs", help="--verify: where the replayed recording goes")
    sp.add_argument("--times", type=_number("", 1, 10_000, integer=True), default=1, help="--verify: replay this many times")
    sp.add_argument("--view", action="store_true", help="--verify: also run the Rerun view of the replay into <out>/<replay-run-id>/view.rrd")
    sp.set_defaults(func=cmd_replay)

    sp = sub.add_parser("control", help="change an agent's rate, pause/work it, or retune Δ in a live run")
    sp.add_argument("--run", required=True, help="run id")
    sp.add_argument("--connect", action="append", required=True)
    sp.add_argument("--agent", default=None)
    sp.add_argument("--rate", type=_number("RATE"), default=None, metavar="TICKS")
    sp.add_argument("--pause", action="store_true")
    sp.add_argument("--work", action="store_true")
    sp.add_argument("--delta-pos", type=_number("DELTA_POS"), default=None, metavar="M")
    sp.add_argument("--delta-or", type=_number("DELTA_OR"), default=None, metavar="RAD")
    sp.add_argument("--guide", default=None, help="physics mode: the virtual guide to switch (with --guide-on or --guide-off)")
    sp.add_argument("--guide-on", action="store_true")
    sp.add_argument("--guide-off", action="store_true")
    sp.set_defaults(func=cmd_control)

    sp = sub.add_parser("view", help="show a run in Rerun: from a recording, or live (--run, --connect); writes an .rrd and/or spawns a viewer")
    sp.add_argument("file", nargs="?", default=None, help="an .mcap recording (every tick is logged); leave out for a live run")
    sp.add_argument("--run", default=None, help="live: the run id")
    sp.add_argument("--rrd", default=None, metavar="FILE", help="write the view to this .rrd file")
    sp.add_argument("--spawn", action="store_true", help="start a Rerun viewer (needs a display)")
    sp.add_argument("--hz", type=_number("", 0, 10_000, note="0: every update"), default=30.0, help="live: log at most this many updates per wall second (default 30; 0: every update)")
    sp.add_argument("--bind", default="127.0.0.1", help="the spawned viewer's listening address (default: loopback only)")
    sp.add_argument("--port", type=_number("PORT"), default=9876, help="the spawned viewer's gRPC port (default 9876)")
    sp.add_argument("--memory-limit", default="25%", help="the spawned viewer drops its oldest data past this (default 25%% of RAM)")
    add_bus_flags(sp)
    sp.set_defaults(func=cmd_view)

    helps = {"panel": "the master agent panel: rates, pause/work and Δ of a live run (terminal UI)"}
    for name in PROCESS_COMMANDS:
        sub.add_parser(name, help=helps.get(name, f"(internal) the {name} process; see `ardoise {name} --help`"), add_help=False)
    return p


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in PROCESS_COMMANDS:
        if argv[0] == "panel":
            try:
                require("textual", "ardoise panel")
            except ArdoiseError as exc:
                print(f"ardoise: error: {exc}", file=sys.stderr)
                return 2
        return importlib.import_module(PROCESS_COMMANDS[argv[0]]).main(argv[1:])
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ArdoiseError as exc:
        print(f"ardoise: error: {exc}", file=sys.stderr)
        return 2


def entry() -> None:
    """The console script: run, then leave without interpreter finalisation (``bus.process.leave``)."""
    leave(main())


if __name__ == "__main__":
    entry()
