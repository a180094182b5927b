"""BVH files: the real samples' figures, forward kinematics, and errors with line numbers."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from ardoise.devices.bvh import BvhClip, axis_rotation, read_bvh
from ardoise.devices.mocap_errors import MocapError

MOCAP = Path(__file__).resolve().parents[4] / "shared" / "data" / "mocap"
needs_samples = pytest.mark.skipif(not MOCAP.is_dir(), reason=f"sample mocap files absent: expected them in {MOCAP} (../shared/data/mocap)")
ZERO = " ".join(["0"] * 15)
TINY = """HIERARCHY
ROOT Hips
{
  OFFSET 1 2 3
  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
  JOINT Spine
  {
    OFFSET 0 5 0
    CHANNELS 3 Zrotation Yrotation Xrotation
    JOINT Head
    {
      OFFSET 0 2 1
      CHANNELS 3 Zrotation Yrotation Xrotation
      End Site
      {
        OFFSET 0 1 0
      }
    }
  }
  JOINT LeftLeg
  {
    OFFSET 2 -4 0
    CHANNELS 3 Zrotation Xrotation Yrotation
  }
}
MOTION
Frames: 2
Frame Time: 0.5
FRAME0
FRAME1
"""


def tiny(frame0: str = ZERO, frame1: str = ZERO, text: str = TINY) -> str:
    return text.replace("FRAME0", frame0).replace("FRAME1", frame1)


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "clip.bvh"
    path.write_text(text)
    return path


def error_of(tmp_path: Path, text: str) -> str:
    path = write(tmp_path, text)
    with pytest.raises(MocapError) as info:
        read_bvh(path)
    assert str(info.value).startswith(str(path))
    return str(info.value)[len(str(path)) :]


def cumulative_offsets(clip: BvhClip) -> list[np.ndarray]:
    out: list[np.ndarray] = []
    for joint in clip.joints:
        out.append(joint.offset + (out[joint.parent] if joint.parent >= 0 else 0.0))
    return out


@needs_samples
def test_cmu_131_01_figures() -> None:
    """131_01.bvh: 31 joints, 7 End Sites, 96 channels, 994 frames at 120 Hz, root at frame 0."""
    clip = read_bvh(MOCAP / "131_01.bvh")
    assert (len(clip.joints), clip.motion.shape, clip.frames) == (31, (994, 96), 994)
    assert sum(j.end_site is not None for j in clip.joints) == 7
    assert clip.frame_time_s == 0.0083333 and clip.rate_hz == pytest.approx(120.0, rel=1e-4)
    root = clip.joints[0]
    assert (root.name, root.parent, root.first_channel) == ("Hips", -1, 0)
    assert root.channels == ("Xposition", "Yposition", "Zposition", "Zrotation", "Yrotation", "Xrotation")
    assert clip.motion[0, :3] == pytest.approx([5.23, 16.9002, -33.8986])
    assert {"Head", "lhand", "rhand", "LeftAnkle", "RightAnkle"} <= set(clip.names)


@needs_samples
def test_mixamo_names_with_colons() -> None:
    """test_freebvh.bvh: 55 joints named mixamorig:*, 15 End Sites, 168 channels, 69 frames at 30 Hz."""
    clip = read_bvh(MOCAP / "test_freebvh.bvh")
    assert (len(clip.joints), clip.motion.shape) == (55, (69, 168))
    assert clip.rate_hz == pytest.approx(30.0, rel=1e-4)
    assert sum(j.end_site is not None for j in clip.joints) == 15
    assert clip.joints[0].name == "mixamorig:Hips" and all(":" in n for n in clip.names)
    assert clip.joints[clip.index("mixamorig:Spine")].parent == 0


@needs_samples
@pytest.mark.parametrize("name", ["131_01.bvh", "test_freebvh.bvh"])
def test_zero_motion_gives_cumulative_offsets(name: str) -> None:
    """With every channel zero, each joint sits at the sum of the offsets down to it."""
    clip = read_bvh(MOCAP / name)
    still = dataclasses.replace(clip, motion=np.zeros_like(clip.motion))
    poses = still.forward_kinematics(0)
    for joint, expected in zip(clip.joints, cumulative_offsets(clip), strict=True):
        np.testing.assert_allclose(poses[joint.name].position, expected, atol=1e-12)
        np.testing.assert_allclose(poses[joint.name].rotation, np.eye(3), atol=1e-12)


@needs_samples
def test_bone_lengths_are_kept() -> None:
    """FK keeps every bone as long as its offset (rotations are orthonormal), at any frame."""
    clip = read_bvh(MOCAP / "131_01.bvh")
    poses = clip.forward_kinematics(500)
    for joint in clip.joints[1:]:
        bone = poses[joint.name].position - poses[clip.joints[joint.parent].name].position
        assert np.linalg.norm(bone) == pytest.approx(np.linalg.norm(joint.offset), abs=1e-9)


def test_tiny_zero_pose(tmp_path: Path) -> None:
    """The hand-written skeleton at rest: positions are the cumulative offsets."""
    poses = read_bvh(write(tmp_path, tiny())).forward_kinematics(0)
    assert {n: tuple(p.position) for n, p in poses.items()} == {"Hips": (1, 2, 3), "Spine": (1, 7, 3), "Head": (1, 9, 4), "LeftLeg": (3, -2, 3)}


def test_root_z_rotation_turns_children(tmp_path: Path) -> None:
    """A 90° Zrotation on the root rotates its children's offsets about z."""
    clip = read_bvh(write(tmp_path, tiny(frame1="0 0 0 90 0 0 " + " ".join(["0"] * 9))))
    poses = clip.forward_kinematics(1)
    rz = axis_rotation(2, math.pi / 2)
    np.testing.assert_allclose(poses["Spine"].position, [1 - 5, 2, 3], atol=1e-12)
    np.testing.assert_allclose(poses["Head"].position, [1 - 7, 2, 4], atol=1e-12)
    np.testing.assert_allclose(poses["LeftLeg"].position, [1 + 4, 2 + 2, 3], atol=1e-12)
    np.testing.assert_allclose(poses["Head"].rotation, rz, atol=1e-12)


def test_rotation_channels_are_intrinsic_in_listed_order(tmp_path: Path) -> None:
    """Root "Zrotation Yrotation Xrotation" = (30, 0, 90) gives R = Rz(30) @ Rx(90), not Rx @ Rz."""
    clip = read_bvh(write(tmp_path, tiny("0 0 0 30 0 90 " + " ".join(["0"] * 9))))
    expected = axis_rotation(2, math.radians(30)) @ axis_rotation(0, math.radians(90))
    np.testing.assert_allclose(clip.forward_kinematics(0)["Hips"].rotation, expected, atol=1e-12)
    assert not np.allclose(expected, axis_rotation(0, math.radians(90)) @ axis_rotation(2, math.radians(30)))


def test_position_channels_add_to_offset_and_scale(tmp_path: Path) -> None:
    """Root position channels add to its offset; scale multiplies every position."""
    clip = read_bvh(write(tmp_path, tiny("10 0 -3 " + " ".join(["0"] * 12))))
    poses = clip.forward_kinematics(0, scale=0.5)
    assert tuple(poses["Hips"].position) == (5.5, 1.0, 0.0)
    assert tuple(poses["Head"].position) == (5.5, 4.5, 0.5)


def test_frame_and_scale_are_checked(tmp_path: Path) -> None:
    """forward_kinematics rejects a frame out of range and a non-positive scale."""
    clip = read_bvh(write(tmp_path, tiny()))
    with pytest.raises(MocapError, match=r"frame 2 out of range, expected 0 <= frame < 2"):
        clip.forward_kinematics(2)
    with pytest.raises(MocapError, match=r"scale must be a positive number, got 0.0"):
        clip.forward_kinematics(0, scale=0.0)
    with pytest.raises(MocapError, match=r"no joint 'Tail'; joints: Hips, Spine, Head, LeftLeg"):
        clip.index("Tail")


def test_motion_is_read_only(tmp_path: Path) -> None:
    """The motion array of a clip cannot be written."""
    with pytest.raises(ValueError):
        read_bvh(write(tmp_path, tiny())).motion[0, 0] = 1.0


@pytest.mark.parametrize(
    ("old", "new", "expected"),
    [
        ("HIERARCHY\n", "", ":1: expected HIERARCHY at the start of a BVH file, got 'ROOT'"),
        ("MOTION\nFrames: 2\nFrame Time: 0.5\nFRAME0\nFRAME1\n", "", ": no MOTION section after the HIERARCHY"),
        (
            "3 Zrotation Yrotation Xrotation\n    JOINT Head",
            "3 Wrotation Yrotation Xrotation\n    JOINT Head",
            ":9: unknown channel 'Wrotation' in Spine, expected one of Xposition, Yposition, Zposition,",
        ),
        ("3 Zrotation Yrotation Xrotation\n    JOINT Head", "3 Zrotation Zrotation Xrotation\n    JOINT Head", ":9: unknown channel order in Spine: Zrotation listed twice"),
        ("3 Zrotation Xrotation Yrotation", "3 Zrotation Xposition Yrotation", ":23: unknown channel order in LeftLeg: Xposition after a rotation channel"),
        ("3 Zrotation Yrotation Xrotation\n    JOINT Head", "6 Zrotation Yrotation Xrotation\n    JOINT Head", ":10: CHANNELS of Spine declares 6 channels, found 3 before 'JOINT'"),
        ("3 Zrotation Yrotation Xrotation\n    JOINT Head", "2 Zrotation Yrotation Xrotation\n    JOINT Head", ":9: CHANNELS of Spine declares 2 channels, found more ('Xrotation')"),
        ("CHANNELS 3 Zrotation Xrotation Yrotation", "CHANNELS three Zrotation Xrotation Yrotation", ":23: CHANNELS of LeftLeg: count 'three' is not a whole number"),
        ("OFFSET 2 -4 0", "OFFSET 2 -4 zero", ":22: OFFSET z of LeftLeg: 'zero' is not a number"),
        ("OFFSET 2 -4 0", "OFFSET 2 nan 0", ":22: OFFSET y of LeftLeg: 'nan' is not finite"),
        ("JOINT LeftLeg", "JOINT Spine", ": joint name 'Spine' is used twice"),
        ("Frames: 2", "Frames: two", ":27: Frames: 'two' is not a whole number"),
        ("Frame Time: 0.5", "Frame Time: 0", ":28: Frame Time: '0', expected a positive number of seconds"),
        ("Frames: 2\n", "", ":27: expected 'Frames: <value>' after MOTION, got 'Frame Time: 0.5'"),
        ("FRAME1\n", "FRAME1\n" + ZERO + "\n", ":31 (frame 2): more frame lines than 'Frames: 2' declares"),
        ("FRAME1\n", "", ": truncated: 'Frames: 2' declares 2 frames, the file ends after 1 (line 29)"),
        ("FRAME1", " ".join(["0"] * 14), ":30 (frame 1): expected 15 values, one per channel, got 14 (file truncated?)"),
        ("FRAME1", " ".join(["0"] * 16), ":30 (frame 1): expected 15 values, one per channel, got 16"),
        ("FRAME0", "0 0 0 abc " + " ".join(["0"] * 11), ":29 (frame 0): value 3 'abc' is not a number"),
        ("FRAME0", "nan " + " ".join(["0"] * 14), ":29 (frame 0): value 0 is 'nan', expected a finite number"),
        ("FRAME1", " ".join(["0"] * 14) + " -inf", ":30 (frame 1): value 14 is '-inf', expected a finite number"),
    ],
)
def test_errors_name_the_line(tmp_path: Path, old: str, new: str, expected: str) -> None:
    """Each malformed file gives a MocapError naming the line and what was expected."""
    text = TINY.replace(old, new)
    assert text != TINY
    assert expected in error_of(tmp_path, tiny(text=text))


def test_empty_file(tmp_path: Path) -> None:
    """An empty file asks for HIERARCHY."""
    assert ":0: expected HIERARCHY at the start of a BVH file, got an empty file" in error_of(tmp_path, "")


@needs_samples
def test_truncated_real_file(tmp_path: Path) -> None:
    """131_01.bvh cut in the middle of a frame line names that line as truncated."""
    text = (MOCAP / "131_01.bvh").read_text()
    msg = error_of(tmp_path, text[: len(text) // 2])
    assert "expected 96 values, one per channel, got" in msg and "(file truncated?)" in msg


def test_a_capture_with_no_frames_is_refused_in_one_line(tmp_path: Path) -> None:
    """``Frames: 0`` is refused at load, naming the file and the line, not left to crash a player."""
    path = tmp_path / "zero.bvh"
    path.write_text("HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 3 Xposition Yposition Zposition\n\tEnd Site\n\t{\n\t\tOFFSET 0 0 1\n\t}\n}\nMOTION\nFrames: 0\nFrame Time: 0.01\n")
    with pytest.raises(MocapError) as info:
        read_bvh(path)
    assert str(info.value) == f"{path}:12: Frames: 0, expected at least one frame to play"
