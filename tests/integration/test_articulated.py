"""An articulated manikin end to end: trunk moved by attraction, head by a user agent, as processes.

sim (manikin model, skin vs scene) ──world/poses, world/joints──▶ attraction, look-left
attraction ──motion/leader──▶ sim          look-left ──joints/manikin──▶ sim
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from ardoise.bus.mcapfile import read
from ardoise.sim.model.models import build

from .conftest import MANIKIN_ROOM, cli, write_launch

SCENE = MANIKIN_ROOM

LOOK = """
from ardoise.agents.base import Contribution
from ardoise.bus import keys
from ardoise.bus import messages as m
from ardoise.sim.model.models import build


class LookLeft:
    '''Turns the head's axial rotation to the left, always (the world clamps it at its limit).'''
    reads = (keys.JOINTS,)
    writes = (keys.JOINT_MOTION("manikin"),)

    def __init__(self):
        model = build("manikin")
        self.yaw = model.names[model.head_index][2]

    def step(self, snapshot):
        return Contribution({keys.JOINT_MOTION("manikin"): m.JointMotion(deltas={self.yaw: 1.0})})
"""


def test_manikin_walks_to_the_target_turning_its_head_and_replays(tmp_path: Path) -> None:
    """Attraction brings the manikin's trunk to the target; the head turns left up to its 70° limit; the run replays bit-exact."""
    path = write_launch(
        tmp_path / "m",
        "run: manikin\nmax_ticks: 400\nscene: scene.yaml\ndelta_pos: 0.01\ndelta_or: 0.02\nagents:\n  - {name: attraction, kind: attraction}\n  - {name: look, kind: 'user_agents:LookLeft'}\n",
        scene=SCENE,
        files={"user_agents.py": LOOK},
    )
    rec = tmp_path / "m.mcap"
    p = cli("launch", str(path), "--out", str(tmp_path / "runs"), "--record", str(rec), "--quiet")
    assert p.returncode == 0, p.stdout
    assert "reached          True" in p.stdout
    r = read(rec)
    model = build("manikin")
    q = json.loads(r.topic("world/joints")[-1].payload)["positions"]["manikin"]
    assert q[model.head_index.start + 2] == math.radians(70)
    assert all(not json.loads(x.payload)["in_collision"] for x in r.topic("world/collision"))
    v = cli("replay", str(rec), "--verify", "--out", str(tmp_path / "replays"))
    assert v.returncode == 0, v.stdout + v.stderr
