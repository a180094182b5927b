"""6-DOF shaping (dead zone, sensitivity, axis map, clamping) and button actions."""

from __future__ import annotations

import math

import pytest

from ardoise.devices.device_errors import BadSample
from ardoise.devices.shaping import Action, ButtonMap, Shaping
from ardoise.errors import InvalidParameter

ZERO = (0.0,) * 6


def error_of(**kwargs: object) -> str:
    with pytest.raises(InvalidParameter) as info:
        Shaping(**kwargs)  # type: ignore[arg-type]
    return str(info.value)


def button_error(mapping: dict[object, object]) -> str:
    with pytest.raises(InvalidParameter) as info:
        ButtonMap(mapping)  # type: ignore[arg-type]
    return str(info.value)


def test_dead_zone_zeroes_small_values() -> None:
    """Inputs within the dead zone, either sign, give exactly 0."""
    assert Shaping(dead_zone=0.05).shape([0.05, -0.04, 0.0, 0.01, -0.05, 0.049]) == ZERO


def test_dead_zone_rescales_the_rest() -> None:
    """Beyond the dead zone the output starts at 0 and still reaches 1 at full deflection."""
    out = Shaping(dead_zone=0.2).shape([0.6, -1.0, 0.2 + 1e-9, 1.0, 0.0, -0.6])
    assert out == pytest.approx((0.5, -1.0, 0.0, 1.0, 0.0, -0.5), abs=1e-8)


def test_per_axis_dead_zone() -> None:
    """A list of 6 dead zones applies one per output axis."""
    out = Shaping(dead_zone=[0.0, 0.5, 0, 0, 0, 0]).shape([0.3, 0.3, 0, 0, 0, 0])
    assert out == pytest.approx((0.3, 0.0, 0, 0, 0, 0))


def test_scalar_and_per_axis_sensitivity() -> None:
    """Sensitivity multiplies each output axis; a list sets one per axis."""
    assert Shaping(dead_zone=0, sensitivity=0.5).shape([0.8] * 6) == pytest.approx((0.4,) * 6)
    out = Shaping(dead_zone=0, sensitivity=[1, 2, 0, 1, 1, 0.25]).shape([0.4] * 6)
    assert out == pytest.approx((0.4, 0.8, 0.0, 0.4, 0.4, 0.1))


def test_axis_map_with_signs() -> None:
    """axes[i] names the source of output i; a leading '-' inverts it."""
    shaping = Shaping(dead_zone=0, axes=["y", "-x", "-z", "rx", "-rz", "ry"])
    assert shaping.shape([0.1, 0.2, 0.3, 0.4, 0.5, 0.6]) == pytest.approx((0.2, -0.1, -0.3, 0.4, -0.6, 0.5))


def test_output_is_clamped_after_sensitivity() -> None:
    """A high sensitivity saturates at +-1 rather than exceeding it."""
    assert Shaping(dead_zone=0, sensitivity=3).shape([0.5, -0.5, 0, 0, 0, 1]) == (1.0, -1.0, 0, 0, 0, 1.0)


def test_absurd_finite_values_are_clamped() -> None:
    """1e9 and -1e9 (a wild decoder or a saturated device) clamp to +-1: clamped, not rejected."""
    assert Shaping().shape([1e9, -1e9, 0, 0, 0, 0])[:2] == (1.0, -1.0)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_values_are_rejected(bad: float) -> None:
    """NaN and infinities are rejected, naming the axis: they mean a bug, not a push."""
    with pytest.raises(BadSample) as info:
        Shaping().shape([0, 0, 0, 0, bad, 0])
    assert str(info.value) == f"raw axis ry is {bad}; expected a finite number"


def test_wrong_number_of_axes_is_rejected() -> None:
    """A sample of 5 values says 6 were expected."""
    with pytest.raises(BadSample) as info:
        Shaping().shape([0.0] * 5)
    assert str(info.value) == "expected 6 axes (x y z rx ry rz), got 5"


def test_spacenavd_counts_are_normalised_by_full_scale() -> None:
    """shape_counts divides by full_scale (350 by default) before shaping."""
    assert Shaping(dead_zone=0).shape_counts([350, -175, 0, 35, 0, 700]) == pytest.approx((1, -0.5, 0, 0.1, 0, 1))
    assert Shaping(dead_zone=0, full_scale=500).shape_counts([250, 0, 0, 0, 0, 0])[0] == pytest.approx(0.5)


def test_bad_parameters_name_what_was_expected() -> None:
    """Each bad parameter names the field, the rule and the value."""
    assert error_of(dead_zone=1.0) == "dead_zone for x must be in [0, 1), got 1.0"
    assert error_of(sensitivity=[1, 1, -1, 1, 1, 1]) == ("sensitivity for z must be a finite number >= 0 (write '-z' in axes to invert), got -1.0")
    assert error_of(sensitivity=[1, 2]) == "sensitivity must be one number or a list of 6 (x y z rx ry rz), got 2 values"
    assert error_of(sensitivity=math.nan).startswith("sensitivity for x must be a finite number >= 0")
    assert error_of(full_scale=0) == "full_scale must be a finite number of counts > 0, got 0"


def test_bad_axis_maps_are_rejected() -> None:
    """Unknown names, duplicates and wrong lengths in axes are explained."""
    assert error_of(axes=["x", "y", "w", "rx", "ry", "rz"]) == ("axes[2]: expected one of x, y, z, rx, ry, rz with an optional '-', got 'w'")
    assert error_of(axes=["x", "z", "-z", "rx", "ry", "rz"]) == ("axes names 'z' twice (axes[1] and axes[2]); each device axis must appear once")
    assert error_of(axes=["x", "y"]) == "axes must list 6 device axes (x y z rx ry rz), got 2"


def test_button_actions_are_parsed() -> None:
    """The four launch-file forms become Actions with kind, agent and value."""
    buttons = ButtonMap({0: "pause:operator", 1: "work:operator", 2: "rate:attraction:1", "3": "delta_pos:0.02", 4: "delta_or:0.1"})
    assert buttons.actions == {
        0: Action("pause", "operator"),
        1: Action("work", "operator"),
        2: Action("rate", "attraction", 1.0),
        3: Action("delta_pos", None, 0.02),
        4: Action("delta_or", None, 0.1),
    }


def test_action_fires_on_press_only() -> None:
    """action() returns the Action on press, None on release and for unmapped buttons."""
    buttons = ButtonMap({0: "pause:operator"})
    assert buttons.action(0, pressed=True) == Action("pause", "operator")
    assert buttons.action(0, pressed=False) is None
    assert buttons.action(7, pressed=True) is None


@pytest.mark.parametrize(
    ("mapping", "message"),
    [
        (
            {2: "jump:operator"},
            "button 2: unknown action 'jump' in 'jump:operator'; expected one of "
            "pause:<agent>, work:<agent>, rate:<agent>:<value>, delta_pos:<value>, delta_or:<value>, "
            "guide_on:<guide>, guide_off:<guide>",
        ),
        ({2: "rate:attraction"}, "button 2: bad action 'rate:attraction'; expected rate:<agent>:<value>"),
        ({0: "pause:"}, "button 0: bad agent name '' in 'pause:'; expected a letter then letters, digits, '_' or '-'"),
        ({0: "pause:operator:1"}, "button 0: bad action 'pause:operator:1'; expected pause:<agent>"),
        ({3: "delta_pos:abc"}, "button 3: bad value 'abc' in 'delta_pos:abc'; expected a finite number > 0 [m]"),
        ({3: "delta_pos:-0.02"}, "button 3: bad value '-0.02' in 'delta_pos:-0.02'; expected a finite number > 0 [m]"),
        ({2: "rate:attraction:nan"}, "button 2: bad value 'nan' in 'rate:attraction:nan'; expected a finite number > 0"),
        ({1: 3}, "button 1: expected an action string like 'pause:operator', got 3"),
        ({-1: "pause:operator"}, "button -1: expected a button number >= 0"),
        ({"left": "pause:operator"}, "button 'left': expected a button number >= 0"),
        ({0: "pause:a", "0": "work:a"}, "button 0 is mapped twice"),
    ],
)
def test_bad_button_actions_name_the_button_and_the_action(mapping: dict[object, object], message: str) -> None:
    """Each bad entry names the button, the offending action and the expected form."""
    assert button_error(mapping) == message
