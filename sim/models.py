"""The articulated models a scene can name (``shape: {type: articulated, model: ...}``).

Every process builds the same model from the same data (example-robot-data,
offline), so a body's joint vector means the same thing everywhere.
"""

from __future__ import annotations

from functools import lru_cache

from ardoise.errors import InvalidParameter
from ardoise.sim.kinematics import KinematicBody

MODELS = ("manikin", "manikin_bottle", "mobile_manipulator")


@lru_cache(maxsize=None)
def build(name: str) -> KinematicBody:
    """The model called ``name`` (one instance per process: its FK cache is not thread-safe)."""
    if name == "manikin":
        from ardoise.sim.manikin import Manikin

        return Manikin()
    if name == "manikin_bottle":  # the manikin holding an oxygen bottle in its right hand
        from ardoise.sim.manikin import OXYGEN_BOTTLE, Manikin

        return Manikin(carry=OXYGEN_BOTTLE)
    if name == "mobile_manipulator":
        from ardoise.sim.robot import MobileManipulator

        return MobileManipulator()
    raise InvalidParameter(f"unknown articulated model {name!r}; expected one of {', '.join(MODELS)}")
