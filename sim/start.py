"""Seeded start poses: a uniform perturbation of the leading body's start pose.

A scene file may give the half-ranges of the perturbation::

    start_jitter:
      position_m: [0.1, 0.15, 0.15]   # ±dx, ±dy, ±dz [m], world axes
      yaw_deg: 10                     # ± a turn about the world vertical z through the body's origin [deg]
      rpy_deg: [0, 0, 0]              # ± roll, pitch, yaw in the body's own frame [deg]

Every field is optional (default 0). With a launch ``seed`` of ``s != 0`` the sim
draws, with ``numpy.random.default_rng(s)``, seven numbers ``u`` uniform in
[-1, 1) in a fixed order (dx, dy, dz, world yaw, roll, pitch, yaw) and moves the
leader to::

    p' = p + u[0:3] * position_m
    q' = Rz(u[3] * yaw_deg) ⊗ q ⊗ R(u[4:7] * rpy_deg)      R = Rz(y) Ry(p) Rx(r)

All seven are always drawn, so widening one range leaves the others' draws as
they were. Seed 0 is the scene as written. For an articulated leader (planar
base x, y, θ) only x, y and ``yaw_deg`` apply; the scene loader refuses the rest.

The perturbed scene is what the sim publishes on ``world/scene``: every agent and
the recording see the same start, and replay takes the recorded scene. A
perturbed start may be in collision with the scene; nothing checks it here, the
repulsion agent pushes the leader out (its cost grows with the penetration).
"""

from __future__ import annotations

import math

import msgspec
import numpy as np

from ardoise.bus.messages import Pose, Scene
from ardoise.errors import InvalidParameter
from ardoise.sim.model.rotations import normalise, quat_multiply, rpy_to_quat

Vec3 = tuple[float, float, float]


class StartJitter(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """Half-ranges of the uniform perturbation of the leader's start pose."""

    position_m: Vec3 = (0.0, 0.0, 0.0)  # ±dx, ±dy, ±dz, world axes [m]
    yaw_deg: float = 0.0  # ± turn about the world z axis [deg]
    rpy_deg: Vec3 = (0.0, 0.0, 0.0)  # ± roll, pitch, yaw in the body frame [deg]

    @property
    def is_zero(self) -> bool:
        return not any(self.position_m) and not self.yaw_deg and not any(self.rpy_deg)


NO_JITTER = StartJitter()


def perturb(pose: Pose, jitter: StartJitter, u: np.ndarray) -> Pose:
    """``pose`` moved by the draws ``u`` (7 numbers in [-1, 1]) scaled by the half-ranges."""
    position = np.asarray(pose.position, dtype=float) + u[0:3] * np.asarray(jitter.position_m, dtype=float)
    turn = rpy_to_quat(0.0, 0.0, math.radians(u[3] * jitter.yaw_deg))
    r, p, y = (math.radians(a) for a in u[4:7] * np.asarray(jitter.rpy_deg, dtype=float))
    q = normalise(quat_multiply(turn, quat_multiply(pose.orientation, rpy_to_quat(r, p, y))))
    return Pose(
        position=(float(position[0]), float(position[1]), float(position[2])),
        orientation=(float(q[0]), float(q[1]), float(q[2]), float(q[3])),
    )


def jitter_start(scene: Scene, jitter: StartJitter, seed: int) -> Scene:
    """The scene with its leader's start pose perturbed for ``seed``; seed 0 (or no
    jitter) returns ``scene`` itself. Deterministic: the same seed gives the same pose."""
    if not isinstance(seed, int) or seed < 0:
        raise InvalidParameter(f"seed must be an integer >= 0 (0: the scene as written), got {seed!r}")
    if seed == 0 or jitter.is_zero:
        return scene
    u = np.random.default_rng(seed).uniform(-1.0, 1.0, size=7)
    bodies = [msgspec.structs.replace(b, pose=perturb(b.pose, jitter, u)) if b.name == scene.leader else b for b in scene.bodies]
    return msgspec.structs.replace(scene, bodies=bodies)
