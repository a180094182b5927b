"""Mapping files: markers and joints to control points, axis re-mapping, and file errors."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from ardoise.devices.bvh import read_bvh
from ardoise.devices.c3d import MarkerClip, read_c3d
from ardoise.devices.mapping import ControlPoint, JointMapping, MarkerMapping, axes_matrix, load_mapping
from ardoise.devices.mocap_errors import MocapError
from ardoise.sim.model.rotations import quat_to_matrix

MOCAP = Path(__file__).resolve().parents[4] / "shared" / "data" / "mocap"
MAPPINGS = Path(__file__).resolve().parents[3] / "devices" / "mappings"
needs_samples = pytest.mark.skipif(not MOCAP.is_dir(), reason=f"sample mocap files absent: expected them in {MOCAP} (../shared/data/mocap)")
CMU_SCALE = 0.056444  # CMU units → [m]
BOX = ("boite:gauche_ext", "boite:droite_ext", "boite:avant_gauche", "boite:arriere_droit")
TINY_BVH = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
  JOINT Spine
  {
    OFFSET 0 1 0
    CHANNELS 3 Zrotation Yrotation Xrotation
  }
}
MOTION
Frames: 1
Frame Time: 0.01
1 2 3 90 0 0 0 0 0
"""
GOOD = "kind: joints\nscale: 2.0\noffset: [0, 0, 1]\naxes: [y, z, x]\ncontrol_points:\n  pelvis: {joint: Hips}\n"


def write(tmp_path: Path, text: str, name: str = "mapping.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def error_of(tmp_path: Path, text: str) -> str:
    path = write(tmp_path, text)
    with pytest.raises(MocapError) as info:
        load_mapping(path)
    assert str(info.value).startswith(str(path))
    return str(info.value)[len(str(path)) :]


def marker_clip(positions: np.ndarray, names: tuple[str, ...]) -> MarkerClip:
    return MarkerClip("synthetic.c3d", 100.0, 0, names, positions, "mm")


@needs_samples
def test_cmu_mapping_on_131_01() -> None:
    """cmu_bvh.yaml turns 131_01.bvh into six Z-up control points in metres with orientations."""
    mapping, clip = load_mapping(MAPPINGS / "cmu_bvh.yaml"), read_bvh(MOCAP / "131_01.bvh")
    assert isinstance(mapping, JointMapping) and mapping.kind == "joints"
    points = mapping.control_points(clip, 0)
    assert list(points) == ["pelvis", "head", "left_hand", "right_hand", "left_foot", "right_foot"]
    x, y, z = 5.23, 16.9002, -33.8986  # root position at frame 0, Y-up
    assert points["pelvis"].position_m == pytest.approx((CMU_SCALE * x, -CMU_SCALE * z, CMU_SCALE * y), abs=1e-6)
    assert points["head"].position_m[2] > 1.2 and points["left_foot"].position_m[2] < 0.2  # Z-up, metres
    p = axes_matrix(("x", "-z", "y"))
    fk = clip.forward_kinematics(0)
    for name, joint in (("pelvis", "Hips"), ("right_hand", "rhand")):
        orientation = points[name].orientation
        assert orientation is not None
        np.testing.assert_allclose(quat_to_matrix(orientation), p @ fk[joint].rotation @ p.T, atol=1e-12)


@needs_samples
def test_vicon_box_mapping() -> None:
    """vicon_box.yaml: the box is the mean of its markers, skipping occluded ones; no orientation."""
    mapping, clip = load_mapping(MAPPINGS / "vicon_box.yaml"), read_c3d(MOCAP / "Vicon.c3d")
    assert isinstance(mapping, MarkerMapping)
    columns = [clip.index(n) for n in BOX]
    box = mapping.control_points(clip, 0)["box"]
    assert box == ControlPoint(tuple(clip.frame(0)[columns].mean(axis=0)), None)  # type: ignore[arg-type]
    hidden = np.flatnonzero(np.isnan(clip.positions_m[:, columns[0], 0]))[0]
    visible = clip.frame(int(hidden))[columns[1:]]
    box = mapping.control_points(clip, int(hidden))["box"]
    assert box is not None and box.position_m == pytest.approx(tuple(visible.mean(axis=0)))


def test_all_markers_occluded_gives_none() -> None:
    """A control point whose markers are all occluded at a frame is None."""
    positions = np.array([[[np.nan] * 3, [1.0, 2.0, 3.0]]])
    mapping = MarkerMapping("m.yaml", {"a": ("A",), "b": ("A", "B")}, scale=2.0, offset=(0.0, 0.0, 1.0))
    assert mapping.control_points(marker_clip(positions, ("A", "B")), 0) == {"a": None, "b": ControlPoint((2.0, 4.0, 7.0), None)}


def test_axes_scale_offset_on_joints(tmp_path: Path) -> None:
    """axes [y, z, x] maps positions p' = scale P p + offset and rotations R' = P R Pᵀ."""
    mapping = load_mapping(write(tmp_path, GOOD))
    clip = read_bvh(write(tmp_path, TINY_BVH, "tiny.bvh"))
    points = mapping.control_points(clip, 0)
    assert points["pelvis"].position_m == (4.0, 6.0, 3.0)  # 2 · (y, z, x) + (0, 0, 1) for (1, 2, 3)
    s = math.sqrt(0.5)  # 90° about the file's z, which is the output y
    assert points["pelvis"].orientation == pytest.approx((0.0, s, 0.0, s))


def test_axes_matrix_rejects_mirrors() -> None:
    """axes must be a rotation: each axis once, det = +1."""
    np.testing.assert_array_equal(axes_matrix(("x", "-z", "y")), [[1, 0, 0], [0, 0, -1], [0, 1, 0]])
    with pytest.raises(MocapError, match=r"axes \['x', 'y', '-z'\] mirror space \(det = -1\)"):
        axes_matrix(("x", "y", "-z"))
    with pytest.raises(MocapError, match=r"must use each of x, y and z once"):
        axes_matrix(("x", "x", "z"))


@needs_samples
def test_check_lists_missing_and_available_names() -> None:
    """check() names the missing joints and lists those the clip has."""
    mapping = JointMapping("m.yaml", {"pelvis": "Hips", "nose": "Nose", "hand": "RightHand"})
    with pytest.raises(MocapError) as info:
        mapping.check(read_bvh(MOCAP / "131_01.bvh"))
    assert "m.yaml: joints missing from" in str(info.value)
    assert "131_01.bvh: Nose, RightHand; available: Hips, LHipJoint, LeftHip," in str(info.value)


def test_check_rejects_the_wrong_clip_kind(tmp_path: Path) -> None:
    """A joints mapping given a marker clip says which clip type it needs."""
    mapping = load_mapping(write(tmp_path, GOOD))
    clip = marker_clip(np.zeros((1, 1, 3)), ("Hips",))
    with pytest.raises(MocapError, match=r"a 'joints' mapping needs a BvhClip, got a MarkerClip"):
        mapping.control_points(clip, 0)
    with pytest.raises(MocapError, match=r"markers missing from synthetic.c3d: A; available: Hips"):
        MarkerMapping("m.yaml", {"p": ("A",)}).check(clip)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (GOOD + "  head: {joint: Head, weight: 2}\n", ":7: field `control_points.head.weight`: unknown field `weight`"),
        (GOOD.replace("scale: 2.0", "gain: 2.0"), ":2: field `gain`: unknown field `gain`"),
        (GOOD.replace("kind: joints", "kind: bones"), ":1: field `kind`: Invalid value 'bones'"),
        (GOOD.replace("kind: joints\n", ""), "field `<root>`: missing required field `kind`"),
        (GOOD.replace("[y, z, x]", "[x, y, -z]"), ":4: field `axes`: axes ['x', 'y', '-z'] mirror space (det = -1)"),
        (GOOD.replace("[y, z, x]", "[x, w, z]"), ":4: field `axes`: axis 'w' is not one of x, y, z, -x, -y, -z"),
        (GOOD.replace("[y, z, x]", "[x, y]"), ":4: field `axes`: Expected `array` of length 3, got 2"),
        (GOOD.replace("scale: 2.0", "scale: -1"), ":2: field `scale`: expected a positive number, got -1.0"),
        (GOOD.replace("[0, 0, 1]", "[0, 0, .nan]"), ":3: field `offset`: expected finite numbers [m], got [0.0, 0.0, nan]"),
        (GOOD.replace("{joint: Hips}", "{joint: ''}"), ":6: field `control_points.pelvis`: expected non-empty"),
        ("kind: markers\ncontrol_points:\n  box: {markers: []}\n", ":3: field `control_points.box`: expected non-empty"),
        ("kind: markers\ncontrol_points: {}\n", ":2: field `control_points`: expected at least one control point"),
        ("kind: markers\ncontrol_points:\n  box: {joint: Hips}\n", ":3: field `control_points.box.joint`: unknown field `joint`"),
        (GOOD + "---\n" + GOOD, ":7: not valid YAML: but found another document"),
        ("", ": empty file, expected a mapping with kind: markers or kind: joints"),
    ],
)
def test_file_errors_name_line_and_field(tmp_path: Path, text: str, expected: str) -> None:
    """Each malformed mapping file names its line, the field and what was expected."""
    assert expected in error_of(tmp_path, text)


def test_missing_file(tmp_path: Path) -> None:
    """A missing mapping file is a MocapError that says so."""
    with pytest.raises(MocapError, match=r"no such file \(expected a YAML mapping file\)"):
        load_mapping(tmp_path / "none.yaml")
