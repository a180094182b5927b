"""Passive dynamics of the physical manikin (paper, section 4.1, equation 1).

First order (the model the paper uses)::

    B_a q̇ = Γ                                    (1, right)

second order (optional)::

    A(q) q̈ + C(q, q̇) q̇ + G(q) + B_a q̇ = Γ          (1, left)

with ``q`` on the configuration Lie group of a :class:`pinocchio.Model` (a free
flyer is SE(3), revolute joints are R), ``q̇ = v ∈ R^nv`` its tangent vector in
pinocchio's convention (``q ⊕ v = pin.integrate(model, q, v) = q·exp(v)``),
``Γ ∈ R^nv`` the generalised forces [N·m for revolute, N for prismatic, a wrench
in the body frame for a free flyer] and ``B_a`` [N·m·s/rad …] the joint damping,
symmetric positive definite. Both forms are passive at the port ``<q̇, Γ>``:
``q̇ᵀΓ = q̇ᵀB_a q̇ + d/dt(½q̇ᵀAq̇ + U(q)) ≥ dE/dt``.

Integration (section 4.1, [20]) is on the Lie group, never on the raw
coordinates, so quaternions stay unit and no projection is needed:

* explicit Euler: ``q₁ = q₀ ⊕ h f(q₀)``;
* Runge–Kutta–Munthe-Kaas of order 4 (RKMK4). Write ``q(t) = q₀ ⊕ θ(t)``;
  then ``θ̇ = dexp⁻¹_θ f(q₀ ⊕ θ)`` is an ODE on the vector space R^nv, and
  ``dexp⁻¹_θ = pin.dDifference(model, q₀, q₀ ⊕ θ, ARG1)`` exactly (the
  Jacobian of ``log(q₀⁻¹ q)`` in the tangent at ``q``; no truncated BCH
  series). Classical RK4 on θ::

      k1 = F(0)            k2 = F(h/2 k1)       k3 = F(h/2 k2)       k4 = F(h k3)
      θ₁ = h/6 (k1 + 2 k2 + 2 k3 + k4),      q₁ = q₀ ⊕ θ₁,
      F(θ) = dexp⁻¹_θ f(q₀ ⊕ θ).

  Order 4 in ``h``; four evaluations of ``f``.

Everything here is a pure function of its arguments (numpy and pinocchio in a
fixed order, no threads, no randomness): the same inputs give bitwise the same
outputs.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Literal

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ardoise.errors import InvalidParameter

FloatArray = NDArray[np.float64]
VelocityField = Callable[[FloatArray], FloatArray]  # q (nq,) -> q̇ (nv,)
Scheme = Literal["euler", "rkmk4"]
SCHEMES: tuple[str, ...] = ("euler", "rkmk4")


class NotPositiveDefinite(InvalidParameter):
    """A damping (or stiffness) matrix is not symmetric positive (semi-)definite."""


def damping_matrix(B: ArrayLike, nv: int, *, name: str = "B_a", definite: bool = True) -> FloatArray:
    """``B`` as a read-only symmetric (nv, nv) matrix; a scalar or an (nv,) vector is a diagonal.

    Raises :class:`NotPositiveDefinite` naming the smallest eigenvalue when ``B`` is
    not symmetric positive definite (``definite=False``: semi-definite is enough).
    """
    a = np.asarray(B, dtype=float)
    if a.ndim == 0:
        a = np.eye(nv) * float(a)
    elif a.shape == (nv,):
        a = np.diag(a)
    if a.shape != (nv, nv):
        raise InvalidParameter(f"{name} must be a scalar, shape ({nv},) or ({nv}, {nv}), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InvalidParameter(f"{name} must be finite")
    scale = max(float(np.abs(a).max()), 1.0)
    asym = float(np.abs(a - a.T).max())
    if asym > 1e-12 * scale:
        raise NotPositiveDefinite(f"{name} must be symmetric, got max |{name} - {name}ᵀ| = {asym:.3g}")
    a = 0.5 * (a + a.T)
    smallest = float(np.linalg.eigvalsh(a)[0])
    failed = smallest <= 0.0 if definite else smallest < -1e-12 * scale
    if failed:
        kind = "definite" if definite else "semi-definite"
        raise NotPositiveDefinite(f"{name} must be symmetric positive {kind}, its smallest eigenvalue is {smallest:.6g}")
    a.setflags(write=False)
    return a


def _vector(x: ArrayLike, n: int, name: str) -> FloatArray:
    a = np.asarray(x, dtype=float)
    if a.shape != (n,):
        raise InvalidParameter(f"expected {name} to have shape ({n},) but got {a.shape}")
    return a


def euler_step(model: pin.Model, q: ArrayLike, field: VelocityField, dt: float) -> FloatArray:
    """Explicit Euler on the group: ``q ⊕ dt·f(q)`` [dt in s]."""
    q0 = _vector(q, model.nq, "q")
    return pin.integrate(model, q0, dt * _vector(field(q0), model.nv, "f(q)"))


def rkmk4_step(model: pin.Model, q: ArrayLike, field: VelocityField, dt: float) -> FloatArray:
    """One RKMK4 step of ``q̇ = f(q)`` on the configuration group (see the module docstring)."""
    q0 = _vector(q, model.nq, "q")
    arg1 = pin.ArgumentPosition.ARG1

    def F(theta: FloatArray) -> FloatArray:
        qt = pin.integrate(model, q0, theta)
        return pin.dDifference(model, q0, qt, arg1) @ _vector(field(qt), model.nv, "f(q)")

    k1 = _vector(field(q0), model.nv, "f(q)")  # dexp⁻¹ at θ = 0 is the identity
    k2 = F(0.5 * dt * k1)
    k3 = F(0.5 * dt * k2)
    k4 = F(dt * k3)
    return pin.integrate(model, q0, (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4))


def integrate(model: pin.Model, q: ArrayLike, field: VelocityField, dt: float, scheme: Scheme = "euler") -> FloatArray:
    """One step of ``q̇ = f(q)`` with the named scheme (``"euler"`` or ``"rkmk4"``)."""
    if not dt > 0.0:
        raise InvalidParameter(f"dt must be > 0 s, got {dt}")
    if scheme == "euler":
        return euler_step(model, q, field, dt)
    if scheme == "rkmk4":
        return rkmk4_step(model, q, field, dt)
    raise InvalidParameter(f"unknown scheme {scheme!r}, expected one of {SCHEMES}")


class PassiveDynamics:
    """Equation (1) for any :class:`pinocchio.Model`.

    ``B_a`` [N·m·s/rad on revolute joints] must be symmetric positive definite
    (a scalar or an (nv,) vector means a diagonal matrix).
    """

    def __init__(self, model: pin.Model, B_a: ArrayLike) -> None:
        self._model = model
        self._B_a = damping_matrix(B_a, model.nv)
        inv = np.linalg.inv(self._B_a)
        self._B_inv = 0.5 * (inv + inv.T)
        self._B_inv.setflags(write=False)
        self._data = model.createData()  # scratch for aba/rnea; results depend on inputs only

    @property
    def model(self) -> pin.Model:
        return self._model

    @property
    def B_a(self) -> FloatArray:
        """The damping matrix (read-only)."""
        return self._B_a

    def velocity(self, q: ArrayLike, tau: ArrayLike) -> FloatArray:
        """First order: ``q̇ = B_a⁻¹ Γ`` [rad/s] for ``Γ`` = ``tau`` (nv,). ``q`` is unused, kept for the port."""
        _vector(q, self._model.nq, "q")
        return self._B_inv @ _vector(tau, self._model.nv, "tau")

    def acceleration(self, q: ArrayLike, v: ArrayLike, tau: ArrayLike) -> FloatArray:
        """Second order: ``q̈ = A⁻¹(Γ − B_a q̇ − C q̇ − G)`` [rad/s²], by the articulated-body algorithm."""
        qq = _vector(q, self._model.nq, "q")
        vv = _vector(v, self._model.nv, "v")
        return pin.aba(self._model, self._data, qq, vv, _vector(tau, self._model.nv, "tau") - self._B_a @ vv).copy()

    def torque(self, q: ArrayLike, v: ArrayLike, a: ArrayLike) -> FloatArray:
        """Inverse dynamics: ``Γ = A q̈ + C q̇ + G + B_a q̇`` (recursive Newton–Euler)."""
        qq = _vector(q, self._model.nq, "q")
        vv = _vector(v, self._model.nv, "v")
        return pin.rnea(self._model, self._data, qq, vv, _vector(a, self._model.nv, "a")).copy() + self._B_a @ vv

    def step(self, q: ArrayLike, torque: ArrayLike | Callable[[FloatArray], FloatArray], dt: float, scheme: Scheme = "euler") -> FloatArray:
        """First order over ``dt`` [s]: ``Γ`` is an (nv,) array held constant, or a function ``Γ(q)``."""
        if callable(torque):
            tau_of_q = torque
            return integrate(self._model, q, lambda x: self.velocity(x, tau_of_q(x)), dt, scheme)
        tau = _vector(torque, self._model.nv, "tau")
        return integrate(self._model, q, lambda x: self._B_inv @ tau, dt, scheme)

    def step_second_order(self, q: ArrayLike, v: ArrayLike, tau: ArrayLike, dt: float) -> tuple[FloatArray, FloatArray]:
        """Second order, semi-implicit Euler: ``v₁ = v₀ + dt q̈(q₀, v₀)``, ``q₁ = q₀ ⊕ dt v₁``."""
        if not dt > 0.0:
            raise InvalidParameter(f"dt must be > 0 s, got {dt}")
        v1 = _vector(v, self._model.nv, "v") + dt * self.acceleration(q, v, tau)
        return pin.integrate(self._model, _vector(q, self._model.nq, "q"), dt * v1), v1
