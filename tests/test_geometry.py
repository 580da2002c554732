"""SO(3)/SE(3): group axioms, exp/log round trips (property tests), independent checks."""

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation
from scipy.stats import kstest

from auvtrack.errors import DimensionError
from auvtrack.geometry import (
    cross, dexp_inv_so3, euler_zyx_to_matrix, exp_se3, exp_so3, hat, is_rotation, log_se3, log_so3,
    matrix_to_euler_zyx, matrix_to_quat_wxyz, project_so3, quat_wxyz_to_matrix, random_rotations,
    rot_x, rot_y, rot_z, rotation_angle, se3_inverse, se3_matrix, vee,
)

vec3 = arrays(np.float64, 3, elements=st.floats(-10, 10, allow_nan=False))
unit_quat = arrays(np.float64, 4, elements=st.floats(-1, 1)).filter(lambda q: np.linalg.norm(q) > 1e-3)


def rotvec_with_angle(direction, angle):
    d = np.asarray(direction, float)
    return angle * d / np.linalg.norm(d)


@given(vec3, vec3)
def test_hat_is_cross_and_vee_inverts(a, b):
    assert np.allclose(hat(a) @ b, np.cross(a, b), atol=1e-12)
    assert np.allclose(cross(a, b), np.cross(a, b), atol=1e-12)
    assert np.array_equal(vee(hat(a)), a)
    assert np.allclose(hat(a), -hat(a).T)


@given(vec3)
def test_exp_matches_matrix_exponential(w):
    assert np.allclose(exp_so3(w), scipy.linalg.expm(hat(w)), atol=1e-12)
    assert is_rotation(exp_so3(w), atol=1e-13)


@given(vec3.filter(lambda d: np.linalg.norm(d) > 1e-6), st.floats(0.0, np.pi - 1e-7))
def test_log_exp_round_trip_all_angles(direction, angle):
    w = rotvec_with_angle(direction, angle)
    assert np.allclose(log_so3(exp_so3(w)), w, atol=1e-12 * max(1.0, 1.0 / (np.pi - angle)))


@pytest.mark.parametrize("angle", [0.0, 1e-14, 1e-10, 1e-7, 1e-4, 1.0, np.pi - 1e-6, np.pi - 1e-9, np.pi])
def test_log_exact_near_zero_and_pi(angle, rng):
    for _ in range(20):
        d = rng.standard_normal(3)
        w = rotvec_with_angle(d, angle)
        R = exp_so3(w)
        back = log_so3(R)
        assert np.allclose(exp_so3(back), R, atol=2e-15 * 8)
        assert abs(np.linalg.norm(back) - angle) < 1e-12
        if angle < np.pi - 1e-6:
            # the angle is recovered with relative accuracy where it is small
            assert np.allclose(back, w, rtol=1e-12, atol=1e-15 * (1 + angle))


def test_log_agrees_with_scipy(rng):
    R = random_rotations(2000, rng)
    assert np.allclose(log_so3(R), Rotation.from_matrix(R).as_rotvec(), atol=1e-12)
    assert np.allclose(rotation_angle(R), Rotation.from_matrix(R).magnitude(), atol=1e-12)


@given(vec3, vec3)
def test_group_axioms_and_one_parameter_subgroup(a, b):
    A, B = exp_so3(a), exp_so3(b)
    assert np.allclose(A @ exp_so3(-a), np.eye(3), atol=1e-12)  # inverse
    assert is_rotation(A @ B, atol=1e-12)  # closure
    assert np.allclose(exp_so3(0.3 * a) @ exp_so3(0.7 * a), A, atol=1e-11)  # exp((s+t)a)
    C = exp_so3(a + b)
    assert np.allclose((A @ B) @ C, A @ (B @ C), atol=1e-12)  # associativity


@given(vec3, vec3)
@settings(max_examples=50)
def test_dexp_inverse_is_inverse_of_the_differential(u, du):
    u = u / 4.0  # |u| < pi/... keeps dexp invertible
    h = 1e-6
    # right-trivialised differential: d/ds exp(u + s du) exp(u)^T = hat(dexp_u(du))
    D = (exp_so3(u + h * du) - exp_so3(u - h * du)) / (2 * h) @ exp_so3(u).T
    dexp_du = vee(D)
    assert np.allclose(dexp_inv_so3(u, dexp_du), du, atol=1e-6 * (1 + np.abs(du).max()))


def test_dexp_inverse_series_branch_continuous():
    u = np.array([1.0, 2.0, -0.5])
    w = np.array([0.3, -0.1, 0.7])
    for s in (1e-2 * 0.999, 1e-2 * 1.001):  # either side of the series threshold |u|^2 = 1e-4
        uu = s * u / np.linalg.norm(u)
        exact = w - 0.5 * np.cross(uu, w)
        t = np.linalg.norm(uu)
        c = (1 - (t / 2) / np.tan(t / 2)) / t**2
        exact = exact + c * np.cross(uu, np.cross(uu, w))
        assert np.allclose(dexp_inv_so3(uu, w), exact, rtol=1e-14, atol=1e-16)


def test_projection(rng):
    R = random_rotations(50, rng)
    assert np.allclose(project_so3(R), R, atol=1e-14)
    noisy = R + 1e-4 * rng.standard_normal(R.shape)
    P = project_so3(noisy)
    assert is_rotation(P, atol=1e-13)
    assert np.abs(P - R).max() < 1e-3
    # the closest rotation beats the original R in Frobenius distance to the noisy matrix
    assert np.all(np.linalg.norm(P - noisy, axis=(1, 2)) <= np.linalg.norm(R - noisy, axis=(1, 2)) + 1e-15)
    reflect = np.diag([1.0, 1.0, -1.0])
    assert np.linalg.det(project_so3(reflect)) > 0


def test_haar_samples_are_uniform(rng):
    R = random_rotations(4000, rng)
    assert is_rotation(R, atol=1e-12)
    # the rotation angle of a Haar rotation has CDF (t - sin t)/pi on [0, pi]
    angles = rotation_angle(R)
    assert kstest(angles, lambda t: (t - np.sin(t)) / np.pi).pvalue > 1e-3
    # E[R] = 0 under the Haar measure
    assert np.abs(R.mean(axis=0)).max() < 0.05
    # same seed, same draw
    a = random_rotations(3, np.random.default_rng(5))
    b = random_rotations(3, np.random.default_rng(5))
    assert np.array_equal(a, b)


@given(unit_quat)
def test_quaternion_round_trip(q):
    q = q / np.linalg.norm(q)
    R = quat_wxyz_to_matrix(q)
    q2 = matrix_to_quat_wxyz(R)
    assert np.allclose(q2, q if q[0] >= 0 else -q, atol=1e-10) or abs(q[0]) < 1e-9
    assert np.allclose(quat_wxyz_to_matrix(q2), R, atol=1e-12)


def test_quaternion_convention_scalar_first():
    # 90 deg about z: (cos 45, 0, 0, sin 45)
    q = np.array([np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)])
    assert np.allclose(quat_wxyz_to_matrix(q), rot_z(np.pi / 2), atol=1e-15)
    with pytest.raises(DimensionError, match="quaternion"):
        quat_wxyz_to_matrix([0, 0, 0, 0])


@given(st.floats(-3.1, 3.1), st.floats(-1.5, 1.5), st.floats(-3.1, 3.1))
def test_euler_zyx_convention_and_round_trip(roll, pitch, yaw):
    from scipy.spatial.transform import Rotation

    R = euler_zyx_to_matrix([roll, pitch, yaw])
    assert np.allclose(R, rot_z(yaw) @ rot_y(pitch) @ rot_x(roll), atol=1e-14)
    assert np.allclose(R, Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_matrix(), atol=1e-15)
    assert np.allclose(matrix_to_euler_zyx(R), [roll, pitch, yaw], atol=1e-8)


@given(vec3, vec3)
def test_se3_exp_matches_matrix_exponential_and_log_inverts(omega, v):
    omega = omega * (3.0 / (10.0 * np.sqrt(3.0)))  # |omega| <= 3 < pi, where the log is unique
    R, p = exp_se3(omega, v)
    xi = np.zeros((4, 4))
    xi[:3, :3] = hat(omega)
    xi[:3, 3] = v
    assert np.allclose(se3_matrix(R, p), scipy.linalg.expm(xi), atol=1e-10 * (1 + np.abs(v).max()))
    w2, v2 = log_se3(R, p)
    assert np.allclose(w2, omega, atol=1e-10) and np.allclose(v2, v, atol=1e-9 * (1 + np.abs(v).max()))
    Ri, pi = se3_inverse(R, p)
    assert np.allclose(se3_matrix(Ri, pi) @ se3_matrix(R, p), np.eye(4), atol=1e-10 * (1 + np.abs(v).max()))


def test_se3_small_angle_branch():
    R, p = exp_se3([1e-9, 0, 0], [1.0, 2.0, 3.0])
    assert np.allclose(p, [1.0, 2.0 - 1.5e-9, 3.0 + 1e-9], atol=1e-15)


def test_shape_errors_are_clear():
    with pytest.raises(DimensionError, match=r"expected shape \(\.\.\., 3\)"):
        exp_so3([1.0, 2.0])
    with pytest.raises(DimensionError, match="3, 3"):
        log_so3(np.eye(4))


def test_euler_zyx_batched_matches_scipy(rng):
    from scipy.spatial.transform import Rotation

    rpy = rng.uniform(-np.pi, np.pi, size=(4, 5, 3))
    R = euler_zyx_to_matrix(rpy)
    assert R.shape == (4, 5, 3, 3)
    ref = Rotation.from_euler("ZYX", rpy.reshape(-1, 3)[:, ::-1]).as_matrix().reshape(4, 5, 3, 3)
    np.testing.assert_allclose(R, ref, rtol=0, atol=2e-15)
