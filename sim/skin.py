"""Collision of an articulated body's skin against the rest of a scene (python-fcl).

The skin is the model's collision parts (capsules, boxes) placed by forward
kinematics at ``q``; the measure is the same as for a rigid leader
(``collision.py``): penetration depth when touching, clearance when free.
"""

from __future__ import annotations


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
            self._others.append((b.name, obj, isinstance(geometry, fcl.BVHModel), isinstance(b.shape, Cylinder)))

    def measure(self, q: ArrayLike) -> CollisionMeasure:
        skin = self.body.collision_objects(np.asarray(q, float))
        return summarise(
            (name, *pair_distance(part, obj, surface, True)) for _frame, part in skin for name, obj, surface, _curved in self._others
        )

    def signed_distance(self, q: ArrayLike) -> float:
        """Clearance when free, minus the deepest penetration when touching [m]."""
        r = self.measure(q)
        return -r.penetration_m if r.in_collision else r.clearance_m
