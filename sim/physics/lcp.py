"""The contact LCP in its Delassus form, solved by proxsuite (paper, section 4.2, 2).

For rows ``C v ≥ b`` on the velocity ``v = argmin ½ (v − v_des)ᵀ H (v − v_des)``, the
multipliers λ solve the linear complementarity problem::

    w = D λ + r ≥ 0,   λ ≥ 0,   λᵀ w = 0,      D = C H⁻¹ Cᵀ,  r = C v_des − b

and ``v = v_des + H⁻¹ Cᵀ λ``. That LCP is the optimality condition of the bound-constrained
QP ``min ½ λᵀ D λ + rᵀ λ, λ ≥ 0``, which proxsuite's dense solver (a maintained QP solver)
takes with box constraints: a problem of the size of the contact set (a handful of rows),
not of the 42 velocities, which is what keeps the physics step within 1 ms. D is only
positive semi-definite (redundant contacts, a flat hand on a table): a tiny ``δ I`` (1e-10
of D's largest diagonal entry) makes the QP strictly convex so that λ is unique.

Bit-exact replay: proxsuite's answer can differ in its last bits from one process to the
next (Eigen's vectorised loops depend on how numpy's buffers happen to be aligned), so it
only decides which contacts push (λ > ``ACTIVE`` times the scale of the problem); λ on
those is then solved with numpy from the same linear system, which gives the same bytes
for the same inputs. (If that polished λ were not a solution, which a contact exactly at
the threshold could cause, proxsuite's λ is kept.)
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray
from proxsuite import proxqp

from ardoise.errors import ArdoiseError

FloatArray = NDArray[np.float64]
ACTIVE = 1e-7  # a contact pushes when proxsuite's λ is above this fraction of the largest λ


class LcpNotSolved(ArdoiseError):
    """proxsuite did not solve the contact QP within its iteration budget (a degenerate problem)."""


class LcpSolution(NamedTuple):
    """λ ≥ 0 (m,), w = Dλ + r (m,), and proxsuite's iterations."""

    lam: FloatArray
    w: FloatArray
    iterations: int


def solve_lcp(D: FloatArray, r: FloatArray, eps: float = 1e-10, max_iter: int = 1000) -> LcpSolution:
    """``0 ≤ λ ⟂ Dλ + r ≥ 0`` for a symmetric positive semi-definite ``D`` (see the module docstring)."""
    m = len(r)
    if m == 0:
        return LcpSolution(np.zeros(0), np.zeros(0), 0)
    if not np.any(r < 0.0):
        return LcpSolution(np.zeros(m), np.array(r, dtype=float), 0)  # nothing violated: λ = 0
    scale = max(1.0, float(np.abs(np.diag(D)).max()))
    Dr = D + (1e-10 * scale) * np.eye(m)
    result = proxqp.dense.solve(
        H=Dr,
        g=np.asarray(r, float),
        l_box=np.zeros(m),
        u_box=np.full(m, 1e20),
        eps_abs=eps * max(1.0, float(np.abs(r).max())),
        max_iter=max_iter,
        verbose=False,
    )
    if result.info.status != proxqp.QPSolverOutput.PROXQP_SOLVED:
        raise LcpNotSolved(f"contact LCP ({m} rows): proxsuite stopped with {result.info.status} after {result.info.iter} iterations")
    rough = np.maximum(result.x, 0.0)
    free = rough > ACTIVE * max(1.0, float(rough.max()))
    lam = np.zeros(m)
    F = np.flatnonzero(free)
    if len(F):
        lam[F] = np.linalg.solve(Dr[np.ix_(F, F)], -np.asarray(r, float)[F])
    w = Dr @ lam + r
    tol = 1e-9 * max(1.0, float(np.abs(r).max()))
    if np.any(lam < 0.0) or np.any(w[~free] < -tol):
        lam = rough  # the threshold split a contact: keep proxsuite's answer
    return LcpSolution(lam, D @ lam + r, int(result.info.iter))
