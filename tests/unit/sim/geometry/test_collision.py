"""CollisionWorld: penetration, clearance and signed distance of the leader, with python-fcl."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from ardoise.bus.messages import Body, Box, Collision, Cylinder, Mesh, Pose, Scene, Shape, Sphere, Target
from ardoise.errors import InvalidParameter
from ardoise.sim.geometry.collision import CollisionMeasure, CollisionWorld, is_convex_solid, pose_arrays
from ardoise.sim.model.rotations import quat_to_matrix, rotvec_to_quat

S = math.sqrt(0.5)
I3 = np.eye(3)


def pose(x: float = 0.0, y: float = 0.0, z: float = 0.0, q: tuple = (0.0, 0.0, 0.0, 1.0)) -> Pose:
    return Pose(position=(x, y, z), orientation=tuple(float(c) for c in q))


def body(name: str, shape: Shape, at: Pose, static: bool = True) -> Body:
    return Body(name=name, shape=shape, pose=at, static=static)


def scene(leader: Body, *others: Body) -> Scene:
    return Scene(tick=0, name="test", leader=leader.name, bodies=[*others, leader], target=Target(pose=pose()))


def as_mesh(m: trimesh.Trimesh, source: str = "box") -> Mesh:
    return Mesh(vertices=[tuple(v) for v in m.vertices.tolist()], triangles=[tuple(t) for t in m.faces.tolist()], source=source)


def mesh_box(size: tuple[float, float, float]) -> Mesh:
    """A closed convex box mesh: fcl.Convex."""
    return as_mesh(trimesh.creation.box(extents=size))


def open_box(size: tuple[float, float, float]) -> Mesh:
    """A box mesh without its +x face (two triangles): a surface, fcl.BVHModel."""
    m = trimesh.creation.box(extents=size)
    keep = m.triangles_center[:, 0] < size[0] / 2 - 1e-9
    return as_mesh(trimesh.Trimesh(m.vertices, m.faces[keep], process=False), "open box")


def two_boxes() -> trimesh.Trimesh:
    return trimesh.util.concatenate([trimesh.creation.box(), trimesh.creation.box(transform=trimesh.transformations.translation_matrix([2, 0, 0]))])


UNIT_BOX = body("wall", Box(size=(1.0, 1.0, 1.0)), pose())


def world_with(leader_shape: Shape, *others: Body) -> CollisionWorld:
    return CollisionWorld(scene(body("lead", leader_shape, pose(5.0), static=False), *(others or (UNIT_BOX,))))


def sd(world: CollisionWorld, x: float, y: float = 0.0, z: float = 0.0, r: np.ndarray = I3) -> float:
    return world.signed_distance(np.array([x, y, z]), r)


@pytest.mark.parametrize(
    ("shape", "half_x"),
    [
        (Box(size=(1.0, 1.0, 1.0)), 0.5),
        (Cylinder(radius=0.5, length=1.0), 0.5),
        (Sphere(radius=0.5), 0.5),
        (mesh_box((1.0, 1.0, 1.0)), 0.5),
        (open_box((1.0, 1.0, 1.0)), 0.5),
    ],
    ids=["box", "cylinder", "sphere", "convex-mesh", "surface-mesh"],
)
@pytest.mark.parametrize("gap", [0.5, 0.05, -0.05, -0.2])
def test_signed_distance_against_a_box_face(shape: Shape, half_x: float, gap: float) -> None:
    """Every shape facing a unit box reads the gap when free and minus the overlap in contact."""
    world = world_with(shape)
    assert sd(world, 0.5 + half_x + gap) == pytest.approx(gap, abs=1e-6)
    m = world.measure(leader_pose=pose(0.5 + half_x + gap))
    assert m.in_collision is (gap < 0)
    assert m.penetration_m == pytest.approx(max(-gap, 0.0), abs=1e-6)
    assert m.clearance_m == pytest.approx(max(gap, 0.0), abs=1e-6)
    assert m.contacts == (("wall",) if gap < 0 else ())


def test_cylinder_is_along_local_z() -> None:
    """A cylinder of length 0.6 under a box reaches 0.3 up, and 0.1 sideways (radius)."""
    world = world_with(Cylinder(radius=0.1, length=0.6))
    assert sd(world, 0.0, 0.0, -0.5 - 0.3 - 0.2) == pytest.approx(0.2, abs=1e-9)
    assert sd(world, -0.5 - 0.1 - 0.2) == pytest.approx(0.2, abs=1e-9)


def test_quaternion_order_on_a_rotated_obstacle() -> None:
    """A 2 m long box turned 90° about z by (0, 0, sin 45°, cos 45°) lies along y (fcl wants w first)."""
    bar = body("bar", Box(size=(2.0, 0.2, 0.2)), pose(q=(0.0, 0.0, S, S)))
    world = world_with(Sphere(radius=0.1), bar)
    assert world.measure(leader_pose=pose(0.0, 1.5, 0.0)).clearance_m == pytest.approx(0.4, abs=1e-9)
    assert world.measure(leader_pose=pose(1.5, 0.0, 0.0)).clearance_m == pytest.approx(1.3, abs=1e-9)


def test_quaternion_order_on_a_rotated_leader() -> None:
    """A leader bar turned 30° about z reaches sin 30° along y, through measure and signed_distance alike."""
    q = rotvec_to_quat([0.0, 0.0, math.radians(30)])
    world = world_with(Box(size=(2.0, 0.02, 0.02)), body("wall", Box(size=(4.0, 1.0, 1.0)), pose()))
    expected = 1.5 - 0.5 - (1.0 * math.sin(math.radians(30)) + 0.01 * math.cos(math.radians(30)))
    at = pose(0.0, 1.5, 0.0, q)
    assert world.measure(leader_pose=at).clearance_m == pytest.approx(expected, abs=1e-9)
    assert world.signed_distance(*pose_arrays(at)) == pytest.approx(expected, abs=1e-9)


def test_penetration_is_depth_not_contact_depth_of_fcl() -> None:
    """A cylinder 1 cm into a box top, over its edge, reads 1 cm (fcl.collide's contact says 1.18 cm)."""
    world = world_with(Cylinder(radius=0.1, length=0.6))
    m = world.measure(leader_pose=pose(0.58, 0.0, 0.5 + 0.3 - 0.01))
    assert m.in_collision and m.penetration_m == pytest.approx(0.01, abs=1e-6)


def test_tilted_cylinder_penetration() -> None:
    """A cylinder tilted 45° about y, 2 cm into a box side, reads 2 cm."""
    r = quat_to_matrix(rotvec_to_quat([0.0, math.radians(45), 0.0]))
    reach = 0.3 * math.sin(math.radians(45)) + 0.1 * math.cos(math.radians(45))
    world = world_with(Cylinder(radius=0.1, length=0.6))
    assert sd(world, 0.5 + reach - 0.02, r=r) == pytest.approx(-0.02, abs=1e-5)


def test_measure_reports_deepest_and_nearest() -> None:
    """Contacts are sorted names, penetration is the deepest, clearance is 0 in contact."""
    a = body("b_wall", Box(size=(1.0, 1.0, 1.0)), pose(-0.55))
    b = body("a_wall", Box(size=(1.0, 1.0, 1.0)), pose(0.58))
    far = body("far", Sphere(radius=0.1), pose(0.0, 3.0))
    world = world_with(Box(size=(0.2, 0.2, 0.2)), a, b, far)
    m = world.measure(leader_pose=pose())
    assert m == CollisionMeasure(True, pytest.approx(0.05), 0.0, ("a_wall", "b_wall"))
    assert sd(world, 0.0) == pytest.approx(-0.05)


def test_measure_free_gives_smallest_clearance() -> None:
    """When free, clearance is the distance to the nearest body."""
    near = body("near", Sphere(radius=0.1), pose(0.0, 0.5))
    far = body("far", Sphere(radius=0.1), pose(0.0, -2.0))
    world = world_with(Sphere(radius=0.1), far, near)
    assert world.measure(leader_pose=pose()) == CollisionMeasure(False, 0.0, pytest.approx(0.3), ())


def test_leader_pose_from_poses_then_scene() -> None:
    """Without leader_pose the leader is at poses[leader], else at its scene pose."""
    world = world_with(Sphere(radius=0.1))
    assert world.measure().clearance_m == pytest.approx(4.4)
    assert world.measure({"lead": pose(1.0)}).clearance_m == pytest.approx(0.4)
    assert world.measure({"lead": pose(1.0)}, leader_pose=pose(2.0)).clearance_m == pytest.approx(1.4)


def test_other_movable_bodies_follow_poses() -> None:
    """Another movable body is at poses[name] when given, back at its scene pose otherwise."""
    cart = body("cart", Sphere(radius=0.1), pose(0.0, 1.0), static=False)
    world = world_with(Sphere(radius=0.1), cart)
    assert world.measure(leader_pose=pose()).clearance_m == pytest.approx(0.8)
    m = world.measure({"cart": pose(0.0, 0.15)}, leader_pose=pose())
    assert m.contacts == ("cart",) and m.penetration_m == pytest.approx(0.05, abs=1e-6)  # EPA, 4e-7 off
    assert sd(world, 0.0) == pytest.approx(-0.05, abs=1e-6)  # the fast path keeps the last poses
    assert world.measure(leader_pose=pose()).clearance_m == pytest.approx(0.8)


def test_poses_of_unknown_or_static_bodies_are_refused() -> None:
    """A pose for a body that does not exist, or is static, is refused by name."""
    world = world_with(Sphere(radius=0.1))
    with pytest.raises(InvalidParameter, match=r"no body named `ghost`; bodies: \['wall', 'lead'\]"):
        world.measure({"ghost": pose()})
    with pytest.raises(InvalidParameter, match="body `wall` is static, it cannot be given a pose"):
        world.measure({"wall": pose()})


def test_surface_mesh_obstacle_contact_and_clearance() -> None:
    """A surface-mesh obstacle gives exact clearance when free and the contact depth when shallow."""
    world = world_with(Cylinder(radius=0.1, length=0.6), body("wall", as_mesh(two_boxes(), "two boxes"), pose()))
    assert sd(world, -0.7) == pytest.approx(0.1, abs=1e-6)
    m = world.measure(leader_pose=pose(-0.57))
    assert m.contacts == ("wall",) and m.penetration_m == pytest.approx(0.03, abs=1e-6)


def test_convex_meshes_penetration_is_exact() -> None:
    """Two overlapping convex meshes read the overlap (fcl.Convex and EPA), inside included."""
    world = world_with(mesh_box((1.0, 1.0, 1.0)), body("wall", mesh_box((1.0, 1.0, 1.0)), pose()))
    m = world.measure(leader_pose=pose(0.96))
    assert m.in_collision and m.contacts == ("wall",) and m.penetration_m == pytest.approx(0.04, abs=1e-9)
    assert world.measure(leader_pose=pose(1.1)) == CollisionMeasure(False, 0.0, pytest.approx(0.1), ())
    inside = world_with(Sphere(radius=0.1), body("wall", mesh_box((1.0, 1.0, 1.0)), pose()))
    assert sd(inside, 0.0) == pytest.approx(-0.6, abs=1e-6)


def test_surface_meshes_overlap_is_a_contact() -> None:
    """Two overlapping surface meshes (fcl.distance gives 0) are in contact."""
    world = world_with(open_box((1.0, 1.0, 1.0)), body("wall", as_mesh(two_boxes(), "two boxes"), pose()))
    m = world.measure(leader_pose=pose(0.0, 0.96))
    assert m.in_collision and m.contacts == ("wall",) and m.penetration_m > 0.0
    assert world.measure(leader_pose=pose(0.0, 1.1)) == CollisionMeasure(False, 0.0, pytest.approx(0.1), ())


@pytest.mark.parametrize(
    ("mesh", "convex"),
    [
        (trimesh.creation.box(), True),
        (trimesh.creation.icosphere(subdivisions=2), True),
        (trimesh.creation.cylinder(radius=0.1, height=0.6, sections=32), True),
        (two_boxes(), False),
        (trimesh.Trimesh(trimesh.creation.box().vertices, trimesh.creation.box().faces[2:], process=False), False),
        (trimesh.creation.annulus(r_min=0.5, r_max=1.0, height=0.2), False),
    ],
    ids=["box", "icosphere", "cylinder", "two-boxes", "open-box", "annulus"],
)
def test_is_convex_solid(mesh: trimesh.Trimesh, convex: bool) -> None:
    """Closed convex meshes are recognised; open, disjoint or hollow ones are not."""
    assert is_convex_solid(np.asarray(mesh.vertices), np.asarray(mesh.faces)) is convex


def test_signed_distance_matches_measure() -> None:
    """signed_distance is clearance when free and minus penetration in contact, pose for pose."""
    world = world_with(Cylinder(radius=0.1, length=0.6), body("w2", Box(size=(0.2, 3.0, 0.2)), pose(0.0, 0.0, 0.9)))
    rng = np.random.default_rng(7)
    for _ in range(50):
        q = rng.normal(size=4)
        at = pose(*rng.uniform(-1.0, 1.0, 3), q / np.linalg.norm(q))
        m = world.measure(leader_pose=at)
        expected = -m.penetration_m if m.in_collision else m.clearance_m
        # the same pose given as a rotation matrix instead of a quaternion rounds differently, and
        # GJK stops at its tolerance (1e-6): the two agree to that, not to the last bit
        assert world.signed_distance(*pose_arrays(at)) == pytest.approx(expected, abs=1e-6)


def test_signed_distance_is_deterministic() -> None:
    """The same pose gives the same bits whatever was evaluated before."""
    world = world_with(Cylinder(radius=0.1, length=0.6))
    r = quat_to_matrix(rotvec_to_quat([0.3, -0.2, 0.5]))
    xs = list(np.linspace(0.3, 1.0, 15))
    first = [sd(world, x, 0.1, 0.2, r) for x in xs]
    again = [sd(world, x, 0.1, 0.2, r) for x in xs[::-1]][::-1]
    assert first == again


def test_signed_distance_is_continuous_through_contact() -> None:
    """Sliding into a face, the signed distance falls with slope -1 on both sides of contact."""
    world = world_with(Cylinder(radius=0.1, length=0.6))
    xs = np.linspace(0.65, 0.55, 11)
    values = np.array([sd(world, x) for x in xs])
    np.testing.assert_allclose(np.diff(values), np.diff(xs), atol=1e-6)


def test_no_other_body_is_infinitely_clear() -> None:
    """A scene with the leader alone is free with infinite clearance."""
    world = CollisionWorld(scene(body("lead", Sphere(radius=0.1), pose(), static=False)))
    assert world.measure() == CollisionMeasure(False, 0.0, math.inf, ())
    assert sd(world, 0.0) == math.inf


def test_to_message() -> None:
    """A measure becomes the bus Collision message at a tick."""
    msg = CollisionMeasure(True, 0.02, 0.0, ("a", "b")).to_message(7)
    assert msg == Collision(tick=7, in_collision=True, penetration_m=0.02, clearance_m=0.0, contacts=["a", "b"])


def test_bad_arguments_are_named() -> None:
    """Wrong array shapes, an unknown leader and an empty mesh are refused with what was expected."""
    world = world_with(Sphere(radius=0.1))
    with pytest.raises(InvalidParameter, match=r"leader_position of shape \(3,\) .* got \(2,\) and \(3, 3\)"):
        world.signed_distance(np.zeros(2), I3)
    bad = Scene(tick=0, name="s", leader="x", bodies=[UNIT_BOX], target=Target(pose=pose()))
    with pytest.raises(InvalidParameter, match=r"leader `x` is not a body of scene `s`; bodies: \['wall'\]"):
        CollisionWorld(bad)
    with pytest.raises(InvalidParameter, match="mesh `e` has no triangles"):
        world_with(Mesh(vertices=[], triangles=[], source="e"))
