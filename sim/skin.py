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
        self._radii = np.array([_part_radius(g) for g in body.part_geometries], float)

    def _pairs(self, q: ArrayLike, horizon_m: float):  # type: ignore[no-untyped-def]
        skin = self.body.collision_objects(np.asarray(q, float))
        centres = np.array([part.getTranslation() for _frame, part in skin], float)
        for name, obj, surface, distance_to in self._others:
            bounds = distance_to(centres) - self._radii
            near = bounds <= horizon_m
            for i in np.flatnonzero(near):
                yield (name, *pair_distance(skin[i][1], obj, surface, True))
            if not near.all():  # the others are farther than anything that matters: their best lower bound
                yield name, float(bounds[~near].min()), False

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
    """A function giving, for points (n, 3), lower bounds of their distances to the obstacle [m]:
    exact for a box (each point clamped into it), through a bounding sphere otherwise."""
    from ardoise.bus.messages import Box, Mesh, Sphere
    from ardoise.sim.rotations import quat_to_matrix

    centre = np.asarray(pose.position, float)
    rotation = quat_to_matrix(pose.orientation)
    if isinstance(shape, Box):
        half = np.asarray(shape.size, float) / 2

        def to_box(p: np.ndarray) -> np.ndarray:
            local = (p - centre) @ rotation  # each row: rotation.T @ (p - centre)
            return np.linalg.norm(local - np.clip(local, -half, half), axis=1)

        return to_box
    if isinstance(shape, Sphere):
        radius = shape.radius
    elif isinstance(shape, Cylinder):  # inside the capsule around its axis: distance to the axis segment
        axis, h, r = rotation[:, 2], shape.length / 2, shape.radius

        def to_cylinder(p: np.ndarray) -> np.ndarray:
            t = np.clip((p - centre) @ axis, -h, h)
            return np.linalg.norm(p - centre - t[:, None] * axis, axis=1) - r

        return to_cylinder
    elif isinstance(shape, Mesh) and shape.vertices:
        v = np.asarray(shape.vertices, float) @ rotation.T + centre
        centre = (v.min(axis=0) + v.max(axis=0)) / 2
        radius = float(np.linalg.norm(v - centre, axis=1).max())
    else:
        return lambda p: np.full(len(p), -math.inf)  # unknown: never skipped
    return lambda p: np.linalg.norm(p - centre, axis=1) - radius
