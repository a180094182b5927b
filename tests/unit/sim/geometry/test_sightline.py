"""The sight-line test on hand-built scenes (python-fcl, no bus).

::

    eye (0, 0, 1) ──────────── [screen] ──────────── target (2, 0, 1)
                            x = 1, 0.2 m thick
"""

from __future__ import annotations

import math

import fcl
import numpy as np
import pytest

from ardoise.bus import messages as m
from ardoise.errors import InvalidParameter
from ardoise.sim.geometry.sightline import TARGET_MARGIN_M, Sightline

EYE = (0.0, 0.0, 1.0)
TARGET = (2.0, 0.0, 1.0)
WIDTH = 0.2  # of the screen along x [m]


def pose(x: float, y: float = 0.0, z: float = 1.0) -> m.Pose:
    return m.Pose((x, y, z))


def scene(*bodies: m.Body) -> m.Scene:
    ball = m.Body("ball", m.Sphere(0.05), pose(-3.0, 3.0), static=False)
    return m.Scene(tick=0, name="sight", leader="ball", bodies=[*bodies, ball], target=m.Target(pose(*TARGET[:1])))


def screen(x: float = 1.0, y: float = 0.0, static: bool = True, name: str = "screen") -> m.Body:
    return m.Body(name, m.Box((WIDTH, 0.5, 0.5)), pose(x, y), static=static)


def test_a_box_between_eye_and_target_blocks() -> None:
    """A box across the segment is named; nothing else is."""
    assert Sightline(scene(screen())).blocked(EYE, TARGET) == ["screen"]


def test_a_box_moved_aside_does_not_block() -> None:
    """A movable box placed off the segment by ``poses`` no longer blocks; back on it, it does."""
    line = Sightline(scene(screen(static=False)))
    assert line.blocked(EYE, TARGET, poses={"screen": pose(1.0, 1.0)}) == []
    assert line.blocked(EYE, TARGET, poses={"screen": pose(1.0, 0.0)}) == ["screen"]
    assert line.blocked(EYE, TARGET) == ["screen"]  # its scene pose where no pose is given


def test_a_box_beside_the_segment_does_not_block() -> None:
    """A static box 1 cm clear of the segment does not block (the capsule is 1 mm thick)."""
    assert Sightline(scene(screen(y=0.26))).blocked(EYE, TARGET) == []


def test_the_target_on_a_wall_is_not_hidden_by_the_wall() -> None:
    """A target on the face of a wall: the sight line stops 1 cm short of it, so the wall does not count."""
    wall = m.Body("wall", m.Box((0.1, 2.0, 2.0)), pose(2.05))
    line = Sightline(scene(wall))
    assert line.blocked(EYE, TARGET) == []
    assert line.blocked(EYE, (2.0 + TARGET_MARGIN_M + 0.01, 0.0, 1.0)) == ["wall"]


def test_excluded_bodies_never_block() -> None:
    """A body named in ``exclude`` is not tested."""
    line = Sightline(scene(screen()), exclude=["screen"])
    assert line.blocked(EYE, TARGET) == [] and line.bodies == ("ball",)


def test_skins_block_and_are_named() -> None:
    """Placed fcl objects passed as a skin block like bodies, under their body's name."""
    part = fcl.CollisionObject(fcl.Sphere(0.1), fcl.Transform(np.array([1.0, 0.0, 1.0])))
    assert Sightline(scene()).blocked(EYE, TARGET, skins={"manikin": [part]}) == ["manikin"]


def test_length_inside_a_box_is_its_width() -> None:
    """Straight through a box of width w: w; at an angle φ to its normal: w / cos φ."""
    line = Sightline(scene(screen()))
    assert line.blocked_length(EYE, TARGET) == pytest.approx(WIDTH, abs=1e-5)
    far = (2.0, 0.2, 1.0)
    assert line.blocked_length(EYE, far) == pytest.approx(WIDTH / math.cos(math.atan2(0.2, 2.0)), abs=1e-5)
    assert line.blocked_length(EYE, (2.0, 2.0, 1.0)) == 0.0


def test_length_counts_overlapping_bodies_once() -> None:
    """Two boxes overlapping by half their width: 1.5 w, not 2 w."""
    line = Sightline(scene(screen(), screen(x=1.0 + WIDTH / 2, name="second")))
    assert line.blocked_length(EYE, TARGET) == pytest.approx(1.5 * WIDTH, abs=1e-5)


def test_length_from_an_eye_inside_a_box() -> None:
    """An eye inside the box: from the eye to the exit face."""
    line = Sightline(scene(screen()))
    assert line.blocked_length((1.0, 0.0, 1.0), TARGET) == pytest.approx(WIDTH / 2, abs=1e-5)
    assert line.blocked((1.0, 0.0, 1.0), TARGET) == ["screen"]


def test_bad_points_and_names_are_refused_with_what_was_expected() -> None:
    """An eye that is not 3 finite coordinates, or an excluded name not in the scene, raises saying what was expected."""
    line = Sightline(scene(screen()))
    with pytest.raises(InvalidParameter, match=r"expected eye as 3 finite coordinates \[m\], got \[0.0, 1.0\]"):
        line.blocked((0.0, 1.0), TARGET)
    with pytest.raises(InvalidParameter, match=r"expected target as 3 finite coordinates"):
        line.blocked_length(EYE, (math.nan, 0.0, 0.0))
    with pytest.raises(InvalidParameter, match=r"cannot exclude \['nope'\].*bodies: \['screen', 'ball'\]"):
        Sightline(scene(screen()), exclude=["nope"])
