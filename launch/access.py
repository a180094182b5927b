"""What each process of a run may read and write: the source of the access-control lists.

An agent's reads are the keys its snapshots hold (its declared ``reads`` and its own
memo) and the tick; its writes are its contribution, its announcement and its
rejections. A device writes its samples and, through its buttons, control requests.
The sim owns the world and writes everything; the recorder and the view read
everything. ``launch/security.py`` turns these into zenoh ACL rules, so a process that
tries to write a key it did not declare is refused by the router, below any ardoise
code it might bypass.

Key expressions here are relative to the run (``ardoise/<run>/``).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

from ardoise.agents import registry
from ardoise.agents.runner import snapshot_keys
from ardoise.bus import keys
from ardoise.spec import launch as launchfile

EVERYTHING = ("**",)
OPERATOR = "operator-tools"  # reserved (core/spec/limits.py), never an agent's name: the user of `ardoise panel` / `ardoise control` (and `ardoise view`)


@dataclass(frozen=True)
class Access:
    """The key expressions (relative to the run) a process subscribes to and publishes on."""

    reads: tuple[str, ...]
    writes: tuple[str, ...]


def _own(name: str) -> tuple[str, ...]:
    return (keys.REJECTED(name).name, keys.LOG(name).name)


def agent_access(entry: launchfile.AgentEntry, base_dir: str) -> Access:
    """An agent's access, from the agent itself (its reads may depend on its parameters)."""
    if base_dir not in sys.path:
        sys.path.insert(0, base_dir)  # a user's module:Class next to the launch file
    agent = registry.build(entry.kind, dict(entry.params))
    reads = tuple(sorted({keys.TICK.name, *(k.name for k in snapshot_keys(agent, entry.name))}))
    writes = (keys.CONTRIBUTION(entry.name).name, keys.AGENT_INFO(entry.name).name, *_own(entry.name))
    return Access(reads, writes)


def device_access(entry: launchfile.DeviceEntry) -> Access:
    samples = (keys.DEVICE(entry.name).name, keys.MOCAP(entry.name).name)  # 6-DOF samples or mocap frames (a recording may hold either)
    writes = (*samples, *((keys.CONTROL_REQUEST.name,) if entry.buttons else ()), *_own(entry.name))
    return Access((keys.TICK.name, keys.CONTROL.name), writes)


def of_launch(launch: launchfile.Launch) -> dict[str, Access]:
    """Every process of ``launch`` (and the operator's tools) with its access."""
    s = launch.spec
    out = {
        "sim": Access(EVERYTHING, EVERYTHING),
        "recorder": Access(EVERYTHING, (keys.RECORDER_ACK.name, *_own("recorder"))),
        "view": Access(EVERYTHING, _own("view")),
        OPERATOR: Access(EVERYTHING, (keys.CONTROL_REQUEST.name, *_own(OPERATOR))),
    }
    for a in s.agents:
        out[a.name] = agent_access(a, launch.base_dir)
    for d in s.devices:
        out[d.name] = device_access(d)
    return out
