"""Task-space PD control of the manikin's control points (paper, section 4.2, equations 5–6).

Each control point is a frame of the model tied to its motion-capture target by a
6-D damped spring (equation 5)::

    f = K (x_d − x) + B_c (v_d − v)            [N; N·m]

expressed in the LOCAL_WORLD_ALIGNED frame (origin at the frame, axes of the
world): the first three rows are the force at the frame's origin, the last three
the torque. The pose error is ``e = (p_d − p, log3(R_d Rᵀ))`` [m; rad] (the world
rotation vector that takes R to R_d) and ``v = J q̇`` with
``J = getFrameJacobian(…, LOCAL_WORLD_ALIGNED)`` (6, nv). Joined to the first-order
manikin ``B_a q̇ = Σ Jᵀf + Γ`` and solved for q̇ with the damper implicit::

    (B_a + Σ JᵀB_cJ) q̇ = Σ Jᵀ(K e + B_c v_d) + Γ           (6)

Guides (``guides.py``) are ports of the same kind: every port hands a
:class:`PortTerm` (Jacobian, spring wrench, damping, reference velocity, stored
energy) and the controller only adds them up. No projection anywhere, so the
closed loop stays passive (section 4.2: projections break passivity). Where the
manikin cannot follow, the error simply stays large: :class:`FeasibilityCheck`
turns that into data, "the manikin cannot do what the actor does".
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ardoise.errors import ArdoiseError, FrameNotFound, InvalidParameter
from ardoise.sim.physics.dynamics import damping_matrix

FloatArray = NDArray[np.float64]
LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class SingularControl(ArdoiseError):
    """``B_a + Σ JᵀB_cJ`` is singular (or too ill-conditioned) to solve equation (6)."""


def frame_id(model: pin.Model, name: str) -> int:
    """The index of frame ``name`` in ``model``, or :class:`FrameNotFound` listing the valid names."""
    fid = model.getFrameId(name)
    if fid >= model.nframes:
        raise FrameNotFound(f"frame {name!r} not in model {model.name!r}; valid frames: {[f.name for f in model.frames]}")
    return fid


def _frozen(a: ArrayLike, shape: tuple[int, ...], name: str) -> FloatArray:
    x = np.array(a, dtype=float)
    if x.shape != shape:
        raise InvalidParameter(f"expected {name} to have shape {shape} but got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise InvalidParameter(f"{name} must be finite, got {x.tolist()}")
    x.setflags(write=False)
    return x


def gain_matrix(gain: ArrayLike, name: str) -> FloatArray:
    """A 6×6 symmetric PSD gain from a scalar, a pair (translation, rotation), a (6,) diagonal or a 6×6 matrix."""
    g = np.asarray(gain, dtype=float)
    if g.shape == (2,):
        g = np.repeat(g, 3)
    return damping_matrix(g, 6, name=name, definite=False)


@dataclass(frozen=True)
class PortTerm:
    """What one port adds to equation (6); all 6-D quantities in LOCAL_WORLD_ALIGNED.

    The port's wrench on the manikin is ``f = spring_wrench + damping (reference_velocity − J q̇)``.
    ``stored_energy_j`` [J] is the energy in its spring (``½ eᵀKe`` for a PD point).
    """

    name: str
    jacobian: FloatArray  # (6, nv)
    spring_wrench: FloatArray  # (6,) [N; N·m]
    damping: FloatArray  # (6, 6) [N·s/m; N·m·s/rad]
    reference_velocity: FloatArray  # (6,) [m/s; rad/s]
    stored_energy_j: float

    @property
    def rhs(self) -> FloatArray:
        """``spring_wrench + damping @ reference_velocity``: the wrench at q̇ = 0."""
        return self.spring_wrench + self.damping @ self.reference_velocity

    def wrench(self, qdot: ArrayLike) -> FloatArray:
        """The wrench this port applies when the manikin moves at ``qdot``."""
        return self.rhs - self.damping @ (self.jacobian @ np.asarray(qdot, dtype=float))


class Port(Protocol):
    """Anything that hands a :class:`PortTerm` once kinematics (joint Jacobians, frame placements) are computed."""

    def term(self, model: pin.Model, data: pin.Data) -> PortTerm | None: ...


@dataclass(frozen=True)
class ControlPoint:
    """A frame driven to its target by a damped spring.

    ``K`` [N/m; N·m/rad] and ``B_c`` [N·s/m; N·m·s/rad]: a scalar, a pair
    ``(translation, rotation)``, a (6,) diagonal or a symmetric PSD 6×6 matrix.
    ``K e`` is exactly ``−∇(½eᵀKe)`` (a true spring, so passive) when the rotation
    block is isotropic (k_r·I) and K has no translation–rotation coupling: the
    rotation error θ = log3(R_d Rᵀ) is an eigenvector of the log map's Jacobians.
    """

    frame: str
    K: FloatArray = field(default_factory=lambda: np.diag([100.0] * 3 + [10.0] * 3))
    B_c: FloatArray = field(default_factory=lambda: np.diag([10.0] * 3 + [1.0] * 3))

    def __post_init__(self) -> None:
        object.__setattr__(self, "K", gain_matrix(self.K, f"K of {self.frame}"))
        object.__setattr__(self, "B_c", gain_matrix(self.B_c, f"B_c of {self.frame}"))


@dataclass(frozen=True)
class Target:
    """A control point's target: position [m], rotation (3×3, world; None: no orientation error), twist v_d [m/s; rad/s]."""

    position: FloatArray
    rotation: FloatArray | None = None
    velocity: FloatArray = field(default_factory=lambda: np.zeros(6))

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _frozen(self.position, (3,), "target position"))
        if self.rotation is not None:
            object.__setattr__(self, "rotation", _frozen(self.rotation, (3, 3), "target rotation"))
        object.__setattr__(self, "velocity", _frozen(self.velocity, (6,), "target velocity"))

    @classmethod
    def trusted(cls, position: FloatArray, rotation: FloatArray | None, velocity: FloatArray) -> Target:
        """A target from arrays the caller guarantees finite and of the right shapes (no checks, no copies)."""
        t = object.__new__(cls)
        object.__setattr__(t, "position", position)
        object.__setattr__(t, "rotation", rotation)
        object.__setattr__(t, "velocity", velocity)
        return t

    @classmethod
    def from_se3(cls, pose: pin.SE3, velocity: ArrayLike | None = None) -> Target:
        return cls(pose.translation, pose.rotation, np.zeros(6) if velocity is None else velocity)


@dataclass(frozen=True)
class PointError:
    """The pose error ``e = (p_d − p, log3(R_d Rᵀ))`` of one control point and its two norms."""

    frame: str
    error: FloatArray  # (6,) [m; rad]
    position_error_m: float
    orientation_error_rad: float


@dataclass(frozen=True)
class ControlSolution:
    """Equation (6) solved at one configuration.

    ``metric`` is ``B_a + Σ JᵀBJ`` (the matrix of (6)), ``desired = metric⁻¹ Σ Jᵀ rhs`` is
    ``velocity``; ``terms`` are the ports' contributions, for an :class:`EnergyLedger`.
    """

    velocity: FloatArray
    errors: tuple[PointError, ...]
    metric: FloatArray
    terms: tuple[PortTerm, ...]


class TaskController:
    """Equation (6) for a set of control points (and guides) on any :class:`pinocchio.Model`.

    ``B_a`` may be semi-definite here (the paper's condition: then the control
    points' Jacobians and B_c must make the sum definite); each solve checks the
    matrix and raises :class:`SingularControl` with its condition number when it
    exceeds ``max_condition``.
    """

    def __init__(self, model: pin.Model, B_a: ArrayLike, points: Sequence[ControlPoint], *, max_condition: float = 1e10) -> None:
        self._model = model
        self._B_a = damping_matrix(B_a, model.nv, definite=False)
        self._lambda_min = float(np.linalg.eigvalsh(self._B_a)[0])
        names = [p.frame for p in points]
        if len(set(names)) != len(names):
            raise InvalidParameter(f"control points must have distinct frames, got {names}")
        self._points = tuple(points)
        self._ids = tuple(frame_id(model, p.frame) for p in points)
        self._max_condition = float(max_condition)
        self._data = model.createData()  # scratch, overwritten by every solve

    @property
    def points(self) -> tuple[ControlPoint, ...]:
        return self._points

    @property
    def B_a(self) -> FloatArray:
        return self._B_a

    @property
    def data(self) -> pin.Data:
        """The scratch data of the last :meth:`solve`: joint Jacobians and frame placements at its ``q``
        (read it before the next solve)."""
        return self._data

    def solve(
        self,
        q: ArrayLike,
        targets: Mapping[str, Target],
        guides: Sequence[Port] = (),
        tau: ArrayLike | None = None,
    ) -> ControlSolution:
        """Solve (6) at ``q`` for one :class:`Target` per control point (keyed by frame), plus guides and Γ."""
        model, data = self._model, self._data
        qq = np.asarray(q, dtype=float)
        if qq.shape != (model.nq,):
            raise InvalidParameter(f"expected q to have shape ({model.nq},) but got {qq.shape}")
        missing = [p.frame for p in self._points if p.frame not in targets]
        if missing:
            raise InvalidParameter(f"no target for control points {missing}; targets given: {sorted(targets)}")
        pin.computeJointJacobians(model, data, qq)
        pin.updateFramePlacements(model, data)
        terms: list[PortTerm] = []
        errors: list[PointError] = []
        for point, fid in zip(self._points, self._ids, strict=True):
            target = targets[point.frame]
            pose = data.oMf[fid]
            e = np.empty(6)
            e[:3] = target.position - pose.translation
            e[3:] = 0.0 if target.rotation is None else pin.log3(target.rotation @ pose.rotation.T)
            e.setflags(write=False)
            errors.append(PointError(point.frame, e, math.sqrt(float(e[:3] @ e[:3])), math.sqrt(float(e[3:] @ e[3:]))))
            J = pin.getFrameJacobian(model, data, fid, LWA)
            Ke = point.K @ e
            terms.append(PortTerm(point.frame, J, Ke, point.B_c, target.velocity, 0.5 * float(e @ Ke)))
        for guide in guides:
            t = guide.term(model, data)
            if t is not None:
                terms.append(t)
        H = self._B_a.copy()
        rhs = np.zeros(model.nv) if tau is None else np.array(tau, dtype=float)
        if rhs.shape != (model.nv,):
            raise InvalidParameter(f"expected tau to have shape ({model.nv},) but got {rhs.shape}")
        if terms:  # Σ JᵀBJ and Σ Jᵀ rhs as one product of the stacked Jacobians and a block-diagonal B
            k = len(terms)
            Js = np.empty((6 * k, model.nv))
            Bs = np.zeros((6 * k, 6 * k))
            r = np.empty(6 * k)
            for i, t in enumerate(terms):
                Js[6 * i : 6 * i + 6] = t.jacobian
                Bs[6 * i : 6 * i + 6, 6 * i : 6 * i + 6] = t.damping
                r[6 * i : 6 * i + 6] = t.rhs
            H += Js.T @ (Bs @ Js)
            rhs += Js.T @ r
        self._check_condition(H)
        v = np.linalg.solve(H, rhs)
        return ControlSolution(v, tuple(errors), H, tuple(terms))

    def velocity(self, q: ArrayLike, targets: Mapping[str, Target], guides: Sequence[Port] = (), tau: ArrayLike | None = None) -> tuple[FloatArray, tuple[PointError, ...]]:
        """Equation (6): ``(q̇ [nv], errors per control point)``."""
        s = self.solve(q, targets, guides, tau)
        return s.velocity, s.errors

    def _check_condition(self, H: FloatArray) -> None:
        # cheap bound first: cond₂(H) ≤ ‖H‖_∞ / λ_min(H) and λ_min(H) ≥ λ_min(B_a) (JᵀBJ ⪰ 0)
        if self._lambda_min > 0.0 and np.abs(H).sum(axis=1).max() / self._lambda_min <= self._max_condition:
            return
        cond = float(np.linalg.cond(H))
        if not math.isfinite(cond) or cond > self._max_condition:
            raise SingularControl(
                f"B_a + Σ JᵀB_cJ is singular: condition number {cond:.3g} > {self._max_condition:.3g}; make B_a definite, or give the control points full-rank Jacobians and definite B_c"
            )


@dataclass(frozen=True)
class Feasibility:
    """One control point's feasibility: "the manikin cannot do what the actor does" when ``infeasible``."""

    frame: str
    position_error_m: float
    orientation_error_rad: float
    exceeded_for_s: float  # how long the error has been above tolerance, without a break [s]
    infeasible: bool  # exceeded for longer than the horizon

    def describe(self) -> str:
        state = "cannot follow its target" if self.infeasible else "follows its target"
        return f"{self.frame} {state}: {self.position_error_m * 1e3:.1f} mm, {math.degrees(self.orientation_error_rad):.1f}° off for {self.exceeded_for_s:.3f} s"


@dataclass(frozen=True)
class FeasibilityCheck:
    """Flags a control point whose error stays above tolerance for longer than ``horizon_s``.

    Pure: the previous results carry the memory, so
    ``status = check.update(status, errors, dt)`` each step (``status=()`` at the start).
    ``tolerance_rad`` is infinite by default: position only.
    """

    tolerance_m: float = 0.01  # [m]
    tolerance_rad: float = math.inf  # [rad]
    horizon_s: float = 0.5  # [s]

    def __post_init__(self) -> None:
        for name in ("tolerance_m", "tolerance_rad", "horizon_s"):
            if not getattr(self, name) > 0.0:
                raise InvalidParameter(f"{name} must be > 0, got {getattr(self, name)}")

    def update(self, previous: Sequence[Feasibility], errors: Sequence[PointError], dt: float) -> tuple[Feasibility, ...]:
        before = {f.frame: f for f in previous}
        out = []
        for e in errors:
            over = e.position_error_m > self.tolerance_m or e.orientation_error_rad > self.tolerance_rad
            prior = before.get(e.frame)
            t = ((prior.exceeded_for_s if prior else 0.0) + dt) if over else 0.0
            late = t > self.horizon_s * (1.0 + 1e-9)  # a sum of dt's rounding never flags early
            out.append(Feasibility(e.frame, e.position_error_m, e.orientation_error_rad, t, late))
        return tuple(out)

    def infeasible(self, status: Sequence[Feasibility]) -> tuple[Feasibility, ...]:
        """The points currently flagged."""
        return tuple(f for f in status if f.infeasible)
