"""The physical manikin's rigid skin against its environment and against itself.

Environment: each capsule of the skin is covered by a chain of spheres of its radius,
``spacing`` radii apart (0.5 by default), so between two spheres the skin's surface dips
at most ``r (1 − √(1 − spacing²/4))`` (3 % of r) below the capsule's. That chain *is*
the contact skin: a sphere of centre ``c`` and radius ``r`` near an obstacle is a
:class:`~ardoise.sim.physics.constraints.Contact` of the point ``c`` at distance ``d(c) − r``,
with the obstacle's outward normal at ``c``. Obstacles are boxes and half-spaces
(``constraints.Box``, ``constraints.HalfSpace``); the distance is exact.

Self-collision: the pairs of capsules named, by their exact segment–segment distance
(:func:`ardoise.sim.model.humanoid.segment_distance`): one
:class:`~ardoise.sim.physics.constraints.SelfContact` per pair closer than the activation
distance, at the two closest points, normal from the second part to the first.

Everything is a function of the frame placements (``data.oMf``) it is handed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ardoise.bus import messages as m
from ardoise.errors import InvalidParameter
from ardoise.sim.model.humanoid import Capsule, Humanoid, segment_distance
from ardoise.sim.model.rotations import quat_to_matrix
from ardoise.sim.physics.constraints import Box, Contact, HalfSpace, Obstacle, SelfContact

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class SkinDistances:
    """The skin's smallest signed distance to each obstacle, and between self-collision pairs [m]."""

    obstacles: dict[str, float]
    self_m: float  # inf when there are no self-collision pairs

    @property
    def penetration_m(self) -> float:
        """The deepest penetration of the skin into an obstacle or into itself (0 when none) [m]."""
        worst = min([*self.obstacles.values(), self.self_m], default=math.inf)
        return max(0.0, -worst)


def sphere_chain(c: Capsule, spacing: float) -> FloatArray:
    """Sphere centres (n, 3) along the capsule's segment, at most ``spacing · r`` apart, ends included."""
    n = max(1, math.ceil(c.length_m / (spacing * c.radius_m))) + 1
    s = np.linspace(0.0, 1.0, n)[:, None]
    return c.a + s * (c.b - c.a)


def _box_distance(box: Box, p: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Signed distances (n,) of points (n, 3) to ``box`` and outward normals (n, 3): :meth:`Box.signed_distance`, vectorised."""
    local = (p - box.center) @ box.rotation  # rows: Rᵀ (p − c)
    over = np.abs(local) - box.half_extents
    outside = np.any(over > 0.0, axis=1)
    diff = local - np.clip(local, -box.half_extents, box.half_extents)
    dist_out = np.linalg.norm(diff, axis=1)
    k = np.argmax(over, axis=1)
    inside_n = np.zeros_like(local)
    rows = np.arange(len(p))
    inside_n[rows, k] = np.where(local[rows, k] >= 0.0, 1.0, -1.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        out_n = diff / dist_out[:, None]
    n_local = np.where(outside[:, None], out_n, inside_n)
    d = np.where(outside, dist_out, over[rows, k])
    return d, n_local @ box.rotation.T


def signed_distances(obstacle: Obstacle, p: FloatArray) -> FloatArray:
    """Signed distances (n,) [m] of points (n, 3) to a box or half-space, without normals (the fast path).

    For a box, with ``o = |local| − h``: ``‖max(o, 0)‖ + min(max_i o_i, 0)`` is the distance
    to the box outside it and minus the distance to its nearest face inside."""
    if isinstance(obstacle, Box):
        over = np.abs((p - obstacle.center) @ obstacle.rotation) - obstacle.half_extents
        out = np.maximum(over, 0.0)
        return np.sqrt(np.einsum("ij,ij->i", out, out)) + np.minimum(over.max(axis=1), 0.0)
    return (p - obstacle.point) @ obstacle.normal


def outward_normal(obstacle: Obstacle, p: FloatArray) -> FloatArray:
    """The unit outward normal (world) of the obstacle at point ``p``, as :meth:`Box.signed_distance`, in plain floats."""
    if not isinstance(obstacle, Box):
        return obstacle.normal
    lx, ly, lz = ((p - obstacle.center) @ obstacle.rotation).tolist()
    hx, hy, hz = obstacle.half_extents.tolist()
    ox, oy, oz = abs(lx) - hx, abs(ly) - hy, abs(lz) - hz
    if ox > 0.0 or oy > 0.0 or oz > 0.0:
        dx, dy, dz = lx - min(hx, max(-hx, lx)), ly - min(hy, max(-hy, ly)), lz - min(hz, max(-hz, lz))
        r = math.sqrt(dx * dx + dy * dy + dz * dz)
        local = np.array([dx / r, dy / r, dz / r])
    else:
        k = int(np.argmax((ox, oy, oz)))
        local = np.zeros(3)
        local[k] = 1.0 if (lx, ly, lz)[k] >= 0.0 else -1.0
    return obstacle.rotation @ local


def obstacle_distance(obstacle: Obstacle, p: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Signed distances (n,) [m] and outward normals (n, 3) of points (n, 3) to a box or half-space."""
    if isinstance(obstacle, Box):
        return _box_distance(obstacle, p)
    d = (p - obstacle.point) @ obstacle.normal
    return d, np.broadcast_to(obstacle.normal, p.shape)


class SkinContacts:
    """Contacts of a :class:`Humanoid`'s skin with named obstacles and between skin part pairs.

    ``activation_m`` [m]: a sphere (a pair) closer than this can become a contact row. Of a
    capsule's chain, only the spheres that matter to first order are kept: its two end
    spheres and the strict local minima of the distance along the chain (a distance to a
    plane is affine along a segment, so the ends bound the rest; to a box it is convex
    outside it, so its one interior minimum is the other candidate).
    """

    def __init__(
        self,
        humanoid: Humanoid,
        obstacles: Sequence[tuple[str, Obstacle]],
        self_pairs: Sequence[tuple[str, str]] = (),
        *,
        activation_m: float = 0.05,
        spacing: float = 0.5,
    ) -> None:
        if not (activation_m > 0.0 and math.isfinite(activation_m)):
            raise InvalidParameter(f"activation_m must be > 0 m, got {activation_m}")
        if not 0.0 < spacing <= 2.0:
            raise InvalidParameter(f"sphere spacing must be in (0, 2] radii, got {spacing}")
        model = humanoid.model
        self._model, self.humanoid, self.activation_m = model, humanoid, float(activation_m)
        self.obstacles = tuple(obstacles)
        self._capsules = humanoid.skin
        self._fids = [model.getFrameId(c.frame) for c in self._capsules]
        chains = [sphere_chain(c, spacing) for c in self._capsules]
        self._chains = chains
        self._bounds = np.cumsum([0] + [len(x) for x in chains])
        self.spheres = int(self._bounds[-1])
        self._radii = np.concatenate([np.full(len(x), c.radius_m) for x, c in zip(chains, self._capsules, strict=True)])
        self._offsets = np.concatenate(chains)
        self._owner = [c.frame for x, c in zip(chains, self._capsules, strict=True) for _ in x]
        self._capsule_of = np.concatenate([np.full(len(x), i) for i, x in enumerate(chains)])
        index = {c.name: i for i, c in enumerate(self._capsules)}
        for a, b in self_pairs:
            humanoid.part(a), humanoid.part(b)  # the error lists the parts
        self.pairs = tuple((humanoid.part(a), humanoid.part(b)) for a, b in self_pairs)
        self._ia = np.array([index[a] for a, _b in self_pairs], dtype=int)
        self._ib = np.array([index[b] for _a, b in self_pairs], dtype=int)
        half = np.array([0.5 * c.length_m + c.radius_m for c in self._capsules])
        self._reach = half[self._ia] + half[self._ib] if len(self_pairs) else np.zeros(0)
        ends = np.zeros(self.spheres, dtype=bool)
        ends[self._bounds[:-1]] = True
        ends[self._bounds[1:] - 1] = True
        self._ends = ends  # first and last sphere of each chain
        self._inner = ~ends  # spheres with both neighbours in their own chain

    def centres(self, data: pin.Data) -> FloatArray:
        """World centres (n, 3) of every sphere, capsule by capsule."""
        oMf = data.oMf
        H = np.array([oMf[f].homogeneous for f in self._fids])[self._capsule_of]
        return np.einsum("kij,kj->ki", H[:, :3, :3], self._offsets) + H[:, :3, 3]

    def environment(self, data: pin.Data) -> tuple[tuple[Contact, ...], dict[str, float]]:
        """The contacts that matter (see the class docstring), and the skin's smallest
        signed distance to each obstacle [m] (data: frame placements computed)."""
        return self._environment(self.centres(data))

    def _environment(self, centres: FloatArray) -> tuple[tuple[Contact, ...], dict[str, float]]:
        contacts: list[Contact] = []
        nearest: dict[str, float] = {}
        for name, obstacle in self.obstacles:
            d = signed_distances(obstacle, centres) - self._radii
            nearest[name] = float(d.min())
            if nearest[name] >= self.activation_m:
                continue
            minimum = np.zeros(len(d), dtype=bool)
            minimum[1:-1] = (d[1:-1] < d[:-2]) & (d[1:-1] < d[2:])
            keep = (self._ends | (self._inner & minimum)) & (d < self.activation_m)
            for i in np.flatnonzero(keep):
                contacts.append(Contact.trusted(self._owner[i], self._offsets[i], outward_normal(obstacle, centres[i]), float(d[i])))
        return tuple(contacts), nearest

    def contacts(self, data: pin.Data) -> tuple[tuple[Contact, ...], dict[str, float], tuple[SelfContact, ...], float]:
        """:meth:`environment` and :meth:`self_contacts` together, the sphere centres computed once."""
        centres = self.centres(data)
        contacts, nearest = self._environment(centres)
        if not self.pairs:
            return contacts, nearest, (), math.inf
        pairs, self_nearest = self._self_contacts(data, centres[self._bounds[:-1]], centres[self._bounds[1:] - 1])  # chains run a → b
        return contacts, nearest, pairs, self_nearest

    def self_contacts(self, data: pin.Data) -> tuple[tuple[SelfContact, ...], float]:
        """The self-contacts of the pairs closer than the activation distance, and the smallest pair distance [m]
        (exact below the activation distance, a lower bound above it)."""
        if not self.pairs:
            return (), math.inf
        centres = self.centres(data)
        return self._self_contacts(data, centres[self._bounds[:-1]], centres[self._bounds[1:] - 1])

    def _self_contacts(self, data: pin.Data, A: FloatArray, B: FloatArray) -> tuple[tuple[SelfContact, ...], float]:
        """A, B (capsules, 3): the world ends of every capsule."""
        mids = 0.5 * (A + B)
        bound = np.linalg.norm(mids[self._ia] - mids[self._ib], axis=1) - self._reach
        near = bound < self.activation_m
        nearest = float(bound[~near].min()) if not near.all() else math.inf
        out: list[SelfContact] = []
        for k in np.flatnonzero(near):
            i, j = int(self._ia[k]), int(self._ib[k])
            a, b = self._capsules[i], self._capsules[j]
            pa, qa, pb, qb = A[i], B[i], A[j], B[j]
            dist, s, t = segment_distance(pa, qa, pb, qb)
            d = dist - a.radius_m - b.radius_m
            nearest = min(nearest, d)
            if d >= self.activation_m:
                continue
            Ma, Mb = data.oMf[self._fids[i]], data.oMf[self._fids[j]]
            ca, cb = pa + s * (qa - pa), pb + t * (qb - pb)
            normal = (ca - cb) / dist if dist > 1e-12 else _fallback_normal(Ma, Mb)
            out.append(SelfContact.trusted(a.frame, Ma.actInv(ca), b.frame, Mb.actInv(cb), normal, d))
        return tuple(out), nearest

    def distances(self, data: pin.Data) -> SkinDistances:
        """The smallest signed distances, without building contacts."""
        centres = self.centres(data)
        obstacles = {name: float((signed_distances(o, centres) - self._radii).min()) for name, o in self.obstacles}
        return SkinDistances(obstacles, self.self_contacts(data)[1])


def _fallback_normal(Ma: pin.SE3, Mb: pin.SE3) -> FloatArray:
    """Axes crossing exactly: push along the line between the frames (or world z)."""
    d = Ma.translation - Mb.translation
    n = float(np.linalg.norm(d))
    return d / n if n > 1e-12 else np.array([0.0, 0.0, 1.0])


def obstacles_of(scene_bodies: Sequence[m.Body], names: Sequence[str] | None) -> list[tuple[str, Obstacle]]:
    """The scene's static boxes (all of them, or those ``names``) as constraint obstacles."""
    out: list[tuple[str, Obstacle]] = []
    bodies = {b.name: b for b in scene_bodies}
    wanted = list(names) if names is not None else [b.name for b in scene_bodies if b.static and isinstance(b.shape, m.Box)]
    for name in wanted:
        b = bodies.get(name)
        if b is None:
            raise InvalidParameter(f"no scene body {name!r} to make an obstacle of; bodies: {', '.join(bodies)}")
        if not isinstance(b.shape, m.Box) or not b.static:
            raise InvalidParameter(f"obstacle {name!r} must be a static box (physics contacts support boxes), got a {type(b.shape).__name__.lower()}")
        out.append((name, Box(b.pose.position, np.asarray(b.shape.size) / 2, quat_to_matrix(b.pose.orientation))))
    return out


__all__ = ["HalfSpace", "SkinContacts", "SkinDistances", "obstacle_distance", "obstacles_of", "sphere_chain"]
