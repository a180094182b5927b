"""UnilateralSolver: joint limits and contacts as a proxsuite QP (the QP form of the paper's LCP).

::

    targets ──▶ TaskController (eq. 6) ──v_des, H──▶ UnilateralSolver (QP) ──v──▶ q ⊕ v·dt
                                          contacts (frame, offset, normal, d) ──┘
"""

from __future__ import annotations

import time

import numpy as np
import pinocchio as pin
import pytest

from ardoise.sim.physics.constraints import (
    Box,
    Contact,
    ContactPoint,
    HalfSpace,
    InfeasibleConstraints,
    UnilateralSolver,
)
from ardoise.sim.physics.control import LWA, ControlPoint, Target, TaskController

HAND, LEFT, PELVIS = "rarm_effector_body", "larm_effector_body", "root_joint"
DT = 0.01  # [s]
# a table top 10 cm thick whose surface is at z = -1.2 m, in reach of both hands (at z = -1 m in the neutral posture)
TABLE = Box(center=[0.2, 0.0, -1.25], half_extents=[0.6, 0.8, 0.05])


def damping(model: pin.Model) -> np.ndarray:
    b = np.ones(model.nv)  # [N·m·s/rad]
    b[:6] = 100.0
    return b


def hand_point(frame: str = HAND) -> ControlPoint:
    return ControlPoint(frame, K=(100.0, 10.0), B_c=(10.0, 1.0))


def frame_position(model: pin.Model, q: np.ndarray, frame: str) -> np.ndarray:
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    return data.oMf[model.getFrameId(frame)].translation.copy()


def test_joint_limits_are_never_violated_while_pushed_against() -> None:
    """A target far behind the back drives the right arm into its (narrowed) limits: zero violations."""
    model = pin.buildSampleModelHumanoid()
    arm = [model.getJointId(n) for n in model.names if n.startswith("rarm_")]
    for j in arm:
        model.lowerPositionLimit[model.joints[j].idx_q] = -0.3
        model.upperPositionLimit[model.joints[j].idx_q] = 0.3
    tc = TaskController(model, damping(model), [hand_point(), ControlPoint(PELVIS, K=(1000.0, 100.0))])
    solver = UnilateralSolver(model, DT)
    q = pin.neutral(model)
    targets = {HAND: Target([-2.0, -1.5, 1.0]), PELVIS: Target(np.zeros(3), np.eye(3))}
    violations = limited_steps = 0
    lo, hi = model.lowerPositionLimit[7:], model.upperPositionLimit[7:]
    result = None
    for _ in range(300):
        s = tc.solve(q, targets)
        result = solver.solve(q, s.velocity, s.metric, (), result)
        limited_steps += bool(result.active_limits)
        q = pin.integrate(model, q, result.velocity * DT)
        violations += int(np.sum((q[7:] < lo) | (q[7:] > hi)))
    print(f"\njoint limits: {limited_steps}/300 steps with a limit active ({', '.join(result.active_limits)}), {violations} violations")
    assert limited_steps > 200 and violations == 0
    assert np.max(np.abs(q[[model.joints[j].idx_q for j in arm]])) > 0.3 - 1e-6  # it really sits on a limit


def test_hand_pushed_onto_the_table_never_penetrates() -> None:
    """The hand is driven 40 cm below the table top while sliding 50 cm along it: under 1 mm of penetration."""
    model = pin.buildSampleModelHumanoid()
    tc = TaskController(model, damping(model), [hand_point()])
    solver = UnilateralSolver(model, DT)
    q, result = pin.neutral(model), None
    penetration, heights, forces = 0.0, [], []
    for i in range(400):
        target = Target([0.5 * min(1.0, i / 200), -0.3, -1.6])
        s = tc.solve(q, {HAND: target})
        contacts = solver.find_contacts(q, [ContactPoint(HAND)], [TABLE], activation_m=0.05)
        result = solver.solve(q, s.velocity, s.metric, contacts, result)
        q = pin.integrate(model, q, result.velocity * DT)
        p = frame_position(model, q, HAND)
        penetration = max(penetration, -TABLE.signed_distance(p)[0])
        heights.append(p[2])
        forces.extend(result.contact_forces)
    print(f"\ntable: max penetration {penetration * 1e3:.3f} mm, lowest hand height {min(heights):.5f} m (table top -1.2 m), final contact force {forces[-1]:.2f} N, hand at x = {p[0]:.4f} m")
    assert penetration < 1e-3
    assert abs(heights[-1] + 1.2) < 1e-4 and abs(p[0] - 0.5) < 1e-3  # it rests on the table and slid to the target x
    assert forces[-1] == pytest.approx(40.0, rel=1e-3)  # K_z · 0.4 m: the table carries the spring


def test_kkt_conditions_are_the_complementarity_problem() -> None:
    """At the solution: λ ≥ 0, C v ≥ b, λᵀ(C v − b) = 0 and H (v − v_des) = Cᵀλ."""
    model = pin.buildSampleModelHumanoid()
    tc = TaskController(model, damping(model), [hand_point(), hand_point(LEFT)])
    solver = UnilateralSolver(model, DT)
    q = pin.neutral(model)
    floor = HalfSpace(point=[0.0, 0.0, -1.01], normal=[0.0, 0.0, 1.0])
    targets = {HAND: Target([0.1, -0.3, -1.5]), LEFT: Target([0.0, 0.3, -0.5])}  # right hand down, left hand up
    s = tc.solve(q, targets)
    contacts = solver.find_contacts(q, [ContactPoint(HAND), ContactPoint(LEFT)], [floor], activation_m=0.05)
    r = solver.solve(q, s.velocity, s.metric, contacts)
    data = model.createData()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    C = np.array([c.normal @ pin.getFrameJacobian(model, data, model.getFrameId(c.frame), LWA)[:3] for c in contacts])
    b = np.array([-c.distance / DT for c in contacts])
    gap = C @ r.velocity - b
    print(f"\nKKT: status {r.status} in {r.iterations} iterations, λ = {np.round(r.contact_forces, 4)} N, gaps {gap}")
    assert r.status == "PROXQP_SOLVED"
    assert np.all(r.contact_forces >= 0.0) and np.all(gap > -1e-7)
    assert r.contact_forces[0] > 1.0 and r.contact_forces[1] == 0.0  # right hand pressed, left hand lifting off
    assert abs(r.contact_forces @ gap) < 1e-6
    np.testing.assert_allclose(r.constraint_force, C.T @ r.contact_forces, atol=1e-5)


def test_feasible_request_is_returned_untouched() -> None:
    """When v_des breaks no constraint the QP is skipped and v = v_des exactly."""
    model = pin.buildSampleModelHumanoid()
    solver = UnilateralSolver(model, DT)
    v = np.random.default_rng(20).normal(scale=0.1, size=model.nv)
    r = solver.solve(pin.neutral(model), v, np.eye(model.nv), [Contact(HAND, np.zeros(3), [0.0, 0.0, 1.0], 0.5)])
    assert r.status == "unconstrained" and r.velocity.tobytes() == v.tobytes()


def test_contradicting_contacts_are_infeasible_with_a_clear_error() -> None:
    """A point 10 cm inside a slab from both sides cannot get out of both in one step: the error names it."""
    model = pin.buildSampleModelHumanoid()
    solver = UnilateralSolver(model, DT)
    contacts = [Contact(HAND, np.zeros(3), [0.0, 0.0, 1.0], -0.1), Contact(HAND, np.zeros(3), [0.0, 0.0, -1.0], -0.1)]
    with pytest.raises(InfeasibleConstraints, match=r"no velocity satisfies .* violated: rarm_effector_body \(distance -100\.00 mm"):
        solver.solve(pin.neutral(model), np.zeros(model.nv), np.eye(model.nv), contacts)


def test_warm_started_solve_is_deterministic() -> None:
    """Same inputs and the same warm start give bitwise the same velocity."""
    model = pin.buildSampleModelHumanoid()
    tc = TaskController(model, damping(model), [hand_point()])
    solver = UnilateralSolver(model, DT)
    q = pin.neutral(model)
    s = tc.solve(q, {HAND: Target([0.1, -0.3, -1.5])})
    contact = [Contact(HAND, np.zeros(3), [0.0, 0.0, 1.0], 0.002)]
    first = solver.solve(q, s.velocity, s.metric, contact)
    a = solver.solve(q, 1.01 * s.velocity, s.metric, contact, warm_start=first)
    b = solver.solve(q, 1.01 * s.velocity, s.metric, contact, warm_start=first)
    assert first.status == a.status == "PROXQP_SOLVED"
    assert a.velocity.tobytes() == b.velocity.tobytes()


def test_box_signed_distance() -> None:
    """Outside: distance to the closest point; inside: minus the distance to the closest face."""
    box = Box(center=[1.0, 0.0, 0.0], half_extents=[0.5, 0.5, 0.5])
    d, n = box.signed_distance(np.array([1.0, 0.0, 1.0]))
    assert d == pytest.approx(0.5) and n.tolist() == [0.0, 0.0, 1.0]
    d, n = box.signed_distance(np.array([2.5, 1.5, 0.0]))
    assert d == pytest.approx(np.sqrt(2.0)) and np.allclose(n, [np.sqrt(0.5), np.sqrt(0.5), 0.0])
    d, n = box.signed_distance(np.array([1.4, 0.1, 0.0]))
    assert d == pytest.approx(-0.1) and n.tolist() == [1.0, 0.0, 0.0]


def test_timing_of_one_full_step_with_two_contacts() -> None:
    """Prints the time of control + contacts + QP + integration, both hands pressing on the table (not asserted)."""
    model = pin.buildSampleModelHumanoid()
    points = [hand_point(), hand_point(LEFT), ControlPoint(PELVIS, K=(1000.0, 100.0))]
    tc = TaskController(model, damping(model), points)
    solver = UnilateralSolver(model, DT)
    skin = [ContactPoint(HAND), ContactPoint(LEFT)]
    targets = {HAND: Target([0.1, -0.3, -1.5]), LEFT: Target([0.1, 0.3, -1.5]), PELVIS: Target(np.zeros(3), np.eye(3))}
    q, result, times = pin.neutral(model), None, []
    for i in range(250):
        start = time.perf_counter()
        s = tc.solve(q, targets)
        contacts = solver.find_contacts(q, skin, [TABLE])
        result = solver.solve(q, s.velocity, s.metric, contacts, result)
        q = pin.integrate(model, q, result.velocity * DT)
        if i >= 50:
            times.append(time.perf_counter() - start)
    assert len(contacts) == 2 and np.all(result.contact_forces > 1.0)  # both contacts active: the QP is solved
    t = np.array(times) * 1e6
    print(f"\nfull step (nq={model.nq}, 3 control points, 2 active contacts, {result.iterations} QP iterations): median {np.median(t):.0f} µs, p90 {np.percentile(t, 90):.0f} µs (target ≤ 1000 µs)")
