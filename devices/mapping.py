"""Mapping files: turn C3D markers or BVH joints into a manikin's control points.

One YAML file per marker set or skeleton::

    kind: markers          # C3D: a control point is the mean of its visible markers
    scale: 1.0             # multiplies positions (after conversion to metres)
    offset: [0, 0, 0]      # [m] added after scaling, in the output axes
    axes: [x, y, z]        # output axis i is the signed input axis axes[i]
    control_points:
      box: {markers: ["boite:gauche_ext", "boite:droite_ext"]}

    kind: joints           # BVH: position and orientation of a joint
    scale: 0.056444        # file units → metres (CMU)
    axes: [x, -z, y]       # Y-up file into Z-up
    control_points:
      pelvis: {joint: Hips}

With ``P`` the signed permutation matrix of ``axes`` (``v' = P v``), a position
becomes ``p' = scale · P p + offset`` and a rotation ``R' = P R Pᵀ``. ``P`` must be
a rotation (det P = +1): a mirroring mapping would turn rotations into
reflections, so it is rejected. Names are checked against a clip by
:meth:`Mapping.check`, which lists the missing names and the available ones.
"""

from __future__ import annotations

import math
import re
from abc import ABC, abstractmethod
from pathlib import Path
from typing import NamedTuple

import msgspec
import numpy as np
from numpy.typing import NDArray

from ardoise.devices.bvh import BvhClip
from ardoise.devices.c3d import MarkerClip
from ardoise.devices.mocap_errors import MocapError
from ardoise.errors import SpecError
from ardoise.sim.model.rotations import matrix_to_quat
from ardoise.spec.loader import convert, parse_yaml, spec_error

Vec3 = tuple[float, float, float]


class ControlPoint(NamedTuple):
    """A control point in the manikin's frame."""

    position_m: Vec3  # [m]
    orientation: tuple[float, float, float, float] | None  # quaternion (x, y, z, w); joints only


class _MarkerSet(msgspec.Struct, forbid_unknown_fields=True, frozen=True):
    markers: list[str]


class _JointRef(msgspec.Struct, forbid_unknown_fields=True, frozen=True):
    joint: str


class _Spec(msgspec.Struct, forbid_unknown_fields=True, frozen=True, kw_only=True, tag_field="kind"):
    scale: float = 1.0
    offset: Vec3 = (0.0, 0.0, 0.0)
    axes: tuple[str, str, str] = ("x", "y", "z")


class _MarkersSpec(_Spec, frozen=True, tag="markers"):
    control_points: dict[str, _MarkerSet]


class _JointsSpec(_Spec, frozen=True, tag="joints"):
    control_points: dict[str, _JointRef]


def axes_matrix(axes: tuple[str, str, str] | list[str]) -> NDArray[np.float64]:
    """The signed permutation ``P`` with ``v'[i] = ±v[j]`` for ``axes[i] = "±" + "xyz"[j]``."""
    p = np.zeros((3, 3))
    for i, name in enumerate(axes):
        sign, letter = (-1.0, name[1:]) if name.startswith("-") else (1.0, name.lstrip("+"))
        if letter not in ("x", "y", "z"):
            raise MocapError(f"axis {name!r} is not one of x, y, z, -x, -y, -z")
        p[i, "xyz".index(letter)] = sign
    if sorted(np.flatnonzero(p.any(axis=0))) != [0, 1, 2]:
        raise MocapError(f"axes {list(axes)} must use each of x, y and z once")
    if round(float(np.linalg.det(p))) != 1:
        raise MocapError(f"axes {list(axes)} mirror space (det = -1): a mirroring mapping would turn rotations into reflections; flip the sign of one axis")
    return p


class Mapping(ABC):
    """Turns one frame of a clip into named control points (see the module docstring)."""

    kind: str

    def __init__(self, source: str, scale: float, offset: Vec3, axes: tuple[str, str, str]) -> None:
        if not (math.isfinite(scale) and scale > 0.0):
            raise MocapError(f"{source}: scale must be a positive number, got {scale}")
        if not all(math.isfinite(v) for v in offset):
            raise MocapError(f"{source}: offset must be finite [m], got {list(offset)}")
        self.source, self.scale, self.axes = source, float(scale), tuple(axes)
        self.offset = np.array(offset, dtype=float)
        try:
            self.matrix = axes_matrix(axes)
        except MocapError as exc:
            raise MocapError(f"{source}: {exc}") from None

    @property
    @abstractmethod
    def names(self) -> dict[str, tuple[str, ...]]:
        """The marker or joint names each control point reads."""

    @abstractmethod
    def check(self, clip: MarkerClip | BvhClip) -> None:
        """Raise :class:`MocapError` unless ``clip`` has the right kind and every name used."""

    @abstractmethod
    def control_points(self, clip: MarkerClip | BvhClip, frame: int) -> dict[str, ControlPoint | None]:
        """Every control point at ``frame``; None where all its markers are occluded."""

    def _check(self, clip: MarkerClip | BvhClip, clip_type: type, available: tuple[str, ...], what: str) -> None:
        if not isinstance(clip, clip_type):
            raise MocapError(f"{self.source}: a {self.kind!r} mapping needs a {clip_type.__name__}, got a {type(clip).__name__}")
        present = set(available)
        missing = [n for names in self.names.values() for n in names if n not in present]
        if missing:
            raise MocapError(f"{self.source}: {what} missing from {clip.source}: {', '.join(dict.fromkeys(missing))}; available: {', '.join(available)}")

    def _position(self, p: NDArray[np.float64]) -> Vec3:
        x, y, z = self.scale * (self.matrix @ p) + self.offset
        return (float(x), float(y), float(z))


class MarkerMapping(Mapping):
    """Control points as the mean of visible markers of a :class:`MarkerClip`."""

    kind = "markers"

    def __init__(self, source: str, markers: dict[str, tuple[str, ...]], scale: float = 1.0, offset: Vec3 = (0.0, 0.0, 0.0), axes: tuple[str, str, str] = ("x", "y", "z")) -> None:
        super().__init__(source, scale, offset, axes)
        self._markers = dict(markers)

    @property
    def names(self) -> dict[str, tuple[str, ...]]:
        return dict(self._markers)

    def check(self, clip: MarkerClip | BvhClip) -> None:
        """Raise :class:`MocapError` unless ``clip`` is a MarkerClip holding every marker named."""
        self._check(clip, MarkerClip, getattr(clip, "names", ()), "markers")

    def control_points(self, clip: MarkerClip | BvhClip, frame: int) -> dict[str, ControlPoint | None]:
        self.check(clip)
        assert isinstance(clip, MarkerClip)  # check() refused any other clip
        positions = clip.frame(frame)
        out: dict[str, ControlPoint | None] = {}
        for point, markers in self._markers.items():
            xyz = positions[[clip.index(m) for m in markers]]
            visible = xyz[~np.isnan(xyz).any(axis=1)]
            out[point] = ControlPoint(self._position(visible.mean(axis=0)), None) if len(visible) else None
        return out


class JointMapping(Mapping):
    """Control points as the world pose of joints of a :class:`BvhClip`."""

    kind = "joints"

    def __init__(self, source: str, joints: dict[str, str], scale: float = 1.0, offset: Vec3 = (0.0, 0.0, 0.0), axes: tuple[str, str, str] = ("x", "y", "z")) -> None:
        super().__init__(source, scale, offset, axes)
        self._joints = dict(joints)

    @property
    def names(self) -> dict[str, tuple[str, ...]]:
        return {point: (joint,) for point, joint in self._joints.items()}

    def check(self, clip: MarkerClip | BvhClip) -> None:
        """Raise :class:`MocapError` unless ``clip`` is a BvhClip holding every joint named."""
        self._check(clip, BvhClip, getattr(clip, "names", ()), "joints")

    def control_points(self, clip: MarkerClip | BvhClip, frame: int) -> dict[str, ControlPoint | None]:
        self.check(clip)
        assert isinstance(clip, BvhClip)  # check() refused any other clip
        poses = clip.forward_kinematics(frame)  # file units; scale applied in _position
        out: dict[str, ControlPoint | None] = {}
        for point, joint in self._joints.items():
            pose = poses[joint]
            x, y, z, w = matrix_to_quat(self.matrix @ pose.rotation @ self.matrix.T)
            out[point] = ControlPoint(self._position(pose.position), (float(x), float(y), float(z), float(w)))
        return out


def _check_points(data: object, src: str, lines: dict[tuple, int]) -> None:
    """Convert each control point on its own, so that an error names it (msgspec writes keys as [...])."""
    if not isinstance(data, dict) or not isinstance(data.get("control_points"), dict):
        return
    ref = {"markers": _MarkerSet, "joints": _JointRef}.get(str(data.get("kind")))
    for name, value in data["control_points"].items() if ref else ():
        try:
            msgspec.convert(value, ref, strict=True)
        except msgspec.ValidationError as exc:
            reason = str(exc).split(" - at ")[0]
            unknown = re.search(r"unknown field `([^`]+)`", reason)
            path = ("control_points", str(name)) + ((unknown.group(1),) if unknown else ())
            reason = f"unknown field `{unknown.group(1)}`" if unknown else reason
            raise spec_error(src, lines, path, reason) from None


def load_mapping(path: str | Path) -> Mapping:
    """Read and validate a mapping file; errors name the file, the line and the field."""
    src = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise MocapError(f"{src}: no such file (expected a YAML mapping file)") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise MocapError(f"{src}: cannot read: {exc}") from None
    try:
        data, lines = parse_yaml(text, src)
        if data is None:
            raise MocapError(f"{src}: empty file, expected a mapping with kind: markers or kind: joints")
        _check_points(data, src, lines)
        spec = convert(data, _MarkersSpec | _JointsSpec, src, lines)  # type: ignore[arg-type]  # a union of Structs is no type[T]: convert() cannot take a TypeForm
        if not spec.control_points:
            raise spec_error(src, lines, ("control_points",), "expected at least one control point")
        for point, ref in spec.control_points.items():
            names = ref.markers if isinstance(ref, _MarkerSet) else [ref.joint]
            if not names or not all(n.strip() for n in names):
                raise spec_error(src, lines, ("control_points", point), "expected non-empty marker or joint names")
        if not (math.isfinite(spec.scale) and spec.scale > 0.0):
            raise spec_error(src, lines, ("scale",), f"expected a positive number, got {spec.scale}")
        if not all(math.isfinite(v) for v in spec.offset):
            raise spec_error(src, lines, ("offset",), f"expected finite numbers [m], got {list(spec.offset)}")
        try:
            axes_matrix(spec.axes)
        except MocapError as exc:
            raise spec_error(src, lines, ("axes",), str(exc)) from None
    except SpecError as exc:
        raise MocapError(str(exc)) from None
    if isinstance(spec, _MarkersSpec):
        markers = {p: tuple(ref.markers) for p, ref in spec.control_points.items()}
        return MarkerMapping(src, markers, spec.scale, spec.offset, spec.axes)
    joints = {p: ref.joint for p, ref in spec.control_points.items()}
    return JointMapping(src, joints, spec.scale, spec.offset, spec.axes)
