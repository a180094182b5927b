"""What a launch file configures per 6-DOF device: axis shaping and button actions.

For each output axis ``i`` (x y z rx ry rz), :meth:`Shaping.shape` takes the raw
axis named by ``axes[i]`` (negated when written ``"-z"``) and applies, in order:

1. clamp to [-1, 1] (a device pushed past full scale, or a wild value);
2. dead zone ``d = dead_zone[i]``: ``|v| <= d`` gives 0, beyond it the rest is
   rescaled, ``sign(v) * (|v| - d) / (1 - d)``, so the output starts at 0 and
   still reaches 1 at full deflection;
3. the sign from ``axes[i]`` and ``sensitivity[i]`` [output per unit input];
4. clamp to [-1, 1] again.

Finite out-of-range input (1e9) is clamped; non-finite input (NaN, +-inf) is
rejected with :class:`BadSample`, since it means a broken decoder, not a push.
Per-axis lists are indexed by output axis. Raw spacenavd counts go through
:meth:`Shaping.shape_counts`, which divides by ``full_scale`` (350 counts, as
the HID path) first.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

from ardoise.devices.device_errors import BadSample
from ardoise.errors import InvalidParameter

AXIS_NAMES = ("x", "y", "z", "rx", "ry", "rz")
FULL_SCALE = 350.0  # [counts] for a normalised deflection of 1
Axes = tuple[float, float, float, float, float, float]


def _per_axis(name: str, value: float | Sequence[float]) -> tuple[float, ...]:
    if isinstance(value, (int, float)):
        return (float(value),) * 6
    values = tuple(float(v) for v in value)
    if len(values) != 6:
        raise InvalidParameter(f"{name} must be one number or a list of 6 (x y z rx ry rz), got {len(values)} values")
    return values


def _clamp(v: float) -> float:
    return min(1.0, max(-1.0, v))


class Shaping:
    """Dead zone, sensitivity, axis map with signs, and clamping for one device."""

    def __init__(self, dead_zone: float | Sequence[float] = 0.05, sensitivity: float | Sequence[float] = 1.0, axes: Sequence[str] = AXIS_NAMES, full_scale: float = FULL_SCALE) -> None:
        self._dead = _per_axis("dead_zone", dead_zone)
        self._sens = _per_axis("sensitivity", sensitivity)
        for i, d in enumerate(self._dead):
            if not 0.0 <= d < 1.0:
                raise InvalidParameter(f"dead_zone for {AXIS_NAMES[i]} must be in [0, 1), got {d}")
        for i, s in enumerate(self._sens):
            if not (math.isfinite(s) and s >= 0.0):
                raise InvalidParameter(f"sensitivity for {AXIS_NAMES[i]} must be a finite number >= 0 (write '-{AXIS_NAMES[i]}' in axes to invert), got {s}")
        if not (math.isfinite(full_scale) and full_scale > 0):
            raise InvalidParameter(f"full_scale must be a finite number of counts > 0, got {full_scale}")
        self._full_scale = float(full_scale)
        self._axes = tuple(axes)
        self._map = self._parse_axes(self._axes)

    @staticmethod
    def _parse_axes(axes: tuple[str, ...]) -> tuple[tuple[int, float], ...]:
        if len(axes) != 6:
            raise InvalidParameter(f"axes must list 6 device axes (x y z rx ry rz), got {len(axes)}")
        sources: dict[int, int] = {}
        out = []
        for i, text in enumerate(axes):
            name = str(text).strip()
            sign = -1.0 if name.startswith("-") else 1.0
            name = name.lstrip("+-")
            if name not in AXIS_NAMES:
                raise InvalidParameter(f"axes[{i}]: expected one of {', '.join(AXIS_NAMES)} with an optional '-', got {text!r}")
            src = AXIS_NAMES.index(name)
            if src in sources:
                raise InvalidParameter(f"axes names {name!r} twice (axes[{sources[src]}] and axes[{i}]); each device axis must appear once")
            sources[src] = i
            out.append((src, sign))
        return tuple(out)

    @property
    def dead_zone(self) -> tuple[float, ...]:
        return self._dead

    @property
    def sensitivity(self) -> tuple[float, ...]:
        return self._sens

    @property
    def axes(self) -> tuple[str, ...]:
        return self._axes

    def shape(self, raw6: Sequence[float]) -> Axes:
        """Normalised raw axes (x y z rx ry rz, about [-1, 1]) -> shaped axes in [-1, 1]."""
        if len(raw6) != 6:
            raise BadSample(f"expected 6 axes (x y z rx ry rz), got {len(raw6)}")
        raw = [float(v) for v in raw6]
        for name, v in zip(AXIS_NAMES, raw):
            if not math.isfinite(v):
                raise BadSample(f"raw axis {name} is {v}; expected a finite number")
        out = []
        for i, (src, sign) in enumerate(self._map):
            v, d = _clamp(raw[src]), self._dead[i]
            v = 0.0 if abs(v) <= d else math.copysign((abs(v) - d) / (1.0 - d), v)
            out.append(_clamp(sign * self._sens[i] * v) + 0.0)  # + 0.0 turns -0.0 into 0.0
        return (out[0], out[1], out[2], out[3], out[4], out[5])

    def shape_counts(self, counts: Sequence[int | float]) -> Axes:
        """Raw device counts (spacenavd's motion integers) -> shaped axes in [-1, 1]."""
        if len(counts) != 6:
            raise BadSample(f"expected 6 axes (x y z rx ry rz), got {len(counts)}")
        return self.shape([c / self._full_scale for c in counts])


@dataclass(frozen=True)
class Action:
    """What a button asks for; turned into a control request on the bus elsewhere.

    kinds: ``pause`` / ``work`` (pause or resume ``agent``), ``rate`` (set the
    rate of ``agent`` to ``value`` > 0), ``delta_pos`` (Δ_pos = ``value`` [m]),
    ``delta_or`` (Δ_or = ``value`` [rad]), ``guide_on`` / ``guide_off`` (switch the
    physics mode's virtual guide named ``agent``).
    """

    kind: str
    agent: str | None = None
    value: float | None = None


FORMS = {
    "pause": "pause:<agent>",
    "work": "work:<agent>",
    "rate": "rate:<agent>:<value>",
    "delta_pos": "delta_pos:<value>",
    "delta_or": "delta_or:<value>",
    "guide_on": "guide_on:<guide>",
    "guide_off": "guide_off:<guide>",
}
_AGENT = re.compile(r"[A-Za-z][A-Za-z0-9_-]*\Z")


def parse_action(button: int, text: str) -> Action:
    """Parse ``"rate:attraction:1"`` and the like; errors name the button and the action."""
    if not isinstance(text, str):
        raise InvalidParameter(f"button {button}: expected an action string like 'pause:operator', got {text!r}")
    kind, *args = text.strip().split(":")
    if kind not in FORMS:
        raise InvalidParameter(f"button {button}: unknown action {kind!r} in {text!r}; expected one of " + ", ".join(FORMS.values()))
    wants_agent = kind in ("pause", "work", "rate", "guide_on", "guide_off")
    wants_value = kind in ("rate", "delta_pos", "delta_or")
    if len(args) != wants_agent + wants_value:
        raise InvalidParameter(f"button {button}: bad action {text!r}; expected {FORMS[kind]}")
    agent = args[0].strip() if wants_agent else None
    if agent is not None and not _AGENT.match(agent):
        raise InvalidParameter(f"button {button}: bad agent name {agent!r} in {text!r}; expected a letter then letters, digits, '_' or '-'")
    value = None
    if wants_value:
        try:
            value = float(args[-1])
        except ValueError:
            value = math.nan
        if not (math.isfinite(value) and value > 0):
            unit = {"delta_pos": " [m]", "delta_or": " [rad]"}.get(kind, "")
            raise InvalidParameter(f"button {button}: bad value {args[-1]!r} in {text!r}; expected a finite number > 0{unit}")
    return Action(kind, agent, value)


class ButtonMap:
    """``ButtonMap({0: "pause:operator", 3: "delta_pos:0.02"})``: button number -> Action."""

    def __init__(self, mapping: Mapping[int | str, str]) -> None:
        actions: dict[int, Action] = {}
        for key, text in mapping.items():
            button = self._button_number(key)
            if button in actions:
                raise InvalidParameter(f"button {button} is mapped twice")
            actions[button] = parse_action(button, text)
        self._actions = MappingProxyType(actions)

    @staticmethod
    def _button_number(key: int | str) -> int:
        if isinstance(key, str) and key.strip().isdigit():
            return int(key)
        if isinstance(key, int) and not isinstance(key, bool) and key >= 0:
            return key
        raise InvalidParameter(f"button {key!r}: expected a button number >= 0")

    @property
    def actions(self) -> Mapping[int, Action]:
        return self._actions

    def action(self, button: int, pressed: bool) -> Action | None:
        """The action of ``button`` when it goes down; None on release or if unmapped."""
        return self._actions.get(button) if pressed else None
