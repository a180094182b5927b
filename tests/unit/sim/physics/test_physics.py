"""The physics mode's world: the 42-DOF manikin driven by mocap targets, with contacts, limits, guides.

::

    hand-built mocap frames ──▶ PhysicsWorld.advance (per tick: 10 steps of control + LCP + integration)
                                    └──▶ world/physics (errors, contacts, guides, energy), world/feasibility

Every figure the issue asks for is printed: tracking error, feasibility warning, penetration
against the table, joint-limit violations, drill axis RMS guide off and on, passivity.
"""

from __future__ import annotations

import math

import msgspec
import numpy as np
import pytest

from ardoise.bus import codec
from ardoise.sim.model.humanoid import build_humanoid

from ...physics_builders import FEET, box, drive, play_scenario, rms_deg, world

HAND = {"frame": "right_hand", "point": "right_hand", "K": [400, 40], "B_c": [20, 2], "orientation": "hold"}
START = (0.0, 0.0, 0.0)  # the actor's hand, where the first frame sees it (relative retargeting)


def reach(dx: float, dy: float, dz: float, ramp: int = 50):
    """The actor's right hand moves by (dx, dy, dz) [m] over ``ramp`` ticks, then holds."""

    def points(t: int) -> dict:
        s = min(1.0, t / ramp)
        return {"right_hand": (s * dx, s * dy, s * dz), "pelvis": START}

    return points


def test_model_is_a_humanoid_of_at_least_30_dof_with_a_rigid_skin() -> None:
    """The physical manikin: a free flyer and 36 revolute joints (nv = 42), 16 capsules of skin."""
    h = build_humanoid("humanoid")
    assert (h.model.nq, h.model.nv) == (43, 42) and len(h.skin) == 16
    sample = build_humanoid("sample_humanoid")
    assert sample.model.nv == 34 and len(sample.skin) == 14


def test_a_feasible_target_is_tracked_to_under_a_millimetre() -> None:
    """The hand's target moves 10 cm forward and 10 cm down: after 1.5 s the hand is on it, and no warning was raised."""
    w = world([HAND, *FEET])
    run = drive(w, 150, reach(0.10, 0.0, -0.10))
    state, feasibility = run[-1]
    hand = next(p for p in state.points if p.name == "right_hand")
    print(f"\ntracking: hand error {hand.position_error_m * 1e3:.3f} mm, {math.degrees(hand.orientation_error_rad):.4f}° after 1.5 s")
    assert hand.position_error_m < 1e-3 and hand.orientation_error_rad < 1e-3
    assert all(not f.warnings for _s, f in run)


def test_an_unreachable_target_raises_a_feasibility_warning_with_the_point_the_error_and_the_tick() -> None:
    """A hand target 1.5 m ahead: once the error has stayed above 5 cm for 0.5 s, world/feasibility names the point, the error and the tick it began."""
    w = world([HAND, *FEET], feasibility={"tolerance_m": 0.05, "horizon_s": 0.5})
    run = drive(w, 120, reach(1.5, 0.0, 0.0, ramp=1))
    first = next(i for i, (_s, f) in enumerate(run) if f.warnings)
    warning = run[-1][1].warnings[0]
    print(
        f"\nfeasibility: first warning at tick {first + 1}: {warning.point} ({warning.frame}) {warning.position_error_m:.3f} m off for {warning.exceeded_for_s:.2f} s since tick {warning.since_tick}"
    )
    assert warning.point == "right_hand" and warning.position_error_m > 0.5
    assert 50 <= first + 1 <= 56  # 0.5 s of 10 ms ticks after the error appeared
    assert not {"left_foot", "right_foot"} & {w.point for w in run[-1][1].warnings}  # the feet still follow (the hand drags the pelvis)
    codec.encode(run[-1][1])  # a valid bus message


def test_joint_limits_are_never_violated_while_the_target_pulls_past_them() -> None:
    """A target far behind the back and above: the shoulder and elbow sit on their limits, and no coordinate ever leaves them."""
    w = world([HAND, *FEET])
    run = drive(w, 150, reach(-1.2, -0.6, 0.8, ramp=20))
    limited = sum(bool(s.active_limits) for s, _f in run)
    violations = sum(s.limit_violations for s, _f in run)
    print(f"\njoint limits: a limit active in {limited}/150 ticks ({', '.join(run[-1][0].active_limits)}), {violations} violations, {w.limit_violations} over every step")
    assert limited > 50 and violations == 0 and w.limit_violations == 0


def test_the_hand_pushed_through_a_table_never_penetrates_it() -> None:
    """The hand's target goes 20 cm below a table top and slides along it: the skin stays out (≤ 1 mm), the hand rests on it."""
    table = box("table", (0.7, 1.0, 0.05), (0.65, -0.1, 0.875))  # top at 0.90 m
    w = world([HAND, *FEET], table, contacts={"obstacles": ["table", "floor"]})
    run = drive(w, 200, reach(0.15, -0.05, -0.40, ramp=80))
    pen = max(s.max_penetration_m for s, _f in run)
    lowest = min(s.obstacle_distance_m["table"] for s, _f in run)
    z = run[-1][0].points[0].pose.position[2]
    force = run[-1][0].contact_force_n
    print(f"\ntable: max penetration {pen * 1e3:.5f} mm, skin's lowest distance to the top {lowest * 1e3:+.5f} mm, hand (wrist) at {z:.4f} m over a 0.900 m top, contact force {force:.1f} N")
    assert pen <= 1e-3 and w.max_penetration_m <= 1e-3
    assert z < 0.96  # it rests on the table (the hand capsule's radius is 4.5 cm)


def test_the_hands_pressed_through_each_other_never_enter_each_other() -> None:
    """Both hands' targets cross 8 cm past the midline: the self-collision pairs hold them apart (no self-penetration)."""
    left = {**HAND, "frame": "left_hand", "point": "left_hand"}

    def points(t: int) -> dict:
        s = min(1.0, t / 60)
        return {"right_hand": (0.0, 0.29 * s, 0.0), "left_hand": (0.0, -0.29 * s, 0.0), "pelvis": START}

    w = world([HAND, left, *FEET])
    run = drive(w, 120, points)
    d = min(s.self_distance_m for s, _f in run)
    contacts = max(s.self_contacts for s, _f in run)
    gap = run[-1][0].points[0].pose.position[1] - run[-1][0].points[1].pose.position[1]
    print(
        f"\nself-collision: smallest distance between pairs {d * 1e3:+.5f} mm, up to {contacts} self-contacts, "
        f"hands {abs(gap) * 1e3:.1f} mm apart (centre to centre), warnings {[x.point for x in run[-1][1].warnings]}"
    )
    assert d >= -1e-3 and w.max_penetration_m <= 1e-3 and contacts >= 1
    assert {x.point for x in run[-1][1].warnings} == {"right_hand", "left_hand"}


@pytest.fixture(scope="module")
def drills() -> dict[str, list]:
    """The noisy drilling gesture (gesture.bvh, ±5° wobble) through the BVH player, guide on and off, 4 s."""
    return {"on": play_scenario("drilling", 400), "off": play_scenario("drilling_free", 400)}


def _axis(run: list) -> np.ndarray:
    return np.array([next(g.axis_error_rad for g in s.guides if g.name == "drill_axis") for s, _f in run])


def test_the_guided_drill_stays_on_the_hole_axis_far_better_than_the_free_one(drills: dict[str, list]) -> None:
    """Angle between the drill's axis and the hole's (after 0.5 s): at most 0.5° RMS guided, a fraction of the unguided one."""
    on, off = rms_deg(_axis(drills["on"])[50:]), rms_deg(_axis(drills["off"])[50:])
    lamp = rms_deg(np.array([next(g.axis_error_rad for g in s.guides if g.name == "lamp_spot") for s, _f in drills["on"]])[50:])
    push = drills["on"][-1][0].tools["drill"].position[0] - drills["on"][0][0].tools["drill"].position[0]
    print(
        f"\ndrill axis RMS: guide off {off:.3f}°, guide on {on:.3f}° (target ≤ 0.5° with ±5° hand noise); "
        f"lamp off the spot {lamp:.3f}° RMS; the drill still advanced {push * 1e3:.1f} mm along the axis"
    )
    assert on <= 0.5 and on < 0.2 * off
    assert push > 0.08  # the guide leaves the push along the axis to the operator


def test_the_passivity_check_holds_over_the_guided_run(drills: dict[str, list]) -> None:
    """stored − stored₀ ≤ supplied at every step (the ledger's worst excess ≤ 0), with the guides, the wobble and the wall."""
    energy = drills["on"][-1][0].energy
    print(f"\npassivity: supplied {energy.supplied_j:.4f} J, stored {energy.stored_j:.4f} J, dissipated {energy.dissipated_j:.4f} J, worst stored − supplied {energy.worst_excess_j:+.3e} J")
    assert all(s.energy.passive for s, _f in drills["on"]) and energy.worst_excess_j <= 1e-9
    assert energy.dissipated_j > 0.0


def test_switching_a_guide_on_counts_its_spring_energy_as_supplied() -> None:
    """The drill guide switched on mid-run with the drill off its axis: the energy it puts in its spring is supplied, so the check still holds."""
    run = play_scenario("drilling_free", 200, guides=lambda t: {"drill_axis": t >= 100, "lamp_spot": t >= 100})
    axis = _axis(run)
    before, after = rms_deg(axis[50:100]), rms_deg(axis[150:])
    print(f"\nguide switched on at tick 100: axis RMS {before:.3f}° before, {after:.3f}° after; passive {run[-1][0].energy.passive}")
    assert [s.guides[0].enabled for s, _f in run][99:101] == [False, True]
    assert after < 0.3 * before and all(s.energy.passive for s, _f in run)


@pytest.mark.parametrize("option", [{"order": 2}, {"scheme": "rkmk4"}], ids=["second-order", "rkmk4"])
def test_the_other_models_track_and_stay_passive(option: dict) -> None:
    """The full second-order model (A q̈ + C q̇ + B_a q̇ = Γ) and RKMK4 integration also track the hand and pass the passivity check."""
    w = world([HAND, *FEET], **option)
    run = drive(w, 150, reach(0.10, 0.0, -0.10))
    hand = run[-1][0].points[0]
    print(f"\n{option}: hand error {hand.position_error_m * 1e3:.3f} mm after 1.5 s, passive {run[-1][0].energy.passive}")
    assert hand.position_error_m < 5e-3
    assert all(s.energy.passive for s, _f in run)


def test_with_gravity_and_no_balance_control_the_manikin_sinks_onto_the_floor_not_through_it() -> None:
    """Second order with G(q): the springs cannot hold 75 kg up (there is no balance controller), the body sinks, the floor holds it."""
    w = world([HAND, *FEET], order=2, gravity=True)
    run = drive(w, 100, reach(0.0, 0.0, 0.0))
    sag = run[0][0].points[1].pose.position[2] - run[-1][0].points[1].pose.position[2]
    print(f"\ngravity: the pelvis sank {sag:.3f} m in 1 s, max penetration {w.max_penetration_m * 1e3:.5f} mm, {w.limit_violations} limit violations")
    assert sag > 0.05 and w.max_penetration_m <= 1e-3 and w.limit_violations == 0


def test_same_inputs_give_bitwise_the_same_physics_state() -> None:
    """Two worlds fed the same frames publish the same bytes (what replay relies on)."""
    runs = [drive(world([HAND, *FEET]), 30, reach(0.1, 0.05, -0.1, ramp=10)) for _ in range(2)]
    a = [codec.encode(s) + codec.encode(f) for s, f in runs[0]]
    b = [codec.encode(s) + codec.encode(f) for s, f in runs[1]]
    assert a == b


def test_physics_state_round_trips_through_the_codec() -> None:
    """world/physics and world/feasibility are valid bus messages (no NaN or infinity in them)."""
    from ardoise.bus import keys

    state, feasibility = drive(world([HAND, *FEET]), 3, reach(0.0, 0.0, 0.0))[-1]
    assert codec.decode(keys.PHYSICS, codec.encode(state)) == state
    assert codec.decode(keys.FEASIBILITY, codec.encode(feasibility)) == feasibility
    assert msgspec.json.decode(codec.encode(state))["schema"] == "PhysicsState/1"
