"""Rotations: unit quaternions ``(x, y, z, w)``, rotation matrices, rotation vectors.

Pure numpy functions, no state. Conventions (as ``bus/messages.py``):

- a quaternion is ``q = (x, y, z, w) = (sin(θ/2) u, cos(θ/2))`` for a rotation
  of angle θ [rad] about the unit axis u; ``q`` and ``-q`` are the same rotation;
- a rotation matrix ``R`` maps body-frame vectors to world-frame vectors;
- a rotation vector ``v = θ u`` [rad] (the exp map of so(3));
- roll, pitch, yaw are fixed-axis angles: ``R = Rz(yaw) Ry(pitch) Rx(roll)`` (URDF).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ardoise.errors import InvalidParameter

FloatArray = NDArray[np.float64]

_SMALL_ANGLE = 1e-8  # [rad] below this the series expansions are exact to float precision


def _quat(q: ArrayLike, name: str = "quaternion") -> FloatArray:
    a = np.asarray(q, dtype=float)
    if a.shape != (4,):
        raise InvalidParameter(f"{name} must have shape (4,) as (x, y, z, w), got shape {a.shape}")
    return a


def normalise(q: ArrayLike) -> FloatArray:
    """``q / |q|``; raises :class:`InvalidParameter` when |q| is zero or not finite."""
    a = _quat(q)
    n = float(np.linalg.norm(a))
    if not math.isfinite(n) or n == 0.0:
        raise InvalidParameter(f"cannot normalise quaternion {a.tolist()}: norm is {n}")
    return a / n


def quat_conjugate(q: ArrayLike) -> FloatArray:
    """``q* = (-x, -y, -z, w)``: the inverse rotation of a unit quaternion."""
    a = _quat(q)
    return np.array([-a[0], -a[1], -a[2], a[3]])


def quat_multiply(a: ArrayLike, b: ArrayLike) -> FloatArray:
    """Hamilton product ``a ⊗ b``: the rotation ``b`` followed by ``a``.

    With ``a = (u, s)`` and ``b = (v, t)`` (vector part, scalar part)::

        a ⊗ b = (s v + t u + u × v,  s t - u · v)

    so that ``quat_to_matrix(a ⊗ b) = quat_to_matrix(a) @ quat_to_matrix(b)``.
    """
    qa, qb = _quat(a, "a"), _quat(b, "b")
    u, s = qa[:3], qa[3]
    v, t = qb[:3], qb[3]
    vec = s * v + t * u + np.cross(u, v)
    return np.array([vec[0], vec[1], vec[2], s * t - float(u @ v)])


def quat_to_matrix(q: ArrayLike) -> FloatArray:
    """The rotation matrix of ``q = (x, y, z, w)``.

    With ``s = 2 / |q|²`` (so any non-zero ``q`` gives a rotation)::

        R = [[1 - s(y²+z²),  s(xy - zw),    s(xz + yw)  ],
             [s(xy + zw),    1 - s(x²+z²),  s(yz - xw)  ],
             [s(xz - yw),    s(yz + xw),    1 - s(x²+y²)]]
    """
    x, y, z, w = _quat(q)
    n2 = x * x + y * y + z * z + w * w
    if not math.isfinite(n2) or n2 == 0.0:
        raise InvalidParameter(f"quaternion must be non-zero and finite, got {[x, y, z, w]}")
    s = 2.0 / n2
    return np.array(
        [
            [1.0 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)],
            [s * (x * y + z * w), 1.0 - s * (x * x + z * z), s * (y * z - x * w)],
            [s * (x * z - y * w), s * (y * z + x * w), 1.0 - s * (x * x + y * y)],
        ]
    )


def matrix_to_quat(r: ArrayLike) -> FloatArray:
    """The unit quaternion ``(x, y, z, w)`` of a rotation matrix, with ``w ≥ 0``.

    Shepperd's method: of ``4w² = 1 + tr R`` and ``4x² = 1 + R00 - R11 - R22``
    (and likewise y, z), take the largest to divide by, which keeps the result
    accurate for every angle, then recover the other components from the
    off-diagonal sums and differences, e.g. ``4wx = R21 - R12``.
    """
    m = np.asarray(r, dtype=float)
    if m.shape != (3, 3):
        raise InvalidParameter(f"rotation matrix must have shape (3, 3), got shape {m.shape}")
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    candidates = (tr, m[0, 0], m[1, 1], m[2, 2])
    k = int(np.argmax(candidates))
    if k == 0:
        w = 0.5 * math.sqrt(max(1.0 + tr, 0.0))
        f = 0.25 / w
        q = np.array([(m[2, 1] - m[1, 2]) * f, (m[0, 2] - m[2, 0]) * f, (m[1, 0] - m[0, 1]) * f, w])
    elif k == 1:
        x = 0.5 * math.sqrt(max(1.0 + m[0, 0] - m[1, 1] - m[2, 2], 0.0))
        f = 0.25 / x
        q = np.array([x, (m[0, 1] + m[1, 0]) * f, (m[0, 2] + m[2, 0]) * f, (m[2, 1] - m[1, 2]) * f])
    elif k == 2:
        y = 0.5 * math.sqrt(max(1.0 - m[0, 0] + m[1, 1] - m[2, 2], 0.0))
        f = 0.25 / y
        q = np.array([(m[0, 1] + m[1, 0]) * f, y, (m[1, 2] + m[2, 1]) * f, (m[0, 2] - m[2, 0]) * f])
    else:
        z = 0.5 * math.sqrt(max(1.0 - m[0, 0] - m[1, 1] + m[2, 2], 0.0))
        f = 0.25 / z
        q = np.array([(m[0, 2] + m[2, 0]) * f, (m[1, 2] + m[2, 1]) * f, z, (m[1, 0] - m[0, 1]) * f])
    q /= np.linalg.norm(q)
    return -q if q[3] < 0.0 else q


def rotvec_to_matrix(v: ArrayLike) -> FloatArray:
    """The exp map: Rodrigues' formula for the rotation vector ``v = θ u`` [rad].

    With ``K = [v]×`` (the cross-product matrix of ``v``) and ``θ = |v|``::

        R = I + (sin θ / θ) K + ((1 - cos θ) / θ²) K²

    For θ below 1e-8 rad the coefficients are their series ``1 - θ²/6`` and
    ``1/2 - θ²/24``.
    """
    a = np.asarray(v, dtype=float)
    if a.shape != (3,):
        raise InvalidParameter(f"rotation vector must have shape (3,), got shape {a.shape}")
    theta = float(np.linalg.norm(a))
    if not math.isfinite(theta):
        raise InvalidParameter(f"rotation vector must be finite, got {a.tolist()}")
    k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    if theta < _SMALL_ANGLE:
        c1, c2 = 1.0 - theta * theta / 6.0, 0.5 - theta * theta / 24.0
    else:
        c1, c2 = math.sin(theta) / theta, (1.0 - math.cos(theta)) / (theta * theta)
    return np.eye(3) + c1 * k + c2 * (k @ k)


def rotvec_to_quat(v: ArrayLike) -> FloatArray:
    """``(sin(θ/2) v/θ, cos(θ/2))`` for ``v = θ u`` [rad]; ``(v/2, 1)`` to first order near 0."""
    a = np.asarray(v, dtype=float)
    if a.shape != (3,):
        raise InvalidParameter(f"rotation vector must have shape (3,), got shape {a.shape}")
    theta = float(np.linalg.norm(a))
    if not math.isfinite(theta):
        raise InvalidParameter(f"rotation vector must be finite, got {a.tolist()}")
    half = 0.5 - theta * theta / 48.0 if theta < _SMALL_ANGLE else math.sin(0.5 * theta) / theta
    return np.array([half * a[0], half * a[1], half * a[2], math.cos(0.5 * theta)])


def rpy_to_quat(roll: float, pitch: float, yaw: float) -> FloatArray:
    """The quaternion of ``R = Rz(yaw) Ry(pitch) Rx(roll)``, angles in [rad]."""
    qx = np.array([math.sin(0.5 * roll), 0.0, 0.0, math.cos(0.5 * roll)])
    qy = np.array([0.0, math.sin(0.5 * pitch), 0.0, math.cos(0.5 * pitch)])
    qz = np.array([0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw)])
    return quat_multiply(qz, quat_multiply(qy, qx))


def angle_between_quats(a: ArrayLike, b: ArrayLike) -> float:
    """The angle [rad] in [0, π] of the rotation taking ``a`` to ``b``.

    With ``d = a* ⊗ b = (u, s)``: ``angle = 2 atan2(|u|, |s|)``. The ``|s|``
    makes ``q`` and ``-q`` equal; atan2 stays accurate near 0 and π, where
    ``2 acos(|a · b|)`` loses half the digits.
    """
    d = quat_multiply(quat_conjugate(normalise(a)), normalise(b))
    return 2.0 * math.atan2(float(np.linalg.norm(d[:3])), abs(float(d[3])))
