"""Small agents for tests, benchmarks and examples: idle, constant push."""

from __future__ import annotations

from ardoise.agents.base import Contribution, Snapshot
from ardoise.bus import keys
from ardoise.bus import messages as m


class Idle:
    """Answers every tick it is due with an empty contribution (benchmarks)."""

    reads: tuple = ()
    writes = (keys.LEADER_MOTION,)

    def step(self, snapshot: Snapshot) -> Contribution:
        return Contribution()


class Constant:
    """Pushes the leading body with a constant normalised motion."""

    reads: tuple = ()
    writes = (keys.LEADER_MOTION,)

    def __init__(self, translation: list[float] = (1.0, 0.0, 0.0), rotation: list[float] = (0.0, 0.0, 0.0)) -> None:
        self.motion = m.Motion(translation=tuple(map(float, translation)), rotation=tuple(map(float, rotation)))

    def step(self, snapshot: Snapshot) -> Contribution:
        return Contribution({keys.LEADER_MOTION: self.motion})
