"""Helpers shared by agents that look at the leading body and the target."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ardoise.bus import keys
from ardoise.bus import messages as m
from ardoise.sim.rotations import quat_conjugate, quat_multiply

_SMALL = 1e-12


def leader_pose(scene: m.Scene, poses: m.Poses) -> m.Pose:
    """The leading body's pose at this tick (its scene pose before the first tick)."""
    pose = poses.poses.get(scene.leader)
    if pose is not None:
        return pose
    for b in scene.bodies:
        if b.name == scene.leader:
            return b.pose
    raise KeyError(f"scene {scene.name!r} has no body {scene.leader!r}")


def rotation_error(current: tuple, target: tuple) -> np.ndarray:
    """Rotation vector [rad] (world frame) taking ``current`` to ``target``."""
    q = quat_multiply(np.asarray(target, float), quat_conjugate(np.asarray(current, float)))
    if q[3] < 0:
        q = -q
    s = float(np.linalg.norm(q[:3]))
    if s < _SMALL:
        return np.zeros(3)
    angle = 2.0 * np.arctan2(s, q[3])
    return q[:3] / s * angle


def joints_of(snapshot, body: str) -> np.ndarray | None:  # type: ignore[no-untyped-def]
    """The joint vector of articulated ``body`` at this tick, or None before it is published."""
    joints = snapshot[keys.JOINTS] if keys.JOINTS in snapshot else None
    if joints is None or body not in joints.positions:
        return None
    return np.asarray(joints.positions[body], float)


def joint_request(body: str, names: Sequence[str], deltas: np.ndarray, delta_or: float):  # type: ignore[no-untyped-def]
    """A contribution asking joints ``names`` of ``body`` to move by ``deltas`` [rad], in Δ_or units."""
    from ardoise.agents.base import Contribution

    motion = m.JointMotion(deltas={n: float(v) for n, v in zip(names, np.asarray(deltas, float) / delta_or)})
    return Contribution({keys.JOINT_MOTION(body): motion})


def toward(error: np.ndarray, delta: float, gain: float) -> tuple[float, float, float]:
    """A request in Δ units that closes ``error`` (a length in the units of ``delta``).

    Far from the goal the master clips it to one full Δ; close to it, it asks for
    exactly the remaining error, so the body settles instead of oscillating.
    """
    v = gain * np.asarray(error, float) / delta
    return (float(v[0]), float(v[1]), float(v[2]))
