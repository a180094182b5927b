"""The world the sim process owns: movable rigid bodies in a static scene.

The master calls :meth:`World.apply` with the combined, normalised
displacements of a tick, then reads :meth:`poses` and
:meth:`collision_status` to publish the new state. Statistics for the outcome
(path length, minimum clearance, maximum penetration) accumulate here.
"""

from __future__ import annotations

import math

import numpy as np

from ardoise.bus import keys
from ardoise.bus import messages as m
from ardoise.sim.geometry.collision import CollisionWorld
from ardoise.sim.geometry.sightline import Sightline
from ardoise.sim.geometry.skin import SkinCollision
from ardoise.sim.model.articulation import Articulation
from ardoise.sim.model.models import of as model_of
from ardoise.sim.model.rotations import angle_between_quats, normalise, quat_multiply, rotvec_to_quat
from ardoise.sim.tick import Displacement, JointDisplacement
from ardoise.sim.world_model import WorldModel


class World(WorldModel):
    """Rigid bodies moved by the agents' displacements, with no dynamics of their own."""

    def __init__(self, scene: m.Scene) -> None:
        self.scene = scene
        self.leader = scene.leader
        self._position: dict[str, np.ndarray] = {}
        self._orientation: dict[str, np.ndarray] = {}
        self._articulated: dict[str, Articulation] = {}
        for b in scene.bodies:
            if isinstance(b.shape, m.Articulated):
                self._articulated[b.name] = Articulation(b, model_of(b.shape))
            elif not b.static:
                self._position[b.name] = np.array(b.pose.position, dtype=np.float64)
                self._orientation[b.name] = np.array(b.pose.orientation, dtype=np.float64)
        lead = self._articulated.get(scene.leader)
        if lead is not None:
            self._collision = None
            self._skin = SkinCollision(scene, scene.leader, lead.body)
        else:
            self._collision = CollisionWorld(scene) if scene.bodies else None
            self._skin = None
        self._cached: tuple[tuple, m.Collision] | None = None
        self._sightline = None  # built on the first sight-goal check
        self.version = 0  # bumped whenever a body moves
        self.path_length_m = 0.0
        self.min_clearance_m = math.inf
        self.max_penetration_m = 0.0

    def _body_of(self, key: str) -> str | None:
        if key == keys.LEADER_MOTION.name:
            return self.leader
        body = keys.MOTION.owner(key) or keys.JOINT_MOTION.owner(key)
        return body if body in self._position or body in self._articulated else None

    def apply(self, displacements: dict[str, Displacement | JointDisplacement]) -> list[str]:
        """Move bodies; returns the keys that named no movable body (ignored)."""
        unknown = []
        for key in sorted(displacements):
            d = displacements[key]
            body = self._body_of(key)
            if body is None:
                unknown.append(key)
                continue
            art = self._articulated.get(body)
            if art is not None:
                changed, moved_m = art.apply(d)
                if changed:
                    self.version += 1
                    if body == self.leader:
                        self.path_length_m += moved_m
                continue
            if isinstance(d, JointDisplacement):
                unknown.append(key)  # a rigid body has no joints
                continue
            if not np.any(d.translation) and not np.any(d.rotation):
                continue
            self.version += 1
            self._position[body] = self._position[body] + d.translation
            if body == self.leader:
                self.path_length_m += float(np.linalg.norm(d.translation))
            if np.any(d.rotation):
                q = quat_multiply(rotvec_to_quat(d.rotation), self._orientation[body])
                self._orientation[body] = normalise(q)
        return unknown

    def pose(self, body: str) -> m.Pose:
        art = self._articulated.get(body)
        if art is not None:
            return art.pose()
        return m.Pose(tuple(self._position[body].tolist()), tuple(self._orientation[body].tolist()))

    def poses(self, tick: int) -> m.Poses:
        names = sorted(list(self._position) + list(self._articulated))
        return m.Poses(tick=tick, poses={name: self.pose(name) for name in names})

    def joints(self, tick: int) -> m.Joints | None:
        """Joint positions of the articulated bodies (None when there are none)."""
        if not self._articulated:
            return None
        return m.Joints(tick=tick, positions={n: a.q.tolist() for n, a in sorted(self._articulated.items())})

    def collision_status(self, tick: int) -> m.Collision:
        state = (self.version,)
        if self._cached is not None and self._cached[0] == state:
            c = self._cached[1]
            return m.Collision(tick=tick, in_collision=c.in_collision, penetration_m=c.penetration_m, clearance_m=c.clearance_m, contacts=c.contacts)
        if self._skin is not None:
            self._skin.set_poses({n: self.pose(n) for n in self._position})
            r = self._skin.measure(self._articulated[self.leader].q)
            c = m.Collision(
                tick=tick,
                in_collision=r.in_collision,
                penetration_m=float(r.penetration_m),
                clearance_m=float(r.clearance_m) if math.isfinite(r.clearance_m) else -1.0,
                contacts=list(r.contacts),
            )
            self._note(c)
        elif self._collision is None or self.leader not in self._position:
            c = m.Collision(tick=tick, in_collision=False, penetration_m=0.0, clearance_m=-1.0, contacts=[])
        else:
            poses = {n: self.pose(n) for n in self._position}
            r = self._collision.measure(poses=poses)
            c = m.Collision(
                tick=tick,
                in_collision=r.in_collision,
                penetration_m=float(r.penetration_m),
                clearance_m=float(r.clearance_m) if math.isfinite(r.clearance_m) else -1.0,  # -1: nothing to hit
                contacts=list(r.contacts),
            )
            self._note(c)
        self._cached = (state, c)
        return c

    def _note(self, c: m.Collision) -> None:
        self.max_penetration_m = max(self.max_penetration_m, c.penetration_m)
        if not c.in_collision and c.clearance_m >= 0:
            self.min_clearance_m = min(self.min_clearance_m, c.clearance_m)

    def errors(self) -> tuple[float, float]:
        """Distance [m] and angle [rad] from the leader (or its goal frame) to the target.

        For a ``sight`` goal, the distance is from the eye to the target and the
        angle is between the vision axis and the direction to the target."""
        if self.leader not in self._position and self.leader not in self._articulated:
            return 0.0, 0.0
        target = self.scene.target
        art = self._articulated.get(self.leader)
        goal = np.array(target.pose.position)
        if art is not None and target.goal == "sight":
            eye = art.body.sight(art.q)
            u = goal - eye.position
            d = float(np.linalg.norm(u))
            return d, float(np.arccos(np.clip(u @ eye.axis / d, -1.0, 1.0))) if d > 0 else 0.0
        if art is not None and target.frame:
            f = art.body.frame_pose(art.q, target.frame)
            return float(np.linalg.norm(f.position - goal)), angle_between_quats(tuple(f.quaternion.tolist()), target.pose.orientation)
        pose = self.pose(self.leader)
        d = float(np.linalg.norm(np.array(pose.position) - goal))
        a = angle_between_quats(pose.orientation, target.pose.orientation)
        return d, a

    def sight_blocked(self) -> list[str]:
        """The bodies cutting the segment from the leader's eye to the target (sight goals)."""
        art = self._articulated.get(self.leader)
        if art is None:
            return []
        if self._sightline is None:
            self._sightline = Sightline(self.scene)
        eye = art.body.sight(art.q).position
        poses = {n: self.pose(n) for n in self._position}
        return self._sightline.blocked(eye, np.array(self.scene.target.pose.position), poses)

    def reached(self) -> bool:
        if self.leader not in self._position and self.leader not in self._articulated:
            return False
        d, a = self.errors()
        t = self.scene.target
        if t.goal == "sight":
            return (t.tolerance_rad is None or a <= t.tolerance_rad) and not self.sight_blocked()
        return d <= t.tolerance_m and (t.tolerance_rad is None or a <= t.tolerance_rad)

    def outcome(self, ticks: int) -> m.Outcome:
        d, _ = self.errors()
        return m.Outcome(
            tick=ticks,
            reached=self.reached(),
            ticks=ticks,
            path_length_m=self.path_length_m,
            min_clearance_m=self.min_clearance_m if math.isfinite(self.min_clearance_m) else -1.0,
            max_penetration_m=self.max_penetration_m,
            final_distance_m=d,
        )
