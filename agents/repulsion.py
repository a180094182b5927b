"""Repulsion agent (paper, section 3.2): push the leading body out of collision.

Collision criterion: the signed distance s between the leading body and the
rest of the scene, from python-fcl: the clearance when apart, minus the
penetration depth (the paper's D_max) when they intersect. The paper prefers
the intersection length because its VR software only had polyhedral surfaces;
fcl gives penetration depth directly for primitives and meshes, and unlike
D_move it needs nothing but the blackboard at one instant.

The cost is c = max(0, margin - s): zero beyond the margin, growing as the
body gets closer and then deeper. Its gradient over the six pose variables
(x, y, z and a rotation vector) is taken by central finite differences; the
request is -∇c normalised to a unit direction and weighted by c / margin
(times ``gain``), in units of Δ_pos / Δ_or. For an articulated leader (the
manikin, the mobile robot) the cost is taken on its collision skin and the
gradient over its trunk (x, y, θ), as in the paper.
"""

from __future__ import annotations

import numpy as np

from ardoise.agents.base import Contribution, Snapshot
from ardoise.agents.geometry import joints_of, leader_pose
from ardoise.bus import keys
from ardoise.bus import messages as m
from ardoise.errors import InvalidParameter
from ardoise.sim.collision import CollisionWorld
from ardoise.sim.models import build
from ardoise.sim.skin import SkinCollision
from ardoise.sim.rotations import quat_to_matrix, rotvec_to_matrix

_AXES = np.eye(3)


class Repulsion:
    reads = (keys.SCENE, keys.POSES, keys.JOINTS)
    writes = (keys.LEADER_MOTION,)

    def __init__(self, margin_m: float = 0.03, gain: float = 1.0, step_m: float = 1e-3, step_rad: float = 2e-3, rotate: bool = True) -> None:
        if margin_m <= 0 or step_m <= 0 or step_rad <= 0 or gain <= 0:
            raise InvalidParameter(f"margin_m, gain, step_m and step_rad must be > 0, got {margin_m}, {gain}, {step_m}, {step_rad}")
        self.margin_m, self.gain, self.step_m, self.step_rad, self.rotate = margin_m, gain, step_m, step_rad, rotate
        self._scene: m.Scene | None = None
        self._world: CollisionWorld | None = None
        self._skin_scene: m.Scene | None = None
        self._skin_world: SkinCollision | None = None

    def _collision_world(self, scene: m.Scene) -> CollisionWorld:
        if self._scene is not scene and self._scene != scene:  # a cache of a pure function of the scene
            self._world = CollisionWorld(scene)
            self._scene = scene
        assert self._world is not None
        return self._world

    def cost(self, world: CollisionWorld, position: np.ndarray, rotation: np.ndarray) -> float:
        return max(0.0, self.margin_m - world.signed_distance(position, rotation))

    def gradient(self, world: CollisionWorld, position: np.ndarray, rotation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Central differences of the cost over translation [1/1] and rotation [m/rad]."""
        gt = np.zeros(3)
        gr = np.zeros(3)
        for i in range(3):
            h = self.step_m * _AXES[i]
            gt[i] = (self.cost(world, position + h, rotation) - self.cost(world, position - h, rotation)) / (2 * self.step_m)
        if self.rotate:
            for i in range(3):
                w = self.step_rad * _AXES[i]
                plus = self.cost(world, position, rotvec_to_matrix(w) @ rotation)
                minus = self.cost(world, position, rotvec_to_matrix(-w) @ rotation)
                gr[i] = (plus - minus) / (2 * self.step_rad)
        return gt, gr

    def _skin(self, scene: m.Scene, body: m.Body) -> SkinCollision:
        if self._skin_scene is not scene and self._skin_scene != scene:  # a cache of a pure function of the scene
            self._skin_world = SkinCollision(scene, body.name, build(body.shape.model))
            self._skin_scene = scene
        assert self._skin_world is not None
        return self._skin_world

    def step_articulated(self, snapshot: Snapshot, scene: m.Scene, body: m.Body) -> Contribution:
        """An articulated leader: the same cost on its skin, the gradient over its trunk (x, y, θ)."""
        q = joints_of(snapshot, body.name)
        if q is None:
            return Contribution()
        skin = self._skin(scene, body)
        trunk = skin.body.trunk_index.start

        def cost(dq: np.ndarray) -> float:
            moved = q.copy()
            moved[trunk : trunk + 3] += dq
            return max(0.0, self.margin_m - skin.signed_distance(moved, horizon_m=self.margin_m))

        c = cost(np.zeros(3))
        if c <= 0.0:
            return Contribution()
        steps = (self.step_m, self.step_m, self.step_rad)
        g = np.array([(cost(_AXES[i] * h) - cost(-_AXES[i] * h)) / (2 * h) for i, h in enumerate(steps)])
        if not self.rotate:
            g[2] = 0.0
        n = float(np.linalg.norm([g[0], g[1], g[2] * self.margin_m]))
        if n == 0.0:
            return Contribution()
        weight = self.gain * min(4.0, c / self.margin_m)
        t = (-weight * g[0] / n, -weight * g[1] / n, 0.0)
        r = (0.0, 0.0, -weight * g[2] * self.margin_m / n)
        return Contribution({keys.LEADER_MOTION: m.Motion(translation=t, rotation=r)})

    def step(self, snapshot: Snapshot) -> Contribution:
        scene: m.Scene = snapshot[keys.SCENE]
        leader = next(b for b in scene.bodies if b.name == scene.leader)
        if isinstance(leader.shape, m.Articulated):
            return self.step_articulated(snapshot, scene, leader)
        world = self._collision_world(scene)
        pose = leader_pose(scene, snapshot[keys.POSES])
        position = np.asarray(pose.position, float)
        rotation = quat_to_matrix(pose.orientation)
        c = self.cost(world, position, rotation)
        if c <= 0.0:
            return Contribution()
        gt, gr = self.gradient(world, position, rotation)
        n = float(np.linalg.norm(np.concatenate([gt, gr * self.margin_m])))
        if n == 0.0:
            return Contribution()
        weight = self.gain * min(4.0, c / self.margin_m)
        t = -weight * gt / n
        r = -weight * gr * self.margin_m / n
        return Contribution({keys.LEADER_MOTION: m.Motion(translation=tuple(t.tolist()), rotation=tuple(r.tolist()))})
