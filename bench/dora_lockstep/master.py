"""dora lockstep master: send tick t on ``tick`` to all N repliers, wait for their N replies, then tick t+1.

    master.py --n N --ticks T [--warmup W] [--out FILE]

It times T ticks after W untimed ones (process and dataflow start-up excluded, as the other rows
of bench/lockstep.py), prints the rate, and with ``--out`` writes ``{"ticks", "elapsed_s",
"ticks_per_s"}`` to FILE (whole: written beside it, then renamed). On exit its ``tick`` output
closes and the repliers end.
"""

import argparse
import json
import os
import sys
import time

import pyarrow as pa
from dora import Node

p = argparse.ArgumentParser()
p.add_argument("--n", type=int, required=True)
p.add_argument("--ticks", type=int, required=True)
p.add_argument("--warmup", type=int, default=20)
p.add_argument("--out", default=None)
args = p.parse_args()

node = Node()


def tick(t: int) -> None:
    node.send_output("tick", pa.array([t], type=pa.uint32()))
    got = 0
    while got < args.n:
        event = node.next(timeout=10)
        if event is None:
            sys.exit(f"dora lockstep master: no event in 10 s or stream closed at tick {t} ({got}/{args.n} replies)")
        if event["type"] == "INPUT":
            got += 1
        elif event["type"] in ("STOP", "ERROR"):
            sys.exit(f"dora lockstep master: {event['type']} at tick {t} ({got}/{args.n} replies): {event.get('error', '')}")


for t in range(args.warmup):
    tick(t)
t0 = time.perf_counter()
for t in range(args.ticks):
    tick(args.warmup + t)
elapsed = time.perf_counter() - t0
if args.out:
    with open(args.out + ".part", "w") as f:
        json.dump({"ticks": args.ticks, "elapsed_s": elapsed, "ticks_per_s": args.ticks / elapsed}, f)
    os.replace(args.out + ".part", args.out)
print(f"dora lockstep: N={args.n}, {args.ticks} ticks in {elapsed:.3f} s = {args.ticks / elapsed:.0f} ticks/s", flush=True)
