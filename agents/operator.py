"""Operator agent (paper, section 3.2): a person on a 6-DOF device moves the leading body.

The device bridge publishes samples with axes normalised to [-1, 1]; the
master latches them into ``input/<device>`` at tick boundaries. This agent
turns the latched sample into a request on the leading body, normalised like
every other agent's (a full deflection is one Δ_pos / Δ_or step).
"""

from __future__ import annotations

from ardoise.agents.base import Contribution, Snapshot
from ardoise.bus import keys
from ardoise.bus import messages as m
from ardoise.errors import InvalidParameter


class Operator:
    writes = (keys.LEADER_MOTION,)

    def __init__(self, device: str = "spacemouse", gain: float = 1.0, rotation_gain: float = 1.0) -> None:
        if gain < 0 or rotation_gain < 0:
            raise InvalidParameter(f"gains must be >= 0, got gain={gain}, rotation_gain={rotation_gain}")
        self.input = keys.INPUT(device)
        self.reads = (self.input,)
        self.gain, self.rotation_gain = gain, rotation_gain

    def step(self, snapshot: Snapshot) -> Contribution:
        if self.input not in snapshot:
            return Contribution()
        s = snapshot[self.input].sample
        t = tuple(self.gain * v for v in s.translation)
        r = tuple(self.rotation_gain * v for v in s.rotation)
        if not any(t) and not any(r):
            return Contribution()
        return Contribution({keys.LEADER_MOTION: m.Motion(translation=t, rotation=r)})
