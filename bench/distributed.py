"""Multi-host tick rate: agents split over two namespaced hosts against all on one host, side by side.

Two Linux network namespaces joined by a veth pair stand for two machines (root and
iproute2 needed; the bench makes and removes them). The same lockstep run (N idle
agents, recording on) is launched, interleaved, ``--repeat`` times as:

* **one machine**: the default one-machine launch (zenoh peers, the sim as hub), in host a;
* **one host, routed**: a launch file with one host: the router and processes of a
  multi-host run, all in host a;
* **two hosts**: half the agents on host b, over the veth link;

each with security off (the processes of both hosts are peers of one mesh, introduced by the
sim's host's router: a message between hosts takes one TCP hop, no router) and on (mutual TLS between the
routers, user/password, access control, the default across hosts: the processes are clients of
their host's router, which filters every message, so traffic between hosts crosses both routers).

It prints ticks per second (the sim's own measurement of its run loop) and the ratios
two hosts / one host. Then, unless ``--no-view``, the live view's cost on tick rate
(``bench/view_cost.py``). The machine is shared and noisy: compare ratios within one run.

Run: ``sudo python bench/distributed.py`` (as root).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.integration.netns import TwoHosts, skip_reason  # noqa: E402

SCENE = """
name: bench
leader: body
bodies:
  - {name: body, shape: {type: sphere, radius: 0.1}, position: [0.0, 0.0, 0.0], static: false}
target: {position: [100.0, 0.0, 0.0], tolerance_m: 0.01}
"""


def _launch(folder: Path, hosts: TwoHosts | None, n: int, ticks: int, split: bool, security: str | None) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "scene.yaml").write_text(SCENE)
    lines = [f"run: dist\nmode: lockstep\nmax_ticks: {ticks}\nscene: scene.yaml\nstop_on_goal: false\nrecord: {{enabled: true}}"]
    if hosts is not None:
        lines.append(f"hosts:\n  a: {{address: {hosts.a.address}}}" + (f"\n  b: {{address: {hosts.b.address}}}" if split else "") + "\nsim_host: a")
        if security is not None:
            lines.append(f"security: {security}")
    agents = []
    for i in range(n):
        host = ", host: b" if split and i % 2 == 1 else ""
        agents.append(f"  - {{name: a{i}, kind: idle{host}}}")
    lines.append("agents:\n" + "\n".join(agents))
    path = folder / "launch.yaml"
    path.write_text("\n".join(lines) + "\n")
    return path


def _ticks_per_s(log: str) -> float:
    m = re.search(r"wall time +[\d.]+ s \(run loop, ([\d.]+) ticks/s\)", log)  # the outcome `ardoise launch` prints
    if not m:
        raise RuntimeError("the run printed no outcome:\n" + log[-3000:])
    return float(m.group(1))


def one_run(hosts: TwoHosts, folder: Path, n: int, ticks: int, shape: str) -> float:
    """ticks/s of one run of ``shape``: machine, routed, two, two-secure."""
    split = shape.startswith("two")
    off, on = "{tls: false, auth: false, acl: false}", "{tls: true, auth: true, acl: true}"
    security = {"machine": None, "routed": off, "two": off, "routed-secure": on, "two-secure": on}[shape]
    path = _launch(folder / shape, None if shape == "machine" else hosts, n, ticks, split, security)
    if shape.endswith("-secure") and not (folder / shape / "certs").exists():
        subprocess.run([sys.executable, "-m", "ardoise.cli", "certs", str(path)], check=True, capture_output=True)
    out = folder / shape / "runs"
    host_flag = [] if shape == "machine" else ["--host", "a"]
    b = None
    if split:
        b = subprocess.Popen(hosts.b.ardoise("launch", str(path), "--host", "b", "--out", str(out), "--quiet"), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        p = subprocess.run(hosts.a.ardoise("launch", str(path), *host_flag, "--out", str(out), "--no-report"), capture_output=True, text=True, timeout=600)
    finally:
        if b is not None:
            try:
                b.wait(timeout=60)
            except subprocess.TimeoutExpired:
                b.kill()
    return _ticks_per_s(p.stdout + p.stderr)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--ticks", type=int, default=3000)
    p.add_argument("--agents", type=int, default=6)
    p.add_argument("--repeat", type=int, default=3, help="interleaved repetitions; the median of each is kept")
    p.add_argument("--no-view", action="store_true", help="skip the live view's cost")
    p.add_argument("--view-ticks", type=int, default=20000, help="ticks of each run of the view's cost (longer: steadier)")
    p.add_argument("--shapes", default="machine,routed,two,routed-secure,two-secure", help="which layouts (comma-separated)")
    args = p.parse_args(argv)
    reason = skip_reason()
    if reason is not None:
        print(f"distributed bench not run: {reason}")
        return 2
    shapes = [s for s in ["machine", "routed", "two", "routed-secure", "two-secure"] if s in args.shapes.split(",")]
    hosts = TwoHosts(f"bd{os.getpid() % 100000}", 30 + os.getpid() % 200).create()
    figures: dict[str, list[float]] = {s: [] for s in shapes}
    try:
        folder = Path(tempfile.mkdtemp(prefix="ardoise-bench-dist-"))
        for _ in range(args.repeat):  # interleaved, so that machine noise hits every shape alike
            for s in shapes:
                figures[s].append(one_run(hosts, folder, args.agents, args.ticks, s))
    finally:
        hosts.remove()
    med = {s: sorted(v)[len(v) // 2] for s, v in figures.items()}
    print(f"lockstep ticks/s, {args.agents} idle agents ({args.agents // 2} on host b when split), {args.ticks} ticks, recording on, median of {args.repeat}")
    print(f"{'shape':<40} {'ticks/s':>8} {'/machine':>9} {'/one host, same security':>25}")
    labels = {
        "machine": "one machine (peers, sim as hub)",
        "routed": "one host, its router, security off",
        "two": "two hosts, security off",
        "routed-secure": "one host, its router, TLS + auth + ACL",
        "two-secure": "two hosts, TLS + auth + ACL",
    }
    same = {"two": "routed", "two-secure": "routed-secure"}
    for s in shapes:
        base = med.get(same.get(s, s))
        rel = f"{med[s] / base:>25.2f}" if base else f"{'':>25}"
        print(f"{labels[s]:<40} {med[s]:>8.0f} {med[s] / med['machine'] if 'machine' in med else float('nan'):>9.2f} {rel}")
    result = {"ticks_per_s": med, "all": figures}
    if not args.no_view:
        from bench.view_cost import measure

        view = measure(args.view_ticks, args.repeat)
        result["view"] = view
        print("live view:", json.dumps(view))
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
