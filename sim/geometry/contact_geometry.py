"""What the unilateral constraints act on: contact points of the manikin, and the obstacles (``constraints.py``).

* :class:`Contact`: a point of a frame at a signed distance from an obstacle, with the
  obstacle's outward normal; :class:`SelfContact`: two points of two skin parts.
* :class:`ContactPoint`: a candidate point of the skin.
* :class:`HalfSpace` and :class:`Box`: obstacles with an exact signed distance and normal.

Lengths in metres, world axes; arrays are read-only once checked.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ardoise.errors import InvalidParameter

FloatArray = NDArray[np.float64]


def _vec3(x: ArrayLike, name: str) -> FloatArray:
    a = np.array(x, dtype=float)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise InvalidParameter(f"expected {name} to be a finite (3,) vector but got {a.tolist()}")
    a.setflags(write=False)
    return a


def _unit(x: ArrayLike, name: str) -> FloatArray:
    a = _vec3(x, name)
    n = float(np.linalg.norm(a))
    if n < 1e-12:
        raise InvalidParameter(f"{name} must not be zero")
    out = a / n
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class Contact:
    """Point ``offset`` [m, frame coordinates] of ``frame`` at signed distance ``distance`` [m].

    ``normal`` (world) points out of the obstacle; ``distance < 0`` is a penetration.
    """

    frame: str
    offset: FloatArray
    normal: FloatArray
    distance: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "offset", _vec3(self.offset, "contact offset"))
        object.__setattr__(self, "normal", _unit(self.normal, "contact normal"))

    @classmethod
    def trusted(cls, frame: str, offset: FloatArray, normal: FloatArray, distance: float) -> Contact:
        """A contact from arrays the caller guarantees: finite (3,) offset, unit (3,) normal (no checks, no copies)."""
        c = object.__new__(cls)
        object.__setattr__(c, "frame", frame)
        object.__setattr__(c, "offset", offset)
        object.__setattr__(c, "normal", normal)
        object.__setattr__(c, "distance", distance)
        return c


@dataclass(frozen=True)
class ContactPoint:
    """A candidate point of the manikin's skin: ``offset`` [m] in ``frame``'s coordinates."""

    frame: str
    offset: FloatArray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        object.__setattr__(self, "offset", _vec3(self.offset, "contact offset"))


@dataclass(frozen=True)
class HalfSpace:
    """The obstacle ``{p : normal·(p − point) < 0}``: a floor or an (unbounded) table top."""

    point: FloatArray
    normal: FloatArray

    def __post_init__(self) -> None:
        object.__setattr__(self, "point", _vec3(self.point, "half-space point"))
        object.__setattr__(self, "normal", _unit(self.normal, "half-space normal"))

    def signed_distance(self, p: FloatArray) -> tuple[float, FloatArray]:
        """``(d [m], outward normal)`` of world point ``p``; d < 0 inside."""
        return float(self.normal @ (p - self.point)), self.normal


@dataclass(frozen=True)
class Box:
    """A box: ``center`` [m], ``half_extents`` [m], ``rotation`` (3×3, box to world)."""

    center: FloatArray
    half_extents: FloatArray
    rotation: FloatArray = field(default_factory=lambda: np.eye(3))

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _vec3(self.center, "box center"))
        h = _vec3(self.half_extents, "box half extents")
        if np.any(h <= 0.0):
            raise InvalidParameter(f"box half extents must be > 0 m, got {h.tolist()}")
        object.__setattr__(self, "half_extents", h)
        R = np.array(self.rotation, dtype=float)
        if R.shape != (3, 3) or not np.allclose(R.T @ R, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0:
            raise InvalidParameter(f"box rotation must be a 3×3 rotation matrix, got {R.tolist()}")
        R.setflags(write=False)
        object.__setattr__(self, "rotation", R)

    def signed_distance(self, p: FloatArray) -> tuple[float, FloatArray]:
        """``(d [m], outward normal)``: to the closest point outside, to the closest face inside (d < 0)."""
        local = self.rotation.T @ (p - self.center)
        over = np.abs(local) - self.half_extents
        if np.any(over > 0.0):
            diff = local - np.clip(local, -self.half_extents, self.half_extents)
            d = float(np.linalg.norm(diff))
            return d, self.rotation @ (diff / d)
        k = int(np.argmax(over))
        n = np.zeros(3)
        n[k] = 1.0 if local[k] >= 0.0 else -1.0
        return float(over[k]), self.rotation @ n


Obstacle = HalfSpace | Box


@dataclass(frozen=True)
class SelfContact:
    """Two skin parts close to each other: point ``offset_a`` of ``frame_a`` and ``offset_b`` of ``frame_b``
    [m, frame coordinates] at signed distance ``distance`` [m]; ``normal`` (world) points from b to a."""

    frame_a: str
    offset_a: FloatArray
    frame_b: str
    offset_b: FloatArray
    normal: FloatArray
    distance: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "offset_a", _vec3(self.offset_a, "self-contact offset a"))
        object.__setattr__(self, "offset_b", _vec3(self.offset_b, "self-contact offset b"))
        object.__setattr__(self, "normal", _unit(self.normal, "self-contact normal"))

    @classmethod
    def trusted(cls, frame_a: str, offset_a: FloatArray, frame_b: str, offset_b: FloatArray, normal: FloatArray, distance: float) -> SelfContact:
        """A self-contact from arrays the caller guarantees: finite (3,) offsets, unit (3,) normal (no checks)."""
        c = object.__new__(cls)
        for name, value in (("frame_a", frame_a), ("offset_a", offset_a), ("frame_b", frame_b), ("offset_b", offset_b), ("normal", normal), ("distance", distance)):
            object.__setattr__(c, name, value)
        return c
