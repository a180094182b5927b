"""``ardoise device <name>``: one device bridge as its own process (see ``bridge.py``)."""

from __future__ import annotations

import logging
import sys

from ardoise.bus import process
from ardoise.bus.blackboard import Bus
from ardoise.devices.bridge import DeviceBridge
from ardoise.devices.sources import button_actions, source_for
from ardoise.errors import ArdoiseError
from ardoise.spec import launch as launchfile


def main(argv: list[str] | None = None) -> int:
    p = process.parser("ardoise device", "a device bridge: replays an input track")
    p.add_argument("name")
    args = p.parse_args(argv)
    process.setup_logging(args.log_level)
    log = logging.getLogger("ardoise.device")
    launch = launchfile.read_json(args.launch_json)
    entry = next((d for d in launch.spec.devices if d.name == args.name), None)
    if entry is None:
        log.error("no device %r in %s", args.name, launch.source)
        return 2
    try:
        source = source_for(entry)
        actions = button_actions(entry)
    except ArdoiseError as exc:
        log.error("%s", exc)
        return 2
    with Bus(process.bus_from_args(args), launch.run_id, entry.name) as bus:
        bridge = DeviceBridge(bus, entry.name, source, launchfile.device_lockstep(launch.spec, entry), actions)
        process.on_signals(bridge.done.set)
        return bridge.run()


if __name__ == "__main__":
    sys.exit(main())
