"""Is the segment from an eye to a target cut by the bodies of a scene? (python-fcl)

The sight line is a thin capsule (radius ``radius_m``, 1 mm by default) around
the segment from the eye to the target, shortened by ``target_margin_m`` (1 cm)
at the target end, so that the surface the target is mounted on does not count
as hiding it. It is tested against the scene's rigid bodies: static ones at
their scene pose, movable ones at the pose given (their scene pose otherwise),
and, optionally, the skins of articulated bodies (``skins``, the fcl objects of
``KinematicBody.collision_objects(q)``). Articulated bodies of the scene are not
tested unless their skin is passed.

:meth:`Sightline.blocked` asks ``fcl.collide`` once per body. A surface mesh
(a non-convex ``fcl.BVHModel``) is a surface: a sight line wholly inside it,
crossing no triangle, is not blocked by it.

:meth:`Sightline.blocked_length` measures how much of the segment lies inside
bodies, body by body, by bisection on ``fcl.collide`` of sub-segments: the
segment ``[0, s]`` touches a body for every ``s`` past the first entry point,
and ``[s, 1]`` for every ``s`` before the last exit point, so both are found by
bisection to ``tolerance_m``. The capsule used there has radius
``LENGTH_RADIUS_M`` (1 µm), so a crossing reads its true length to within a few
µm (the 1 mm capsule would add its diameter). For a convex body (box, sphere,
cylinder, convex mesh) the part inside is that one interval, exact; for a
surface mesh it is the span from the first entry to the last exit, an upper
bound when the segment leaves and re-enters it. The intervals of all bodies
are merged, so bodies that overlap are not counted twice.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence

import fcl
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ardoise.bus.messages import Articulated, Pose, Scene
from ardoise.errors import InvalidParameter
from ardoise.sim.geometry.collision import fcl_geometry, fcl_transform

SEGMENT_RADIUS_M = 0.001  # radius of the sight-line capsule [m]
TARGET_MARGIN_M = 0.01  # the sight line stops this short of the target [m]
LENGTH_RADIUS_M = 1e-6  # radius of the capsule that measures lengths inside bodies [m]
LENGTH_TOLERANCE_M = 1e-6  # bisection tolerance of blocked_length [m]

FloatArray = NDArray[np.float64]
_REQUEST = fcl.CollisionRequest()


class Sightline:
    """Sight-line tests against the bodies of ``scene``.

    ``exclude`` names bodies that never block (the viewer itself, the object
    being looked at). Not thread-safe: movable bodies are moved in place.
    """

    def __init__(
        self,
        scene: Scene,
        exclude: Iterable[str] = (),
        radius_m: float = SEGMENT_RADIUS_M,
        target_margin_m: float = TARGET_MARGIN_M,
    ) -> None:
        if not (math.isfinite(radius_m) and radius_m > 0.0):
            raise InvalidParameter(f"radius_m must be a positive length [m], got {radius_m}")
        if not (math.isfinite(target_margin_m) and target_margin_m >= 0.0):
            raise InvalidParameter(f"target_margin_m must be a length >= 0 [m], got {target_margin_m}")
        names = [b.name for b in scene.bodies]
        unknown = sorted(set(exclude) - set(names))
        if unknown:
            raise InvalidParameter(f"cannot exclude {unknown}: not bodies of scene `{scene.name}`; bodies: {names}")
        skip = set(exclude)
        self._radius, self._margin = radius_m, target_margin_m
        self._bodies = [b for b in scene.bodies if b.name not in skip and not isinstance(b.shape, Articulated)]
        self._objects = {b.name: fcl.CollisionObject(fcl_geometry(b.shape), fcl_transform(b.pose)) for b in self._bodies}
        self._movable = {b.name: b.pose for b in self._bodies if not b.static}

    @property
    def bodies(self) -> tuple[str, ...]:
        """The rigid bodies tested, in scene order."""
        return tuple(b.name for b in self._bodies)

    def segment(self, eye: ArrayLike, target: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """The tested segment: from ``eye`` to ``target`` less the target margin, as (start, end) [m].

        A target closer than the margin gives an empty segment (start == end)."""
        a, b = _point(eye, "eye"), _point(target, "target")
        d = b - a
        length = float(np.linalg.norm(d))
        keep = max(length - self._margin, 0.0)
        return a, (a + d * (keep / length) if length > 0.0 else a.copy())

    def blocked(
        self,
        eye: ArrayLike,
        target: ArrayLike,
        poses: Mapping[str, Pose] | None = None,
        skins: Mapping[str, Sequence[fcl.CollisionObject]] | None = None,
    ) -> list[str]:
        """The names of the bodies that cut the sight line from ``eye`` to ``target``, in scene order
        (then the skins, in the order given).

        ``poses`` places movable bodies (their scene pose where missing); ``skins``
        adds articulated bodies as lists of placed fcl objects.
        """
        a, b = self.segment(eye, target)
        line = _capsule(a, b, self._radius)
        return [name for name, objects in self._placed(poses, skins) if any(fcl.collide(line, o, _REQUEST, fcl.CollisionResult()) for o in objects)]

    def blocked_length(
        self,
        eye: ArrayLike,
        target: ArrayLike,
        poses: Mapping[str, Pose] | None = None,
        skins: Mapping[str, Sequence[fcl.CollisionObject]] | None = None,
        tolerance_m: float = LENGTH_TOLERANCE_M,
    ) -> float:
        """Length of the sight line inside bodies [m] (see the module docstring for the method)."""
        if not (math.isfinite(tolerance_m) and tolerance_m > 0.0):
            raise InvalidParameter(f"tolerance_m must be a positive length [m], got {tolerance_m}")
        a, b = self.segment(eye, target)
        length = float(np.linalg.norm(b - a))
        if length == 0.0:
            return 0.0
        intervals = []
        for _name, objects in self._placed(poses, skins):
            for obj in objects:
                span = _inside(a, b, length, obj, tolerance_m)
                if span is not None:
                    intervals.append(span)
        return _union_length(intervals) * length

    def _placed(self, poses: Mapping[str, Pose] | None, skins: Mapping[str, Sequence[fcl.CollisionObject]] | None) -> list[tuple[str, Sequence[fcl.CollisionObject]]]:
        poses = poses or {}
        for name, pose in self._movable.items():
            self._objects[name].setTransform(fcl_transform(poses.get(name, pose)))
        out: list[tuple[str, Sequence[fcl.CollisionObject]]] = [(b.name, (self._objects[b.name],)) for b in self._bodies]
        out += [(name, tuple(objects)) for name, objects in (skins or {}).items()]
        return out


def _point(p: ArrayLike, name: str) -> FloatArray:
    a = np.asarray(p, dtype=float)
    if a.shape != (3,) or not np.isfinite(a).all():
        raise InvalidParameter(f"expected {name} as 3 finite coordinates [m], got {np.asarray(p).tolist()}")
    return a


def _capsule(a: FloatArray, b: FloatArray, radius: float) -> fcl.CollisionObject:
    """A capsule of ``radius`` around the segment a → b (a sphere when a == b)."""
    d = b - a
    length = float(np.linalg.norm(d))
    if length < 1e-12:
        return fcl.CollisionObject(fcl.Sphere(radius), fcl.Transform(a))
    return fcl.CollisionObject(fcl.Capsule(radius, length), fcl.Transform(_z_to(d / length), (a + b) / 2))


def _z_to(u: FloatArray) -> FloatArray:
    """A rotation matrix taking +z to the unit vector ``u``."""
    z = np.array([0.0, 0.0, 1.0])
    c = float(z @ u)
    if c < -1.0 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])  # half a turn about x
    v = np.cross(z, u)
    k = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return np.eye(3) + k + k @ k / (1.0 + c)


def _inside(a: FloatArray, b: FloatArray, length: float, obj: fcl.CollisionObject, tol: float) -> tuple[float, float] | None:
    """(first entry, last exit) along a → b as fractions of its length, or None when it misses ``obj``."""

    def touches(s0: float, s1: float) -> bool:
        line = _capsule(a + (b - a) * s0, a + (b - a) * s1, LENGTH_RADIUS_M)
        return bool(fcl.collide(line, obj, _REQUEST, fcl.CollisionResult()))

    if not touches(0.0, 1.0):
        return None
    step = tol / length
    lo, hi = 0.0, 1.0  # entry: [0, lo] is free, [0, hi] touches
    if touches(0.0, 0.0):
        hi = 0.0
    while hi - lo > step:
        mid = (lo + hi) / 2
        lo, hi = (lo, mid) if touches(0.0, mid) else (mid, hi)
    entry = hi
    lo, hi = 0.0, 1.0  # exit: [lo, 1] touches, [hi, 1] is free
    if touches(1.0, 1.0):
        lo = 1.0
    while hi - lo > step:
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if touches(mid, 1.0) else (lo, mid)
    return entry, max(lo, entry)


def _union_length(intervals: list[tuple[float, float]]) -> float:
    total, end = 0.0, -math.inf
    for lo, hi in sorted(intervals):
        if hi <= end:
            continue
        total += hi - max(lo, end)
        end = hi
    return total
