"""Attraction agent (paper, section 3.2): pull the leading body toward the target.

Like Khatib's attractive potential it ignores the environment; its request on
the leading body is the remaining position and orientation error, in units of
Δ_pos and Δ_or (so one full Δ step when far away, the exact remainder near).
"""

from __future__ import annotations

import numpy as np

from ardoise.agents.base import Contribution, Snapshot
from ardoise.agents.geometry import leader_pose, rotation_error, toward
from ardoise.bus import keys
from ardoise.bus import messages as m
from ardoise.errors import InvalidParameter


class Attraction:
    reads = (keys.SCENE, keys.POSES, keys.CONTROL)
    writes = (keys.LEADER_MOTION,)

    def __init__(self, gain: float = 1.0, orientation_gain: float = 1.0) -> None:
        if not 0.0 < gain <= 10.0:
            raise InvalidParameter(f"gain must be in (0, 10], got {gain}")
        if not 0.0 <= orientation_gain <= 10.0:
            raise InvalidParameter(f"orientation_gain must be in [0, 10], got {orientation_gain}")
        self.gain = gain
        self.orientation_gain = orientation_gain

    def step(self, snapshot: Snapshot) -> Contribution:
        scene: m.Scene = snapshot[keys.SCENE]
        pose = leader_pose(scene, snapshot[keys.POSES])
        target = scene.target.pose
        dp = np.asarray(target.position) - np.asarray(pose.position)
        dr = rotation_error(pose.orientation, target.orientation)
        return Contribution(
            {
                keys.LEADER_MOTION: m.Motion(
                    translation=toward(dp, snapshot.delta_pos, self.gain),
                    rotation=toward(dr, snapshot.delta_or, self.orientation_gain),
                )
            }
        )
