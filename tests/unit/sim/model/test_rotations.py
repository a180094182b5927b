"""Quaternion and rotation helpers against known values and their algebraic properties."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ardoise.errors import InvalidParameter
from ardoise.sim.model.rotations import (
    angle_between_quats,
    matrix_to_quat,
    normalise,
    quat_conjugate,
    quat_multiply,
    quat_to_matrix,
    rotvec_to_matrix,
    rotvec_to_quat,
    rpy_to_quat,
)

S = math.sqrt(0.5)
finite = st.floats(-1.0, 1.0, allow_nan=False)
quats = st.tuples(finite, finite, finite, finite).filter(lambda q: np.linalg.norm(q) > 1e-3).map(normalise)
rotvecs = st.tuples(*(st.floats(-10.0, 10.0, allow_nan=False),) * 3).map(np.array)


def same_rotation(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.allclose(a, b, atol=1e-9) or np.allclose(a, -b, atol=1e-9))


def test_identity_quaternion_is_identity_matrix() -> None:
    """(0, 0, 0, 1) is the identity rotation."""
    np.testing.assert_allclose(quat_to_matrix([0, 0, 0, 1]), np.eye(3))


def test_quarter_turn_about_z_maps_x_to_y() -> None:
    """A 90° turn about z, (0, 0, sin 45°, cos 45°), maps x to y and y to -x."""
    r = quat_to_matrix([0.0, 0.0, S, S])
    np.testing.assert_allclose(r @ [1, 0, 0], [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(r @ [0, 1, 0], [-1, 0, 0], atol=1e-12)


def test_half_turn_about_x_matrix() -> None:
    """(1, 0, 0, 0) is a half turn about x: diag(1, -1, -1)."""
    np.testing.assert_allclose(quat_to_matrix([1, 0, 0, 0]), np.diag([1.0, -1.0, -1.0]), atol=1e-12)


def test_matrix_to_quat_known_value_with_positive_w() -> None:
    """The 90° turn about z comes back as (0, 0, sin 45°, cos 45°), with w ≥ 0."""
    r = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(matrix_to_quat(r), [0.0, 0.0, S, S], atol=1e-12)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_matrix_to_quat_half_turns(axis: int) -> None:
    """Half turns (trace -1, the hard case for a trace-only formula) round-trip."""
    q = np.zeros(4)
    q[axis] = 1.0
    assert same_rotation(matrix_to_quat(quat_to_matrix(q)), q)


@given(quats)
def test_matrix_to_quat_inverts_quat_to_matrix(q: np.ndarray) -> None:
    """matrix_to_quat(quat_to_matrix(q)) is q or -q."""
    assert same_rotation(matrix_to_quat(quat_to_matrix(q)), q)


@given(quats)
def test_quat_to_matrix_is_a_rotation(q: np.ndarray) -> None:
    """quat_to_matrix gives an orthonormal matrix of determinant +1."""
    r = quat_to_matrix(q)
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0, abs=1e-12)


@given(quats, quats)
def test_quat_multiply_composes_matrices(a: np.ndarray, b: np.ndarray) -> None:
    """quat_to_matrix(a ⊗ b) = quat_to_matrix(a) @ quat_to_matrix(b)."""
    np.testing.assert_allclose(quat_to_matrix(quat_multiply(a, b)), quat_to_matrix(a) @ quat_to_matrix(b), atol=1e-12)


@given(quats)
def test_conjugate_is_inverse(q: np.ndarray) -> None:
    """q ⊗ q* is the identity quaternion."""
    np.testing.assert_allclose(quat_multiply(q, quat_conjugate(q)), [0, 0, 0, 1], atol=1e-12)


@settings(max_examples=200)
@given(rotvecs)
def test_exp_map_is_orthonormal(v: np.ndarray) -> None:
    """rotvec_to_matrix gives an orthonormal matrix of determinant +1."""
    r = rotvec_to_matrix(v)
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0, abs=1e-12)


@given(rotvecs)
def test_exp_map_matches_quaternion(v: np.ndarray) -> None:
    """rotvec_to_matrix(v) = quat_to_matrix(rotvec_to_quat(v)), and the axis is fixed."""
    r = rotvec_to_matrix(v)
    np.testing.assert_allclose(r, quat_to_matrix(rotvec_to_quat(v)), atol=1e-12)
    np.testing.assert_allclose(r @ v, v, atol=1e-9)


def test_exp_map_known_value() -> None:
    """A rotation vector (0, 0, π/2) is a quarter turn about z."""
    np.testing.assert_allclose(rotvec_to_matrix([0, 0, math.pi / 2]), quat_to_matrix([0, 0, S, S]), atol=1e-12)


def test_exp_map_small_angle_is_first_order() -> None:
    """For a tiny rotation vector v, R ≈ I + [v]× (the series branch)."""
    r = rotvec_to_matrix([1e-10, -2e-10, 3e-10])
    k = np.array([[0, -3e-10, -2e-10], [3e-10, 0, -1e-10], [2e-10, 1e-10, 0]])
    np.testing.assert_allclose(r, np.eye(3) + k, atol=1e-18)
    np.testing.assert_allclose(rotvec_to_quat([2e-10, 0, 0]), [1e-10, 0, 0, 1], atol=1e-18)


def test_rpy_yaw_only_is_turn_about_z() -> None:
    """rpy (0, 0, π/2) is the quarter turn about z."""
    np.testing.assert_allclose(rpy_to_quat(0.0, 0.0, math.pi / 2), [0, 0, S, S], atol=1e-12)


def test_rpy_order_is_z_y_x() -> None:
    """rpy composes as R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = 0.3, -0.4, 1.1
    expected = rotvec_to_matrix([0, 0, y]) @ rotvec_to_matrix([0, p, 0]) @ rotvec_to_matrix([r, 0, 0])
    np.testing.assert_allclose(quat_to_matrix(rpy_to_quat(r, p, y)), expected, atol=1e-12)


def test_angle_between_known_and_sign_invariant() -> None:
    """The angle from identity to a 90° turn is π/2, and -q counts as q."""
    q = np.array([0.0, 0.0, S, S])
    assert angle_between_quats([0, 0, 0, 1], q) == pytest.approx(math.pi / 2)
    assert angle_between_quats(q, -q) == pytest.approx(0.0, abs=1e-15)
    assert angle_between_quats([0, 0, 0, 1], [1, 0, 0, 0]) == pytest.approx(math.pi)


def test_angle_between_is_accurate_near_zero() -> None:
    """A 1e-9 rad rotation reads as 1e-9 rad (acos of a dot product would give 0)."""
    assert angle_between_quats([0, 0, 0, 1], rotvec_to_quat([0, 1e-9, 0])) == pytest.approx(1e-9, rel=1e-6)


@given(rotvecs)
def test_angle_between_identity_and_exp_is_norm(v: np.ndarray) -> None:
    """The angle of exp(v) is |v| wrapped into [0, π]."""
    theta = float(np.linalg.norm(v)) % (2 * math.pi)
    expected = min(theta, 2 * math.pi - theta)
    assert angle_between_quats([0, 0, 0, 1], rotvec_to_quat(v)) == pytest.approx(expected, abs=1e-9)


def test_normalise_scales_to_unit() -> None:
    """normalise divides by the norm."""
    np.testing.assert_allclose(normalise([0, 0, 0, 2]), [0, 0, 0, 1])


def test_normalise_rejects_zero_with_message() -> None:
    """A zero quaternion cannot be normalised, and the error says so."""
    with pytest.raises(InvalidParameter, match=r"cannot normalise quaternion \[0.0, 0.0, 0.0, 0.0\]: norm is 0.0"):
        normalise([0, 0, 0, 0])


def test_wrong_shape_is_named() -> None:
    """A quaternion of the wrong shape names the shape expected and the one given."""
    with pytest.raises(InvalidParameter, match=r"must have shape \(4,\) as \(x, y, z, w\), got shape \(3,\)"):
        quat_to_matrix([0, 0, 1])
    with pytest.raises(InvalidParameter, match=r"rotation matrix must have shape \(3, 3\), got shape \(4,\)"):
        matrix_to_quat([0, 0, 0, 1])
