"""Read Biovision Hierarchy (BVH) motion files and compute joint poses.

A BVH file is a skeleton (``HIERARCHY``) followed by one line of channel values
per frame (``MOTION``)::

    HIERARCHY
    ROOT Hips
    {
        OFFSET 0 0 0
        CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
        JOINT Spine { OFFSET 0 5 0  CHANNELS 3 Zrotation Yrotation Xrotation
                      End Site { OFFSET 0 3 0 } }
    }
    MOTION
    Frames: 2
    Frame Time: 0.0083333
    0 0 0 0 0 0 0 0 0
    1 0 0 90 0 0 0 0 0

Conventions (those of the Biovision format and of CMU / Mixamo exports):

- positions and offsets are in file units (CMU: not metres), rotations in degrees;
- a joint's local translation is ``offset + (Xposition, Yposition, Zposition)``,
  in its parent's frame; position channels must precede rotation channels;
- rotation channels are intrinsic and applied in the order listed:
  ``Zrotation Yrotation Xrotation`` gives ``R = Rz(z) @ Ry(y) @ Rx(x)``;
- joint names are the rest of the token up to white space, so Mixamo's
  ``mixamorig:Hips`` is one name.

Every problem is a :class:`MocapError` naming the file and the line.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ardoise.devices.mocap_errors import MocapError

POSITIONS = ("Xposition", "Yposition", "Zposition")
ROTATIONS = ("Xrotation", "Yrotation", "Zrotation")
CHANNELS = POSITIONS + ROTATIONS
_KEYWORDS = {"ROOT", "JOINT", "End", "OFFSET", "CHANNELS", "{", "}", "MOTION"}

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Joint:
    """One joint of the skeleton; ``parent`` indexes ``BvhClip.joints`` (-1 for a root)."""

    name: str
    parent: int
    offset: FloatArray  # (3,) [file units] from the parent joint, in the parent's frame
    channels: tuple[str, ...]  # e.g. ("Zrotation", "Yrotation", "Xrotation")
    end_site: FloatArray | None  # (3,) [file units] offset of the End Site, if any
    first_channel: int  # column of channels[0] in BvhClip.motion


class JointPose(NamedTuple):
    """World pose of a joint: position [file units × scale] and rotation matrix (body → world)."""

    position: FloatArray  # (3,)
    rotation: FloatArray  # (3, 3)


@dataclass(frozen=True, eq=False)
class BvhClip:
    """A skeleton and its motion; ``motion[i]`` holds every channel of frame ``i``."""

    source: str
    joints: tuple[Joint, ...]  # parents come before their children
    frame_time_s: float  # [s]
    motion: FloatArray  # (frames, total channels), read-only

    @property
    def rate_hz(self) -> float:
        return 1.0 / self.frame_time_s

    @property
    def frames(self) -> int:
        return int(self.motion.shape[0])

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    def index(self, name: str) -> int:
        """Index of joint ``name``; the error lists the joints present."""
        for i, joint in enumerate(self.joints):
            if joint.name == name:
                return i
        raise MocapError(f"{self.source}: no joint {name!r}; joints: {', '.join(self.names)}")

    def forward_kinematics(self, frame: int, scale: float = 1.0) -> dict[str, JointPose]:
        """World position [file units × ``scale``] and rotation of every joint at ``frame``."""
        if not 0 <= frame < self.frames:
            raise MocapError(f"{self.source}: frame {frame} out of range, expected 0 <= frame < {self.frames}")
        if not (math.isfinite(scale) and scale > 0.0):
            raise MocapError(f"{self.source}: scale must be a positive number, got {scale}")
        row = self.motion[frame]
        poses: list[JointPose] = []
        for joint in self.joints:
            t, r = joint.offset.copy(), np.eye(3)
            for k, ch in enumerate(joint.channels):
                value, axis = float(row[joint.first_channel + k]), "XYZ".index(ch[0])
                if ch in POSITIONS:
                    t[axis] += value
                else:
                    r = r @ axis_rotation(axis, math.radians(value))
            if joint.parent < 0:
                poses.append(JointPose(scale * t, r))
            else:
                parent = poses[joint.parent]
                poses.append(JointPose(parent.position + parent.rotation @ (scale * t), parent.rotation @ r))
        return {joint.name: pose for joint, pose in zip(self.joints, poses, strict=True)}


def axis_rotation(axis: int, angle_rad: float) -> FloatArray:
    """Rotation matrix of ``angle_rad`` [rad] about axis 0 (x), 1 (y) or 2 (z)."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    i, j = (axis + 1) % 3, (axis + 2) % 3
    m = np.eye(3)
    m[i, i], m[i, j], m[j, i], m[j, j] = c, -s, s, c
    return m


class _Tokens:
    """White-space separated tokens of the HIERARCHY section, each with its line number."""

    def __init__(self, lines: list[str], src: str) -> None:
        self.src, self.items, self.pos = src, [], 0
        self.motion_line = None
        for n, line in enumerate(lines, start=1):
            words = line.replace("{", " { ").replace("}", " } ").split()
            if words[:1] == ["MOTION"]:
                self.motion_line = n
                break
            self.items += [(w, n) for w in words]
        self.last_line = len(lines)

    def error(self, line: int | None, reason: str) -> MocapError:
        return MocapError(f"{self.src}:{line if line is not None else self.last_line}: {reason}")

    def peek(self) -> tuple[str | None, int | None]:
        return self.items[self.pos] if self.pos < len(self.items) else (None, self.motion_line)

    def next(self, what: str) -> tuple[str, int]:
        if self.pos >= len(self.items):
            line = self.motion_line
            raise self.error(line, f"expected {what}, got {'MOTION' if line else 'the end of the file'}")
        word, at = self.items[self.pos]
        self.pos += 1
        return word, at

    def expect(self, word: str) -> int:
        got, line = self.next(repr(word))
        if got != word:
            raise self.error(line, f"expected {word!r}, got {got!r}")
        return line

    def number(self, what: str) -> float:
        word, line = self.next(what)
        try:
            value = float(word)
        except ValueError:
            raise self.error(line, f"{what}: {word!r} is not a number") from None
        if not math.isfinite(value):
            raise self.error(line, f"{what}: {word!r} is not finite, expected a finite number")
        return value

    def offset(self, owner: str) -> FloatArray:
        return np.array([self.number(f"OFFSET {c} of {owner}") for c in "xyz"])


def _channels(tok: _Tokens, joint: str) -> tuple[str, ...]:
    word, line = tok.next(f"the channel count of {joint}")
    if not word.isdigit():
        raise tok.error(line, f"CHANNELS of {joint}: count {word!r} is not a whole number")
    count, names = int(word), list[str]()
    for _ in range(count):
        name, at = tok.next(f"a channel name of {joint}")
        if name in _KEYWORDS:
            raise tok.error(at, f"CHANNELS of {joint} declares {count} channels, found {len(names)} before {name!r}")
        match = [c for c in CHANNELS if c.lower() == name.lower()]
        if not match:
            raise tok.error(at, f"unknown channel {name!r} in {joint}, expected one of {', '.join(CHANNELS)}")
        if match[0] in names:
            raise tok.error(at, f"unknown channel order in {joint}: {match[0]} listed twice")
        if match[0] in POSITIONS and any(n in ROTATIONS for n in names):
            raise tok.error(at, f"unknown channel order in {joint}: {match[0]} after a rotation channel (expected positions first)")
        names.append(match[0])
    return tuple(names)


def _joint(tok: _Tokens, name: str, parent: int, joints: list[Joint], columns: int) -> int:
    """Parse one joint body (after its name); append it and its children; return the columns used."""
    line = tok.expect("{")
    index, offset, end_site = len(joints), None, None
    channels: tuple[str, ...] = ()
    joints.append(Joint(name, parent, np.zeros(3), (), None, columns))  # placeholder, keeps DFS order
    used, have_channels = 0, False
    while True:
        word, at = tok.next(f"OFFSET, CHANNELS, JOINT, End Site or '}}' in {name}")
        if word == "}":
            break
        if word == "OFFSET":
            if offset is not None:
                raise tok.error(at, f"second OFFSET in {name}")
            offset = tok.offset(name)
        elif word == "CHANNELS":
            if have_channels or used:
                raise tok.error(at, f"CHANNELS of {name} must come once, before its child joints")
            channels, have_channels = _channels(tok, name), True
        elif word == "JOINT":
            child, _ = tok.next("a joint name")
            used += _joint(tok, child, index, joints, columns + len(channels) + used)
        elif word == "End":
            tok.expect("Site")
            tok.expect("{")
            tok.expect("OFFSET")
            end_site = tok.offset(f"the End Site of {name}")
            tok.expect("}")
        elif word in CHANNELS:
            raise tok.error(at, f"CHANNELS of {name} declares {len(channels)} channels, found more ({word!r})")
        else:
            raise tok.error(at, f"expected OFFSET, CHANNELS, JOINT, End Site or '}}' in {name}, got {word!r}")
    if offset is None:
        raise tok.error(line, f"joint {name} has no OFFSET")
    for v in (offset, end_site):
        if v is not None:
            v.setflags(write=False)
    joints[index] = Joint(name, parent, offset, channels, end_site, columns)
    return len(channels) + used


def _motion(lines: list[str], start: int, columns: int, src: str) -> tuple[float, FloatArray]:
    """Parse the MOTION section; ``start`` is the 1-based line after ``MOTION``."""
    header: dict[str, str] = {}
    n = start
    for key in ("Frames:", "Frame Time:"):
        while n <= len(lines) and not lines[n - 1].strip():
            n += 1
        text = lines[n - 1].strip() if n <= len(lines) else ""
        if not text.startswith(key):
            raise MocapError(f"{src}:{n}: expected '{key} <value>' after MOTION, got {text[:40]!r}")
        header[key] = text[len(key) :].strip()
        n += 1
    declared, frame_time = header["Frames:"], header["Frame Time:"]
    if not declared.isdigit():
        raise MocapError(f"{src}:{n - 2}: Frames: {declared!r} is not a whole number")
    if int(declared) == 0:
        raise MocapError(f"{src}:{n - 2}: Frames: 0, expected at least one frame to play")
    try:
        dt = float(frame_time)
    except ValueError:
        dt = math.nan
    if not (math.isfinite(dt) and dt > 0.0):
        raise MocapError(f"{src}:{n - 1}: Frame Time: {frame_time!r}, expected a positive number of seconds")
    rows: list[FloatArray] = []
    for at in range(n, len(lines) + 1):
        words = lines[at - 1].split()
        if not words:
            continue
        where = f"{src}:{at} (frame {len(rows)})"
        if len(rows) == int(declared):
            raise MocapError(f"{where}: more frame lines than 'Frames: {declared}' declares")
        if len(words) != columns:
            hint = " (file truncated?)" if at == len(lines) and len(words) < columns else ""
            raise MocapError(f"{where}: expected {columns} values, one per channel, got {len(words)}{hint}")
        try:
            row = np.array(words, dtype=float)
        except ValueError:
            bad = next(i for i, w in enumerate(words) if not _is_number(w))
            raise MocapError(f"{where}: value {bad} {words[bad]!r} is not a number") from None
        if not np.isfinite(row).all():
            bad = int(np.flatnonzero(~np.isfinite(row))[0])
            raise MocapError(f"{where}: value {bad} is {words[bad]!r}, expected a finite number")
        rows.append(row)
    if len(rows) < int(declared):
        raise MocapError(f"{src}: truncated: 'Frames: {declared}' declares {declared} frames, the file ends after {len(rows)} (line {len(lines)})")
    motion = np.vstack(rows) if rows else np.zeros((0, columns))
    motion.setflags(write=False)
    return dt, motion


def _is_number(word: str) -> bool:
    try:
        float(word)
    except ValueError:
        return False
    return True


def read_bvh(path: str | Path) -> BvhClip:
    """Parse a BVH file into its skeleton and motion."""
    src = str(path)
    try:
        lines = Path(path).read_text(encoding="utf-8-sig").splitlines()
    except FileNotFoundError:
        raise MocapError(f"{src}: no such file (expected a BVH file)") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise MocapError(f"{src}: cannot read as UTF-8 text: {exc}") from None
    tok = _Tokens(lines, src)
    word, line = tok.peek()
    if word != "HIERARCHY":
        got = repr(word) if word else ("MOTION" if line else "an empty file")
        raise tok.error(line, f"expected HIERARCHY at the start of a BVH file, got {got}")
    tok.pos += 1
    joints: list[Joint] = []
    columns = 0
    while tok.peek()[0] is not None:
        word, line = tok.next("ROOT")
        if word != "ROOT":
            raise tok.error(line, f"expected ROOT or MOTION, got {word!r}")
        name, _ = tok.next("a root joint name")
        columns += _joint(tok, name, -1, joints, columns)
    if not joints:
        raise tok.error(tok.motion_line, "no ROOT joint in HIERARCHY")
    if tok.motion_line is None:
        raise MocapError(f"{src}: no MOTION section after the HIERARCHY (line {len(lines)})")
    seen: set[str] = set()
    for joint in joints:
        if joint.name in seen:
            raise MocapError(f"{src}: joint name {joint.name!r} is used twice, expected unique names")
        seen.add(joint.name)
    frame_time, motion = _motion(lines, tok.motion_line + 1, columns, src)
    return BvhClip(src, tuple(joints), frame_time, motion)
