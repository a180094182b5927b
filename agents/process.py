"""``ardoise agent <name>``: one agent as its own OS process."""

from __future__ import annotations

import logging
import sys

from ardoise.agents.registry import build
from ardoise.agents.runner import AgentRunner
from ardoise.bus import process
from ardoise.bus.blackboard import Bus
from ardoise.bus.session import BusConfig
from ardoise.errors import ArdoiseError
from ardoise.spec import launch as launchfile

log = logging.getLogger("ardoise.agent")


def run(bus_config: BusConfig, run_id: str, name: str, kind: str, params: dict) -> int:
    try:
        agent = build(kind, params)
    except ArdoiseError as exc:
        log.error("%s", exc)
        return 2
    with Bus(bus_config, run_id, name) as bus:
        runner = AgentRunner(bus, name, agent, kind)
        process.on_signals(runner.stop)
        runner.start()
        process.settle()
        runner.wait()
        log.info("agent %s done after %d steps", name, runner.steps)
    return 0


def main(argv: list[str] | None = None) -> int:
    p = process.parser("ardoise agent", "run one agent of a launch file")
    p.add_argument("name")
    args = p.parse_args(argv)
    process.setup_logging(args.log_level)
    launch = launchfile.read_json(args.launch_json)
    entry = next((a for a in launch.spec.agents if a.name == args.name), None)
    if entry is None:
        log.error("no agent %r in %s; agents: %s", args.name, launch.source, ", ".join(a.name for a in launch.spec.agents))
        return 2
    return run(process.bus_from_args(args), launch.run_id, entry.name, entry.kind, dict(entry.params))


if __name__ == "__main__":
    sys.exit(main())
