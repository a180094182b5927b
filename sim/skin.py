"""Collision of an articulated body's skin against the rest of a scene (python-fcl).

The skin is the model's collision parts (capsules, boxes) placed by forward
kinematics at ``q``; the measure is the same as for a rigid leader
(``collision.py``): penetration depth when touching, clearance when free.

A broad phase of bounding spheres skips the exact distance of a (part,
obstacle) pair that cannot be closer than a horizon: the repulsion agent only
needs distances below its margin, and most parts are far from everything.
"""

from __future__ import annotations


import math

import fcl
import numpy as np
from numpy.typing import ArrayLike

from ardoise.bus.messages import Articulated, Cylinder, Scene
from ardoise.sim.collision import CollisionMeasure, fcl_geometry, fcl_transform, pair_distance, summarise
from ardoise.sim.kinematics import KinematicBody


class SkinCollision:
    """The skin of ``body`` (the articulated body ``name`` of ``scene``) against every rigid body."""

    def __init__(self, scene: Scene, name: str, body: KinematicBody) -> None:
        self.body = body
        self._others = []
        for b in scene.bodies:
            if b.name == name or isinstance(b.shape, Articulated):
                continue
            geometry = fcl_geometry(b.shape)
            obj = fcl.CollisionObject(geometry, fcl_transform(b.pose))
            self._others.append((b.name, obj, isinstance(geometry, fcl.BVHModel), _bound(b.shape, b.pose)))
        self._radii = [_part_radius(g) for g in body.part_geometries]

    def _pairs(self, q: ArrayLike, horizon_m: float):  # type: ignore[no-untyped-def]
        skin = self.body.collision_objects(np.asarray(q, float))
        for (_frame, part), radius in zip(skin, self._radii):
            centre = np.asarray(part.getTranslation(), float)
            for name, obj, surface, distance_to in self._others:
                bound = distance_to(centre) - radius
                if bound > horizon_m:
                    yield name, bound, False  # a lower bound: farther than anything that matters
                else:
                    yield (name, *pair_distance(part, obj, surface, True))

    def measure(self, q: ArrayLike) -> CollisionMeasure:
        """Exact: every pair's distance (the clearance reported to people is not a bound)."""
        return summarise(self._pairs(q, math.inf))

    def signed_distance(self, q: ArrayLike, horizon_m: float = math.inf) -> float:
        """Clearance when free, minus the deepest penetration when touching [m].

        With ``horizon_m``, pairs farther apart than it are not computed exactly:
        the result is exact below the horizon and a lower bound above it.
        """
        r = summarise(self._pairs(q, horizon_m))
        return -r.penetration_m if r.in_collision else r.clearance_m


def _part_radius(geometry) -> float:  # type: ignore[no-untyped-def]
    """Radius of a sphere around a skin part, centred at its origin [m]."""
    if isinstance(geometry, fcl.Capsule):
        return geometry.radius + geometry.lz / 2
    if isinstance(geometry, fcl.Box):
        return float(np.linalg.norm(geometry.side)) / 2
    return math.inf  # unknown: never skipped


def _bound(shape, pose):  # type: ignore[no-untyped-def]
    """A function giving a lower bound of the distance from a point to the obstacle [m]:
    exact for a box (the point clamped into it), through a bounding sphere otherwise."""
    from ardoise.bus.messages import Box, Mesh, Sphere
    from ardoise.sim.rotations import quat_to_matrix

    centre = np.asarray(pose.position, float)
    rotation = quat_to_matrix(pose.orientation)
    if isinstance(shape, Box):
        half = np.asarray(shape.size, float) / 2

        def to_box(p: np.ndarray) -> float:
            local = rotation.T @ (p - centre)
            return float(np.linalg.norm(local - np.clip(local, -half, half)))

        return to_box
    if isinstance(shape, Sphere):
        radius = shape.radius
    elif isinstance(shape, Cylinder):
        radius = math.hypot(shape.radius, shape.length / 2)
    elif isinstance(shape, Mesh) and shape.vertices:
        v = np.asarray(shape.vertices, float) @ rotation.T + centre
        centre = (v.min(axis=0) + v.max(axis=0)) / 2
        radius = float(np.linalg.norm(v - centre, axis=1).max())
    else:
        return lambda p: -math.inf  # unknown: never skipped
    return lambda p: float(np.linalg.norm(p - centre)) - radius
