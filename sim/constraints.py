"""Unilateral constraints of the manikin, solved each step as a QP (paper, section 4.2, 2).

Given the velocity ``v_des`` the controller asks for (equation 6) and its
matrix ``H = B_a + Σ JᵀB_cJ`` [N·m·s/rad], the step's velocity is::

    v = argmin ½ (v − v_des)ᵀ H (v − v_des)
        s.t.  (lower − q)/dt ≤ v_i ≤ (upper − q)/dt        joint limits (1-DOF and translation joints)
              nᵀ J_c v ≥ −(d − margin)/dt                  each contact: point c, normal n, signed distance d

so that after the explicit Euler step ``q ⊕ v·dt`` every limited joint is within
its limits and every contact point is, to first order, no closer than ``margin``
to its obstacle. ``J_c`` (3, nv) is the point's linear Jacobian in world axes.

This is the QP form of the LCP the paper solves with GVM (after Ruspini and
Khatib). Its KKT conditions, with multipliers λ ≥ 0 (contact forces [N] and
joint-limit torques), are::

    H (v − v_des) = Cᵀλ,   w = C v − b ≥ 0,   λ ≥ 0,   λᵀw = 0

and substituting ``v = v_des + H⁻¹Cᵀλ`` gives the linear complementarity
problem ``w = (C H⁻¹ Cᵀ) λ + (C v_des − b)``, ``0 ≤ λ ⟂ w ≥ 0`` with the Delassus
matrix ``C H⁻¹ Cᵀ``. H is positive definite, so the QP is strictly convex and both
problems have the same unique velocity. The reaction ``H (v − v_des)`` is the
generalised force the constraints apply (``constraint_force``, for an energy ledger).

Deterministic: proxsuite's dense solver is single-threaded; the warm start is
the ``warm_start`` argument (a previous result) or none, never hidden state.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray
from proxsuite import proxqp

from ardoise.errors import ArdoiseError, InvalidParameter
from ardoise.sim.control import LWA, frame_id

FloatArray = NDArray[np.float64]
_UNBOUNDED = 1e300  # pinocchio's "no limit" is ±max double
_INF = 1e20  # proxsuite's infinity for one-sided rows


class InfeasibleConstraints(ArdoiseError):
    """No velocity satisfies the joint limits and the contacts together; the message lists the violated ones."""


def _vec3(x: ArrayLike, name: str) -> FloatArray:
    a = np.array(x, dtype=float)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise InvalidParameter(f"expected {name} to be a finite (3,) vector but got {a.tolist()}")
    a.setflags(write=False)
    return a


def _unit(x: ArrayLike, name: str) -> FloatArray:
    a = _vec3(x, name)
    n = float(np.linalg.norm(a))
    if n < 1e-12:
        raise InvalidParameter(f"{name} must not be zero")
    out = a / n
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class Contact:
    """Point ``offset`` [m, frame coordinates] of ``frame`` at signed distance ``distance`` [m].

    ``normal`` (world) points out of the obstacle; ``distance < 0`` is a penetration.
    """

    frame: str
    offset: FloatArray
    normal: FloatArray
    distance: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "offset", _vec3(self.offset, "contact offset"))
        object.__setattr__(self, "normal", _unit(self.normal, "contact normal"))


@dataclass(frozen=True)
class ContactPoint:
    """A candidate point of the manikin's skin: ``offset`` [m] in ``frame``'s coordinates."""

    frame: str
    offset: FloatArray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        object.__setattr__(self, "offset", _vec3(self.offset, "contact offset"))


@dataclass(frozen=True)
class HalfSpace:
    """The obstacle ``{p : normal·(p − point) < 0}``: a floor or an (unbounded) table top."""

    point: FloatArray
    normal: FloatArray

    def __post_init__(self) -> None:
        object.__setattr__(self, "point", _vec3(self.point, "half-space point"))
        object.__setattr__(self, "normal", _unit(self.normal, "half-space normal"))

    def signed_distance(self, p: FloatArray) -> tuple[float, FloatArray]:
        """``(d [m], outward normal)`` of world point ``p``; d < 0 inside."""
        return float(self.normal @ (p - self.point)), self.normal


@dataclass(frozen=True)
class Box:
    """A box: ``center`` [m], ``half_extents`` [m], ``rotation`` (3×3, box to world)."""

    center: FloatArray
    half_extents: FloatArray
    rotation: FloatArray = field(default_factory=lambda: np.eye(3))

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _vec3(self.center, "box center"))
        h = _vec3(self.half_extents, "box half extents")
        if np.any(h <= 0.0):
            raise InvalidParameter(f"box half extents must be > 0 m, got {h.tolist()}")
        object.__setattr__(self, "half_extents", h)
        R = np.array(self.rotation, dtype=float)
        if R.shape != (3, 3) or not np.allclose(R.T @ R, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0:
            raise InvalidParameter(f"box rotation must be a 3×3 rotation matrix, got {R.tolist()}")
        R.setflags(write=False)
        object.__setattr__(self, "rotation", R)

    def signed_distance(self, p: FloatArray) -> tuple[float, FloatArray]:
        """``(d [m], outward normal)``: to the closest point outside, to the closest face inside (d < 0)."""
        local = self.rotation.T @ (p - self.center)
        over = np.abs(local) - self.half_extents
        if np.any(over > 0.0):
            diff = local - np.clip(local, -self.half_extents, self.half_extents)
            d = float(np.linalg.norm(diff))
            return d, self.rotation @ (diff / d)
        k = int(np.argmax(over))
        n = np.zeros(3)
        n[k] = 1.0 if local[k] >= 0.0 else -1.0
        return float(over[k]), self.rotation @ n


Obstacle = HalfSpace | Box


@dataclass(frozen=True)
class ConstrainedVelocity:
    """The QP's answer for one step.

    ``status`` is ``"unconstrained"`` when ``v_des`` already satisfied every
    constraint (no solve), else proxsuite's status name (``"PROXQP_SOLVED"``…).
    ``contact_forces`` [N] are the multipliers λ ≥ 0 of the contacts, in order;
    ``active_limits`` names the joints held at a limit; ``duals`` warm-start the next solve.
    """

    velocity: FloatArray
    status: str
    iterations: int
    constraint_force: FloatArray  # H (v − v_des), generalised [N·m; N]
    contact_forces: FloatArray
    active_limits: tuple[str, ...]
    duals: FloatArray


class UnilateralSolver:
    """Joint limits and contacts for any :class:`pinocchio.Model`, as a dense proxsuite QP.

    Joints with one coordinate per velocity (revolute, prismatic) and translation
    joints are limited; ``limit_margin`` [rad or m] keeps them strictly inside so
    floating-point rounding of ``q + v·dt`` cannot cross a limit. ``margin_m`` is
    the contacts' target clearance.
    """

    def __init__(
        self,
        model: pin.Model,
        dt: float,
        *,
        margin_m: float = 0.0,
        limit_margin: float = 1e-9,
        eps_abs: float = 1e-9,
        max_iter: int = 1000,
        precondition: bool = True,
    ) -> None:
        if not dt > 0.0:
            raise InvalidParameter(f"dt must be > 0 s, got {dt}")
        if margin_m < 0.0 or limit_margin < 0.0:
            raise InvalidParameter(f"margins must be >= 0, got margin_m={margin_m}, limit_margin={limit_margin}")
        self._model, self._dt = model, float(dt)
        self._margin, self._eps, self._max_iter, self._precondition = margin_m, eps_abs, max_iter, precondition
        iq, iv, names = [], [], []
        for j in range(1, model.njoints):
            joint = model.joints[j]
            if joint.nq != joint.nv or (joint.nq != 1 and joint.shortname() != "JointModelTranslation"):
                continue
            for k in range(joint.nq):
                lo, hi = model.lowerPositionLimit[joint.idx_q + k], model.upperPositionLimit[joint.idx_q + k]
                if abs(lo) < _UNBOUNDED or abs(hi) < _UNBOUNDED:
                    iq.append(joint.idx_q + k)
                    iv.append(joint.idx_v + k)
                    names.append(model.names[j] if joint.nq == 1 else f"{model.names[j]}[{k}]")
        self._iq, self._iv, self._limit_names = np.array(iq, dtype=int), np.array(iv, dtype=int), tuple(names)
        lo = model.lowerPositionLimit[self._iq] + limit_margin
        hi = model.upperPositionLimit[self._iq] - limit_margin
        self._lower = np.where(np.abs(lo) < _UNBOUNDED, lo, -math.inf)
        self._upper = np.where(np.abs(hi) < _UNBOUNDED, hi, math.inf)
        narrow = [n for n, a, b in zip(names, self._lower, self._upper, strict=True) if a > b]
        if narrow:
            raise InvalidParameter(f"joint limits of {narrow} are narrower than 2·limit_margin = {2 * limit_margin} rad")
        self._rows = np.eye(model.nv)[self._iv]
        self._data = model.createData()

    @property
    def limited_joints(self) -> tuple[str, ...]:
        return self._limit_names

    def find_contacts(
        self, q: ArrayLike, points: Sequence[ContactPoint], obstacles: Sequence[Obstacle], activation_m: float = 0.05
    ) -> tuple[Contact, ...]:
        """Every (point, obstacle) pair closer than ``activation_m`` [m], as a :class:`Contact`."""
        pin.framesForwardKinematics(self._model, self._data, np.asarray(q, dtype=float))
        out = []
        for p in points:
            pose = self._data.oMf[frame_id(self._model, p.frame)]
            x = pose.translation + pose.rotation @ p.offset
            for obstacle in obstacles:
                d, n = obstacle.signed_distance(x)
                if d < activation_m:
                    out.append(Contact(p.frame, p.offset, n, d))
        return tuple(out)

    def solve(
        self,
        q: ArrayLike,
        v_des: ArrayLike,
        metric: ArrayLike,
        contacts: Sequence[Contact] = (),
        warm_start: ConstrainedVelocity | None = None,
    ) -> ConstrainedVelocity:
        """The step's velocity (see the module docstring); :class:`InfeasibleConstraints` when there is none."""
        model, nv, dt = self._model, self._model.nv, self._dt
        qq, vd, H = np.asarray(q, dtype=float), np.asarray(v_des, dtype=float), np.asarray(metric, dtype=float)
        if qq.shape != (model.nq,) or vd.shape != (nv,) or H.shape != (nv, nv):
            raise InvalidParameter(
                f"expected q ({model.nq},), v_des ({nv},), metric ({nv}, {nv}) but got {qq.shape}, {vd.shape}, {H.shape}"
            )
        C = np.empty((len(contacts) + len(self._iv), nv))
        lower = np.empty(C.shape[0])
        upper = np.full(C.shape[0], _INF)
        if contacts:
            pin.computeJointJacobians(model, self._data, qq)
            pin.updateFramePlacements(model, self._data)
        for i, c in enumerate(contacts):
            fid = frame_id(model, c.frame)
            pose = self._data.oMf[fid]
            J = pin.getFrameJacobian(model, self._data, fid, LWA)
            r = pose.rotation @ c.offset
            C[i] = c.normal @ (J[:3] - pin.skew(r) @ J[3:])  # v_c = v + ω × r
            lower[i] = -(c.distance - self._margin) / dt
        nc = len(contacts)
        C[nc:] = self._rows
        lower[nc:] = np.maximum((self._lower - qq[self._iq]) / dt, -_INF)
        upper[nc:] = np.minimum((self._upper - qq[self._iq]) / dt, _INF)
        slack = C @ vd
        if np.all(slack >= lower) and np.all(slack <= upper):
            zero = np.zeros(C.shape[0])
            return ConstrainedVelocity(vd.copy(), "unconstrained", 0, np.zeros(nv), zero[:nc], (), zero)
        qp = proxqp.dense.QP(nv, 0, C.shape[0])
        qp.settings.eps_abs = self._eps
        qp.settings.max_iter = self._max_iter
        qp.settings.verbose = False
        usable = warm_start is not None and warm_start.duals.shape == (C.shape[0],)
        if usable:
            qp.settings.initial_guess = proxqp.InitialGuess.WARM_START
        qp.init(H, -H @ vd, None, None, C, lower, upper, compute_preconditioner=self._precondition)
        if usable:
            qp.solve(warm_start.velocity, np.zeros(0), warm_start.duals)
        else:
            qp.solve()
        res = qp.results
        status = res.info.status.name
        v = res.x.copy()
        v[self._iv] = np.clip(v[self._iv], lower[nc:], upper[nc:])  # solver tolerance never crosses a limit
        self._raise_if_violated(v, C, lower, contacts, status)
        z = res.z.copy()
        at_limit = np.abs(z[nc:]) > 1e-9 * max(1.0, float(np.abs(z).max()))
        limits = tuple(n for n, a in zip(self._limit_names, at_limit, strict=True) if a)
        return ConstrainedVelocity(v, status, int(res.info.iter), H @ (v - vd), np.maximum(-z[:nc], 0.0), limits, z)

    def _raise_if_violated(
        self, v: FloatArray, C: FloatArray, lower: FloatArray, contacts: Sequence[Contact], status: str
    ) -> None:
        nc = len(contacts)
        gap = C[:nc] @ v - lower[:nc]
        tol = 1e-6 * max(1.0, float(np.abs(lower[:nc]).max(initial=0.0)))
        bad = [
            f"{c.frame} (distance {c.distance * 1e3:.2f} mm, normal {np.round(c.normal, 3).tolist()}, short by {-g:.3g} m/s)"
            for c, g in zip(contacts, gap, strict=True)
            if g < -tol
        ]
        if bad:
            raise InfeasibleConstraints(
                "no velocity satisfies the joint limits and contacts together "
                f"(proxsuite {status}); violated: {', '.join(bad)}"
            )
