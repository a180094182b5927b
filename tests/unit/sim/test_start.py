"""Seeded start poses: the leader's start drawn within the half-ranges, the same for a seed."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ardoise.bus import messages as m
from ardoise.errors import InvalidParameter
from ardoise.sim.model.rotations import angle_between_quats, quat_to_matrix, rpy_to_quat
from ardoise.sim.start import StartJitter, jitter_start

from ..builders import pose, scene

TILTED = tuple(float(c) for c in rpy_to_quat(0.0, math.radians(75), math.radians(15)))
JITTER = StartJitter(position_m=(0.1, 0.15, 0.2), yaw_deg=10.0, rpy_deg=(5.0, 3.0, 2.0))
SEEDS = range(1, 41)


def leader(s: m.Scene) -> m.Pose:
    return next(b.pose for b in s.bodies if b.name == s.leader)


def start() -> m.Scene:
    return scene(ball=pose(-0.8, 0.45, 1.35, TILTED))


def test_seed_zero_is_the_scene_as_written() -> None:
    """Seed 0 returns the very scene it was given, whatever the jitter."""
    s = start()
    assert jitter_start(s, JITTER, 0) is s


def test_no_jitter_is_the_scene_as_written() -> None:
    """With every half-range 0 any seed returns the scene unchanged."""
    s = start()
    assert jitter_start(s, StartJitter(), 7) is s


def test_same_seed_same_start_other_seed_other_start() -> None:
    """A seed always gives the same start; two seeds give two starts."""
    a, b, c = (jitter_start(start(), JITTER, seed) for seed in (7, 7, 8))
    assert a == b
    assert leader(a) != leader(c)
    assert leader(a) != leader(start())


def test_only_the_leader_moves() -> None:
    """The static bodies and the target keep their poses."""
    s = start()
    j = jitter_start(s, JITTER, 3)
    assert [b for b in j.bodies if b.name != s.leader] == [b for b in s.bodies if b.name != s.leader]
    assert j.target == s.target and j.name == s.name and j.tick == s.tick


@pytest.mark.parametrize("seed", SEEDS)
def test_position_within_the_half_ranges(seed: int) -> None:
    """Each coordinate moves by at most its half-range; the quaternion stays unit."""
    p0 = np.array(leader(start()).position)
    p = leader(jitter_start(start(), JITTER, seed))
    assert np.all(np.abs(np.array(p.position) - p0) <= np.array(JITTER.position_m))
    assert abs(np.linalg.norm(p.orientation) - 1.0) < 1e-12


@pytest.mark.parametrize("seed", SEEDS)
def test_yaw_turns_about_the_world_vertical_within_its_half_range(seed: int) -> None:
    """A yaw-only jitter turns the body about world z, by at most yaw_deg, in place:
    R' = Rz R keeps the last row of R (each body axis's height)."""
    q0, p0 = leader(start()).orientation, leader(start()).position
    p = leader(jitter_start(start(), StartJitter(yaw_deg=10.0), seed))
    assert p.position == p0
    assert angle_between_quats(q0, p.orientation) <= math.radians(10.0) + 1e-12
    assert np.allclose(quat_to_matrix(p.orientation)[2], quat_to_matrix(q0)[2], atol=1e-12)


@pytest.mark.parametrize("seed", SEEDS)
def test_body_rpy_within_its_half_range(seed: int) -> None:
    """A body-frame roll/pitch/yaw jitter turns the body by at most the combined half-ranges."""
    q0 = leader(start()).orientation
    p = leader(jitter_start(start(), StartJitter(rpy_deg=(5.0, 3.0, 2.0)), seed))
    assert angle_between_quats(q0, p.orientation) <= math.radians(5.0 + 3.0 + 2.0)


def test_a_zero_half_range_leaves_that_coordinate_exact() -> None:
    """An axis with half-range 0 keeps its coordinate to the bit."""
    p0 = leader(start()).position
    for seed in SEEDS:
        p = leader(jitter_start(start(), StartJitter(position_m=(0.1, 0.0, 0.0)), seed)).position
        assert p[1:] == p0[1:]


def test_widening_one_range_keeps_the_other_draws() -> None:
    """The seven draws come in a fixed order: adding a yaw range does not move x."""
    a = leader(jitter_start(start(), StartJitter(position_m=(0.1, 0.0, 0.0)), 11))
    b = leader(jitter_start(start(), StartJitter(position_m=(0.1, 0.0, 0.0), yaw_deg=10.0), 11))
    assert a.position == b.position and a.orientation != b.orientation


def test_draws_cover_both_signs() -> None:
    """Over many seeds the start goes both ways of the written one (uniform in ±half-range)."""
    x0 = leader(start()).position[0]
    dx = [leader(jitter_start(start(), JITTER, seed)).position[0] - x0 for seed in SEEDS]
    assert min(dx) < -0.05 and max(dx) > 0.05


@pytest.mark.parametrize("seed", [-1, 1.5, "7"])
def test_bad_seed_is_refused(seed: object) -> None:
    """A seed that is not an integer >= 0 is refused, saying what was expected."""
    with pytest.raises(InvalidParameter) as info:
        jitter_start(start(), JITTER, seed)  # type: ignore[arg-type]
    assert str(info.value) == f"seed must be an integer >= 0 (0: the scene as written), got {seed!r}"
