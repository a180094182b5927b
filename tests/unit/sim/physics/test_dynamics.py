"""PassiveDynamics: equation (1) of the paper, first and second order, integrated on the Lie group."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pinocchio as pin
import pytest

from ardoise.errors import InvalidParameter
from ardoise.sim.physics.dynamics import (
    NotPositiveDefinite,
    PassiveDynamics,
    damping_matrix,
    integrate,
)

MODEL = pin.buildSampleModelHumanoid()  # nq = 35 (free flyer + 28 revolute), nv = 34


def damping(model: pin.Model = MODEL) -> np.ndarray:
    b = np.full(model.nv, 2.0)  # [N·m·s/rad]
    b[:6] = 50.0  # the free flyer [N·s/m, N·m·s/rad]
    return b


def config(rng: np.random.Generator, scale: float) -> np.ndarray:
    return pin.integrate(MODEL, pin.neutral(MODEL), rng.uniform(-scale, scale, MODEL.nv))


def test_model_is_a_humanoid_of_at_least_30_dof() -> None:
    """The sample humanoid has a free flyer and 34 velocity DOF."""
    assert (MODEL.nq, MODEL.nv) == (35, 34)


def test_indefinite_damping_names_its_smallest_eigenvalue() -> None:
    """A B_a with a negative eigenvalue is refused, and the message gives that eigenvalue."""
    B = np.diag(damping())
    B[7, 7] = -1.5
    with pytest.raises(NotPositiveDefinite, match=r"smallest eigenvalue is -1\.5"):
        PassiveDynamics(MODEL, B)


def test_singular_damping_is_refused() -> None:
    """A semi-definite B_a (a zero eigenvalue) is not definite enough for q̇ = B_a⁻¹Γ."""
    with pytest.raises(NotPositiveDefinite, match=r"positive definite, its smallest eigenvalue is 0"):
        PassiveDynamics(MODEL, np.r_[damping()[:-1], 0.0])


def test_asymmetric_damping_is_refused() -> None:
    """B_a must be symmetric; the message gives the asymmetry."""
    B = np.diag(damping())
    B[0, 1] = 0.3
    with pytest.raises(NotPositiveDefinite, match="must be symmetric"):
        damping_matrix(B, MODEL.nv)


def test_wrong_shape_says_what_was_expected() -> None:
    """A damping of the wrong size names the expected shapes."""
    with pytest.raises(InvalidParameter, match=r"shape \(34,\) or \(34, 34\), got shape \(3,\)"):
        PassiveDynamics(MODEL, [1.0, 2.0, 3.0])


def test_first_order_velocity_solves_damping_equation() -> None:
    """velocity(q, Γ) is the q̇ with B_a q̇ = Γ."""
    rng = np.random.default_rng(0)
    dyn = PassiveDynamics(MODEL, damping())
    tau = rng.normal(size=MODEL.nv)
    v = dyn.velocity(pin.neutral(MODEL), tau)
    np.testing.assert_allclose(dyn.B_a @ v, tau, atol=1e-12)


def test_second_order_inverts_inverse_dynamics() -> None:
    """aba and rnea agree: torque(q, v, acceleration(q, v, Γ)) = Γ, the damping included."""
    rng = np.random.default_rng(1)
    dyn = PassiveDynamics(MODEL, damping())
    q, v, tau = config(rng, 0.5), rng.normal(size=MODEL.nv), rng.normal(size=MODEL.nv)
    np.testing.assert_allclose(dyn.torque(q, v, dyn.acceleration(q, v, tau)), tau, atol=1e-9)


def test_second_order_damping_dissipates_kinetic_energy() -> None:
    """Without torque or gravity, the damped manikin slows down: kinetic energy decreases."""
    model = pin.buildSampleModelHumanoid()
    model.gravity = pin.Motion.Zero()
    dyn = PassiveDynamics(model, damping(model))
    rng = np.random.default_rng(2)
    q, v = config(rng, 0.3), rng.normal(size=model.nv)
    data = model.createData()
    energy = [pin.computeKineticEnergy(model, data, q, v)]
    for _ in range(50):
        q, v = dyn.step_second_order(q, v, np.zeros(model.nv), 1e-3)
        energy.append(pin.computeKineticEnergy(model, data, q, v))
    assert all(b < a for a, b in itertools.pairwise(energy))


@pytest.mark.parametrize("scheme", ["euler", "rkmk4"])
def test_integration_is_bitwise_deterministic(scheme: str) -> None:
    """Same inputs, same outputs, to the last bit, for both schemes."""
    rng = np.random.default_rng(3)
    dyn = PassiveDynamics(MODEL, damping())
    q0, qd = config(rng, 1.0), config(rng, 0.5)

    def run() -> bytes:
        q = q0
        for _ in range(20):
            q = dyn.step(q, lambda x: -5.0 * pin.difference(MODEL, qd, x), 0.01, scheme)
        return q.tobytes()

    assert run() == run()


@pytest.mark.parametrize("scheme", ["euler", "rkmk4"])
def test_integration_stays_on_the_group(scheme: str) -> None:
    """The free flyer's quaternion stays unit: the step is q ⊕ θ, never q + θ."""
    dyn = PassiveDynamics(MODEL, damping())
    q = pin.neutral(MODEL)
    for _ in range(100):
        q = dyn.step(q, np.r_[0.0, 0.0, 0.0, 20.0, -15.0, 30.0, np.zeros(MODEL.nv - 6)], 0.05, scheme)
    assert abs(np.linalg.norm(q[3:7]) - 1.0) < 1e-12


def test_rkmk4_beats_euler_on_a_spring_on_the_group() -> None:
    """A joint-space spring Γ = −k (q ⊖ q_d) has an exact solution; RKMK4 is order 4, Euler order 1."""
    rng = np.random.default_rng(4)
    b, k, T = 2.0, 3.0, 1.0  # [N·m·s/rad], [N·m/rad], [s]
    dyn = PassiveDynamics(MODEL, b)
    qd = config(rng, 0.5)
    q0 = pin.integrate(MODEL, qd, rng.uniform(-1.0, 1.0, MODEL.nv))  # the free flyer rotates by up to 1.7 rad
    # q(t) = q_d ⊕ exp(−k t / b) (q₀ ⊖ q_d): the error stays on one one-parameter subgroup
    exact = pin.integrate(MODEL, qd, math.exp(-k * T / b) * pin.difference(MODEL, qd, q0))

    def error(scheme: str, steps: int) -> float:
        q = q0
        for _ in range(steps):
            q = dyn.step(q, lambda x: -k * pin.difference(MODEL, qd, x), T / steps, scheme)
        return float(np.linalg.norm(pin.difference(MODEL, exact, q)))

    errors = {(s, n): error(s, n) for s in ("euler", "rkmk4") for n in (10, 20)}
    print(f"\nspring on the group, T = {T} s: " + ", ".join(f"{s} {n} steps {e:.3g}" for (s, n), e in errors.items()))
    assert errors["rkmk4", 10] < 1e-3 * errors["euler", 10]
    assert errors["rkmk4", 10] / errors["rkmk4", 20] > 12.0  # ≈ 2⁴
    assert 1.7 < errors["euler", 10] / errors["euler", 20] < 2.3  # ≈ 2¹


def test_unknown_scheme_lists_the_known_ones() -> None:
    """An unknown integration scheme is refused with the valid names."""
    with pytest.raises(InvalidParameter, match=r"unknown scheme 'rk45', expected one of \('euler', 'rkmk4'\)"):
        integrate(MODEL, pin.neutral(MODEL), lambda q: np.zeros(MODEL.nv), 0.01, "rk45")  # type: ignore[arg-type]


def test_wrong_torque_shape_is_refused() -> None:
    """A torque of the wrong length names the expected shape."""
    with pytest.raises(InvalidParameter, match=r"expected tau to have shape \(34,\) but got \(35,\)"):
        PassiveDynamics(MODEL, damping()).velocity(pin.neutral(MODEL), np.zeros(35))
