"""Lockstep tick rate: ardoise against a raw zenoh-python lockstep and a dora-rs dataflow, side by side.

For N = 1, 3, 6 agent processes it measures ticks per second of

* **raw**: a master publishes a tick, N processes reply, the master waits for
  all N replies (plain zenoh-python, the same peer topology and flags);
* **dora**: the same lockstep as a dora-rs dataflow (``dora run``, local mode: one master
  node and N replier nodes, Python, bench/dora_lockstep/); the master times its own loop;
* **ardoise**: ``ardoise launch`` with N ``idle`` agents, recording off and on
  (the sim's own measurement of its run loop, process start-up excluded);

all over the same number of ticks, and prints one row per (N, recording) with the ratios
ardoise / raw (``ratio_raw``) and ardoise / dora (``ratio_dora``). dora comes with the
``bench`` extra (``pip install -e '.[bench]'``); ``--no-dora`` leaves it out (``ratio_dora=n/a``).
Run: ``python bench/lockstep.py``; with ``--cpu``
it also prints the µs of CPU each process spends per tick (sim, recorder, each agent;
the raw master and each replier): the runs are CPU-bound on a small machine, so these
say where a tick's time goes.
The machine is shared and noisy: compare ratios within one run, not absolute
figures across runs.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import textwrap
import threading
import time
from collections.abc import Callable
from pathlib import Path

import zenoh

from ardoise.bus import codec, keys
from ardoise.bus import messages as m
from ardoise.bus.process import leave
from ardoise.bus.session import BusConfig, free_port, zenoh_config
from ardoise.launch import launcher
from ardoise.launch.load import load as load_launch

REPLIER = textwrap.dedent(
    """
    import sys, threading, zenoh
    sys.path.insert(0, {src!r})
    from ardoise.bus.session import BusConfig, zenoh_config
    from ardoise.bus import codec, keys
    from ardoise.agents.base import Snapshot
    from ardoise.agents.runner import compute
    from ardoise.agents.simple import Idle
    i, endpoint, work = int(sys.argv[1]), sys.argv[2], sys.argv[3] == "1"
    conf = zenoh_config(BusConfig(connect=[endpoint]))
    done = threading.Event()
    agent, name = Idle(), f"a{{i}}"
    with zenoh.open(conf) as s:
        pub = s.declare_publisher(f"raw/reply/{{i}}", express=True)
        def on_tick(sample):
            b = sample.payload.to_bytes()
            if b == b"stop":
                done.set()
                return
            if work:  # what any validating agent does: decode the tick, step, encode
                tick = codec.decode(keys.TICK, b)
                pub.put(codec.encode(compute(agent, name, Snapshot(tick.tick, {{}}))), attachment=b"a")
            else:
                pub.put(b)
        sub = s.declare_subscriber("raw/tick", on_tick)
        token = s.liveliness().declare_token(f"raw/alive/{{i}}")
        done.wait()
    """
)


def raw_lockstep(n: int, ticks: int, work: bool = False, cpu: dict[str, float] | None = None) -> float:
    """Plain zenoh lockstep; with ``work``, each side also does ardoise's codec work per message
    (the master encodes a Tick and decodes each reply, each replier decodes the tick, steps an
    idle agent and encodes its contribution): the floor of any validating Python protocol."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    conf = zenoh_config(BusConfig(listen=[endpoint]))
    src = str(Path(__file__).resolve().parents[1])
    with zenoh.open(conf) as s:
        got = threading.Event()
        lock = threading.Lock()
        count = [0]

        def on_reply(sample: zenoh.Sample) -> None:
            if work:
                codec.decode(keys.CONTRIBUTION("a"), sample.payload.to_bytes())
            with lock:
                count[0] += 1
                if count[0] == n:
                    got.set()

        sub = s.declare_subscriber("raw/reply/*", on_reply)
        alive: set[str] = set()
        cond = threading.Condition()

        def on_alive(sample: zenoh.Sample) -> None:
            with cond:
                alive.add(str(sample.key_expr))
                cond.notify_all()

        lsub = s.liveliness().declare_subscriber("raw/alive/*", on_alive, history=True)
        procs = [subprocess.Popen([sys.executable, "-c", REPLIER.format(src=src), str(i), endpoint, "1" if work else "0"]) for i in range(n)]
        with cond:
            cond.wait_for(lambda: len(alive) == n, timeout=60)
        pub = s.declare_publisher("raw/tick", express=True)

        # the replies' subscriptions are known once the liveliness tokens are: warm up a little
        def payload(t: int) -> bytes:
            if not work:
                return t.to_bytes(4, "little")
            due = [f"a{i}" for i in range(n)]
            versions = {"control/state": 0, "world/collision": 0, "world/poses": 0, "world/scene": 0}
            return codec.encode(m.Tick(tick=t, sim_time_ns=t * 10_000_000, due=due, versions=versions, applied=[m.Applied(a, t - 1) for a in due]))

        for w in range(20):
            got.clear()
            count[0] = 0
            pub.put(payload(w))
            got.wait(5)
        sampler = CpuSampler(lambda: {"master": [os.getpid()], "replier": [p.pid for p in procs]})
        with sampler:
            t0 = time.perf_counter()
            for t in range(ticks):
                got.clear()
                with lock:
                    count[0] = 0
                pub.put(payload(t))
                if not got.wait(10):
                    raise RuntimeError(f"raw lockstep: tick {t} got {count[0]}/{n} replies")
            elapsed = time.perf_counter() - t0
        if cpu is not None:
            cpu.update(sampler.per_tick(ticks / elapsed, elapsed))
        pub.put(b"stop")
        for p in procs:
            p.wait(timeout=30)
        sub.undeclare()
        lsub.undeclare()
    return ticks / elapsed


class CpuSampler:
    """CPU time of the processes of a run, per role, over its tick loop (from /proc).

    Every ``period_s`` it reads the user + system time of the processes ``find()`` names
    (role -> pids). :meth:`per_tick` keeps the intervals inside the tick loop (the last
    ``loop_s`` seconds before the sampler stopped, less a margin at each end: start-up and
    shut-down left out) and turns them into µs of CPU per tick of each process of a role.
    """

    def __init__(self, find, period_s: float = 0.25) -> None:  # type: ignore[no-untyped-def]
        self.find, self.period_s = find, period_s
        self._stop = threading.Event()
        self._intervals: list[tuple[float, dict[str, tuple[float, int]]]] = []  # (end, role -> (cpu seconds, processes))
        self._stopped = 0.0
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self) -> CpuSampler:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stopped = time.monotonic()
        self._stop.set()
        self._thread.join()

    @staticmethod
    def _cpu(pid: int) -> float | None:
        try:
            fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            return None
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")

    def _read(self) -> dict[str, dict[int, float]]:
        out: dict[str, dict[int, float]] = {}
        for role, pids in self.find().items():
            for pid in pids:
                c = self._cpu(pid)
                if c is not None:
                    out.setdefault(role, {})[pid] = c
        return out

    def _run(self) -> None:
        last = self._read()
        while not self._stop.wait(self.period_s):
            now = self._read()
            interval = {}
            for role, cpus in now.items():
                before = last.get(role, {})
                common = [pid for pid in cpus if pid in before]
                if common:
                    interval[role] = (sum(cpus[p] - before[p] for p in common), len(common))
            self._intervals.append((time.monotonic(), interval))
            last = now

    def per_tick(self, ticks_per_s: float, loop_s: float) -> dict[str, float]:
        """µs of CPU per tick of one process of each role (the mean over the role's processes)."""
        margin = min(0.5, loop_s / 5)
        begin, end = self._stopped - loop_s + margin, self._stopped - margin
        steady = [iv for t, iv in self._intervals if t - self.period_s >= begin and t <= end]
        out: dict[str, float] = {}
        for role in sorted({r for iv in steady for r in iv}):
            cpu = sum(iv[role][0] / iv[role][1] for iv in steady if role in iv)
            n = sum(1 for iv in steady if role in iv)
            out[role] = cpu / (n * self.period_s) / ticks_per_s * 1e6
        return out


DORA_NODES = Path(__file__).resolve().parent / "dora_lockstep"


def dora_cli() -> str | None:
    """The ``dora`` CLI: beside this Python first (the venv's), else on PATH."""
    return shutil.which("dora", path=os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")]))


def dora_missing() -> str | None:
    """Why the dora rows cannot run here, or None when they can."""
    for module in ("dora", "pyarrow"):
        try:
            __import__(module)
        except ImportError as e:
            return f"Python package {module!r} not importable ({e}); install the bench extra: pip install -e '.[bench]'"
    if dora_cli() is None:
        return "no `dora` CLI beside this Python or on PATH; install the bench extra: pip install -e '.[bench]' (dora-rs-cli)"
    return None


def dora_dataflow(n: int, ticks: int, scripts: str = "", out: str | None = None, warmup: int = 20) -> str:
    """The dataflow YAML of the dora lockstep: ``master`` sends ``tick`` to N repliers ``r0…``, each replies on ``reply``.

    ``scripts`` prefixes the node scripts' paths (empty: beside the YAML); ``out`` is the master's
    result file, also passed to each replier so that the run's processes can be found in /proc."""
    master_args = f"--n {n} --ticks {ticks} --warmup {warmup}" + (f" --out {out}" if out else "")
    lines = [
        "# dora lockstep, written by bench/lockstep.py (dora_dataflow); run: dora run dataflow.yml",
        "nodes:",
        "  - id: master",
        f"    path: {scripts}master.py",
        f"    args: {master_args}",
        "    outputs: [tick]",
        "    inputs:",
    ]
    lines += [f"      r{i}: r{i}/reply" for i in range(n)]
    for i in range(n):
        lines += [f"  - id: r{i}", f"    path: {scripts}replier.py"] + ([f"    args: {out}"] if out else [])
        lines += ["    inputs:", "      tick: master/tick", "    outputs: [reply]"]
    return "\n".join(lines) + "\n"


def _processes(role_of: Callable[[list[bytes]], str | None]) -> dict[str, list[int]]:
    """This machine's processes by role: ``role_of(argv)`` names a process's role, or None to leave it out."""
    roles: dict[str, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            argv = (entry / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        role = role_of(argv)
        if role is not None:
            roles.setdefault(role, []).append(int(entry.name))
    return roles


def _dora_nodes(tag: str) -> dict[str, list[int]]:
    """The master and replier processes of the dora run whose result file is ``tag``."""

    def role_of(argv: list[bytes]) -> str | None:
        if tag.encode() not in argv:
            return None
        return next((role for role in ("master", "replier") if any(a.endswith(f"{role}.py".encode()) for a in argv)), None)

    return _processes(role_of)


def dora_lockstep(n: int, ticks: int, cpu: dict[str, float] | None = None, timeout_s: float | None = None) -> float:
    """``dora run`` of the lockstep dataflow; its master's own measure of ``ticks`` ticks (after 20 untimed)."""
    cli = dora_cli()
    if cli is None:
        raise RuntimeError(dora_missing() or "no dora CLI")
    folder = Path(tempfile.mkdtemp(prefix="ardoise-bench-dora-"))
    result = folder / "result.json"
    dataflow = folder / "dataflow.yml"
    dataflow.write_text(dora_dataflow(n, ticks, scripts=f"{DORA_NODES}/", out=str(result)))
    # `path: x.py` nodes run with the `python` on PATH: this one, with dora-rs and pyarrow
    env = {**os.environ, "PATH": os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")])}
    log = folder / "dora.log"
    timeout_s = timeout_s or 60 + ticks / 50
    with log.open("wb") as f:
        proc = subprocess.Popen([cli, "run", str(dataflow), "--log-level", "info"], cwd=folder, stdout=f, stderr=subprocess.STDOUT, env=env)
        sampler = CpuSampler(lambda: {"dora run": [proc.pid], **_dora_nodes(str(result))})
        try:
            with sampler:  # stopped as the master writes its figure: the loop's end, before the shut-down
                deadline = time.monotonic() + timeout_s
                while not result.exists() and proc.poll() is None and time.monotonic() < deadline:
                    time.sleep(0.02)
            code = proc.wait(timeout=max(1.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
            code = None
    tail = "\n".join(log.read_text(errors="replace").splitlines()[-20:])
    if code != 0 or not result.exists():
        why = f"timed out after {timeout_s:.0f} s" if code is None else f"exit status {code}"
        raise RuntimeError(f"dora run failed ({why}, N={n}); dataflow and log in {folder}:\n{tail}")
    rate = float(json.loads(result.read_text())["ticks_per_s"])
    if cpu is not None:
        cpu.update(sampler.per_tick(rate, ticks / rate))
    shutil.rmtree(folder, ignore_errors=True)
    return rate


def _children_by_role(out: Path) -> dict[str, list[int]]:
    """The ardoise processes of a run writing under ``out``, by role (sim, recorder, agent)."""

    def role_of(argv: list[bytes]) -> str | None:
        if b"ardoise.cli" not in argv or not any(str(out).encode() in a for a in argv):
            return None
        command = argv[argv.index(b"ardoise.cli") + 1].decode()
        return {"record": "recorder"}.get(command, command)

    return _processes(role_of)


SCENE = """
name: bench
leader: body
bodies:
  - {name: body, shape: {type: sphere, radius: 0.1}, position: [0, 0, 0], static: false}
target: {position: [10, 0, 0]}
"""


def ardoise_lockstep(n: int, ticks: int, record: bool, out: Path, cpu: dict[str, float] | None = None) -> float:
    folder = Path(tempfile.mkdtemp(prefix="ardoise-bench-"))
    (folder / "scene.yaml").write_text(SCENE)
    agents = "\n".join(f"  - {{name: a{i}, kind: idle}}" for i in range(n))
    (folder / "launch.yaml").write_text(
        f"run: bench\nmode: lockstep\nmax_ticks: {ticks}\nscene: scene.yaml\nstop_on_goal: false\nagents:\n{agents}\nrecord: {{enabled: {'true' if record else 'false'}}}\n"
    )
    launch = load_launch(folder / "launch.yaml")
    rec = out / f"{launch.run_id}.mcap" if record else None
    sampler = CpuSampler(lambda: _children_by_role(out))
    with sampler:
        result = launcher.run(launch, out, recording=rec, quiet=True)
    if result.code != 0 or result.ticks_per_s is None:
        raise RuntimeError(f"ardoise run failed: {result.failures}\n" + "\n".join(line for _, line in result.lines[-20:]))
    rate = result.ticks_per_s
    if cpu is not None:
        cpu.update(sampler.per_tick(rate, ticks / rate))
    return rate


def _row(n: int, record: bool, raw: float, codec_floor: float, dora: float | None, ardoise: float) -> str:
    """One table row, fixed format: ``N=<n> off|rec`` then ``key=value`` columns (ticks/s, then ratios)."""

    def col(key: str, value: float | None, fmt: str, width: int) -> str:
        return f"{key}={'n/a' if value is None else format(value, fmt)}".ljust(width)

    label = f"N={n} {'rec' if record else 'off'}"
    return (
        f"{label:<9}"
        + col("raw", raw, ".0f", 10)
        + col("raw+codec", codec_floor, ".0f", 16)
        + col("dora", dora, ".0f", 11)
        + col("ardoise", ardoise, ".0f", 14)
        + col("ratio_codec", codec_floor / raw, ".2f", 18)
        + col("ratio_raw", ardoise / raw, ".2f", 16)
        + col("ratio_dora", None if dora is None else ardoise / dora, ".2f", 0)
    ).rstrip()


ROW = re.compile(
    r"^N=(\d+) (off|rec) +raw=(\d+) +raw\+codec=(\d+) +dora=(\d+|n/a) +ardoise=(\d+) +"
    r"ratio_codec=(\d+\.\d\d) +ratio_raw=(\d+\.\d\d) +ratio_dora=(\d+\.\d\d|n/a)$",
    re.M,
)
"""A table row as :func:`_row` prints it (for tests and scripts reading the output)."""


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--ticks", type=int, default=3000)
    p.add_argument("--agents", type=int, nargs="*", default=[1, 3, 6])
    p.add_argument("--repeat", type=int, default=1, help="interleaved repetitions; the best of each is kept")
    p.add_argument("--out", default=None, help="where recordings go (default: a temporary folder)")
    p.add_argument("--cpu", action="store_true", help="also print µs of CPU per tick of each process, by role (steady state, from /proc)")
    p.add_argument("--no-dora", action="store_true", help="leave the dora-rs lockstep out (ratio_dora=n/a), e.g. without the bench extra")
    args = p.parse_args(argv)
    no_dora = "--no-dora" if args.no_dora else None
    if no_dora is None and (missing := dora_missing()) is not None:
        print(f"dora cannot run: {missing}; or pass --no-dora", file=sys.stderr)
        return 2
    out = Path(args.out or tempfile.mkdtemp(prefix="ardoise-bench-runs-"))
    rows = []
    print(f"lockstep ticks/s, {args.ticks} ticks, best of {args.repeat}; ratio_raw = ardoise / raw, ratio_dora = ardoise / dora (same run)")
    print("raw+codec: the raw lockstep doing ardoise's codec work per message (decode, step, encode), for reference; ratio_codec = raw+codec / raw")
    if no_dora:
        print(f"dora: skipped ({no_dora}), ratio_dora=n/a")
    else:
        from importlib.metadata import version

        print(f"dora: dora-rs {version('dora-rs')} dataflow, a master node and N replier nodes (Python), `dora run` (local mode)")
    print("row: N=<agents> off|rec (ardoise recording off / on); raw, raw+codec and dora are the same figures in both rows of an N")
    for n in args.agents:
        raw = codec_floor = plain = rec = dora = 0.0
        cpus: dict[str, dict[str, float]] = {"raw": {}, "raw+codec": {}, "dora": {}, "ardoise": {}, "ardoise+rec": {}}
        if no_dora:
            del cpus["dora"]
        for _ in range(args.repeat):  # interleave so that machine noise hits all of them alike
            raw = max(raw, raw_lockstep(n, args.ticks, cpu=cpus["raw"]))
            codec_floor = max(codec_floor, raw_lockstep(n, args.ticks, work=True, cpu=cpus["raw+codec"]))
            if not no_dora:
                dora = max(dora, dora_lockstep(n, args.ticks, cpu=cpus["dora"]))
            plain = max(plain, ardoise_lockstep(n, args.ticks, False, out, cpu=cpus["ardoise"]))
            rec = max(rec, ardoise_lockstep(n, args.ticks, True, out, cpu=cpus["ardoise+rec"]))
        d = None if no_dora else dora
        rows.append(
            {
                "agents": n,
                "raw": raw,
                "raw_codec": codec_floor,
                "dora": d,
                "ardoise": plain,
                "ardoise_recording": rec,
                "ratio_codec": codec_floor / raw,
                "ratio": plain / raw,
                "ratio_recording": rec / raw,
                "ratio_dora": None if d is None else plain / d,
                "ratio_dora_recording": None if d is None else rec / d,
                "dora_skipped": no_dora,
            }
        )
        print(_row(n, False, raw, codec_floor, d, plain), flush=True)
        print(_row(n, True, raw, codec_floor, d, rec), flush=True)
        if args.cpu:
            for label, roles in cpus.items():
                count = {"replier": n, "agent": n}
                total = sum(us * count.get(role, 1) for role, us in roles.items())
                parts = "  ".join(f"{role} {us:.0f}" + (f" (x{count[role]})" if role in count else "") for role, us in roles.items())
                print(f"    cpu µs/tick {label:<12} total {total:5.0f}:  {parts}", flush=True)
        rows[-1]["cpu_us_per_tick"] = cpus
    print(json.dumps(rows))
    return 0


if __name__ == "__main__":
    leave(main())  # zenoh's native threads must not outlive finalisation (bus/process.py)
