"""What the master needs of a world: the protocol the rigid and the physical worlds implement.

Like pink's ``Task``: a few abstract members, whose docstrings carry the units, and one
concrete method built on them (:meth:`WorldModel.published`), so that the master only
publishes what the world reports and never probes it for optional members.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping

from ardoise.bus import keys
from ardoise.bus import messages as m
from ardoise.sim.tick import Displacement, JointDisplacement


class WorldModel(ABC):
    """The state the sim owns. ``version`` increases whenever a body moves (the master
    publishes the world's keys only then); ``scene`` is the scene it was built from."""

    scene: m.Scene
    version: int

    @abstractmethod
    def apply(self, displacements: Mapping[str, Displacement | JointDisplacement]) -> list[str]:
        """Apply one tick's combined, normalised displacements (translations [m], rotation
        vectors [rad], joint increments [rad]); returns the keys that moved no body."""

    def advance(self, tick: int, control: m.ControlState, latest: Callable[[str], bytes | None]) -> None:
        """The world's own dynamics from ``tick`` to ``tick + 1``, after :meth:`apply`, with the
        live control and the latest published payload of any key (``latest(name)``); a rigid
        world has none. Raises :class:`~ardoise.errors.ArdoiseError` when it cannot go on."""

    @abstractmethod
    def poses(self, tick: int) -> m.Poses:
        """Every movable body's pose [m, quaternion x y z w] as of ``tick``."""

    @abstractmethod
    def joints(self, tick: int) -> m.Joints | None:
        """The articulated bodies' joint positions [rad] as of ``tick``, or None without any."""

    @abstractmethod
    def collision_status(self, tick: int) -> m.Collision:
        """Contacts, clearance [m] and penetration [m] as of ``tick``."""

    def extra_state(self, tick: int) -> list[tuple[keys.Key[m.Message], m.Message]]:
        """Further blackboard values this kind of world publishes (the physics mode's state)."""
        return []

    @abstractmethod
    def reached(self) -> bool:
        """Whether the scene's goal holds now."""

    @abstractmethod
    def outcome(self, ticks: int) -> m.Outcome:
        """The run's outcome after ``ticks`` ticks."""

    def published(self, tick: int) -> list[tuple[keys.Key[m.Message], m.Message]]:
        """The blackboard values of ``tick``, in the order the master publishes them."""
        out: list[tuple[keys.Key[m.Message], m.Message]] = [(keys.POSES, self.poses(tick))]
        joints = self.joints(tick)
        if joints is not None:
            out.append((keys.JOINTS, joints))
        out.append((keys.COLLISION, self.collision_status(tick)))
        out.extend(self.extra_state(tick))
        return out
