"""An articulated body of the world: its model, its joint vector, how contributions move it.

A 6-DOF request on the body (``motion/<body>`` or ``motion/leader``) moves its
planar base: the translation's x and y (and z, if the model has a z joint) and
the rotation's z component (yaw); a joint request (``joints/<body>``) moves the
named joints. Joint limits (ergonomic for the manikin's head) always hold: the
result is clamped.
"""

from __future__ import annotations

import math

import numpy as np

from ardoise.bus import messages as m
from ardoise.errors import InvalidParameter
from ardoise.sim.model.kinematics import KinematicBody
from ardoise.sim.model.rotations import quat_to_matrix
from ardoise.sim.tick import Displacement, JointDisplacement


class Articulation:
    def __init__(self, spec: m.Body, body: KinematicBody) -> None:
        self.name = spec.name
        self.body = body
        base = body.trunk_index
        q = np.array(body.neutral(), dtype=np.float64)
        names = list(body.names)
        shape = spec.shape
        assert isinstance(shape, m.Articulated)  # the world makes an Articulation of an articulated body only
        for joint, value in shape.posture.items():
            if joint not in names:
                raise InvalidParameter(f"{spec.name}: posture names joint {joint!r}, which model {shape.model!r} does not have")
            q[names.index(joint)] = value
        r = quat_to_matrix(spec.pose.orientation)
        q[base.start] = spec.pose.position[0]
        q[base.start + 1] = spec.pose.position[1]
        q[base.start + 2] = math.atan2(r[1, 0], r[0, 0])
        self._has_z = base.stop - base.start > 3
        if self._has_z:
            q[base.start + 3] = spec.pose.position[2]
        self.q = body.clamp(q)
        self._base = base
        self._index = {name: i for i, name in enumerate(body.names)}
        self._z0 = 0.0 if self._has_z else float(spec.pose.position[2])

    def apply(self, d: Displacement | JointDisplacement) -> tuple[bool, float]:
        """Move by ``d``; returns whether anything moved and how far the base went [m]."""
        q = self.q.copy()
        b = self._base.start
        if isinstance(d, JointDisplacement):
            for name, delta in d.deltas.items():
                i = self._index.get(name)
                if i is None:
                    raise InvalidParameter(f"{self.name} has no joint {name!r}; joints: {', '.join(self._index)}")
                q[i] += delta
        else:
            q[b] += d.translation[0]
            q[b + 1] += d.translation[1]
            q[b + 2] += d.rotation[2]
            if self._has_z:
                q[b + 3] += d.translation[2]
        q = self.body.clamp(q)
        if np.array_equal(q, self.q):
            return False, 0.0
        moved = float(np.hypot(q[b] - self.q[b], q[b + 1] - self.q[b + 1]))
        self.q = q
        return True, moved

    def pose(self) -> m.Pose:
        """The base's pose: on the floor at (x, y), turned by θ about z."""
        b = self._base.start
        z = self.q[b + 3] if self._has_z else self._z0
        theta = float(self.q[b + 2])
        return m.Pose((float(self.q[b]), float(self.q[b + 1]), float(z)), (0.0, 0.0, math.sin(theta / 2), math.cos(theta / 2)))
