"""Camera model (rotref.camera): rotation, collinearity (eq. 9), distortion (eqs. 10-13)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rotref import camera

ANGLES = st.tuples(*(st.floats(-10, 10, allow_nan=False) for _ in range(3)))


@settings(max_examples=40, deadline=None)
@given(ANGLES)
def test_rotation_is_orthonormal_with_unit_determinant(angles):
    R = camera.rotation_matrix(*angles)
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.isclose(np.linalg.det(R), 1.0)


def test_rotation_is_phi_omega_kappa_product():
    # R = R_y(phi) R_x(omega) R_z(kappa), the order of eq. 9 (Li Deren's convention)
    phi, omega, kappa = 0.3, -0.7, 1.9
    def ry(a):
        return np.array([[np.cos(a), 0, -np.sin(a)], [0, 1, 0], [np.sin(a), 0, np.cos(a)]])
    def rx(a):
        return np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    def rz(a):
        return np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    assert np.allclose(camera.rotation_matrix(phi, omega, kappa), ry(phi) @ rx(omega) @ rz(kappa), atol=1e-15)


def test_rotation_and_projection_agree_with_generated_code():
    gen = pytest.importorskip("rotref._generated")
    rng = np.random.default_rng(3)
    ang = rng.uniform(-3, 3, (20, 3))
    assert np.allclose(camera.rotation_matrix(*ang.T), gen.rotation_matrix(*ang.T), atol=1e-14)
    X = rng.uniform(-500, 500, (20, 3))
    S = np.array([3000.0, 1000.0, 1200.0])
    xy = camera.project(X, S, ang[0], 57.3, principal_point_sign="none")
    gx, gy = gen.collinearity_xy(*X.T, *S, *ang[0], 57.3)
    assert np.allclose(xy, np.stack([gx, gy], -1), rtol=1e-12, atol=1e-12)


def test_principal_point_signs():
    X = np.array([[0.0, 0.0, 0.0]])
    S, ang = np.array([10.0, 20.0, 1000.0]), np.zeros(3)
    base = camera.project(X, S, ang, 50.0, (0.1, -0.2), "none")
    assert np.allclose(camera.project(X, S, ang, 50.0, (0.1, -0.2), "minus") - base, [[-0.1, 0.2]])
    assert np.allclose(camera.project(X, S, ang, 50.0, (0.1, -0.2), "plus") - base, [[0.1, -0.2]])
    # camera looking down -w: x = -f u / w with u = -10, w = -1000
    assert np.allclose(base, [[-0.5, -1.0]])


def test_project_rejects_bad_input():
    with pytest.raises(ValueError, match="principal_point_sign"):
        camera.project([[0, 0, 0]], [0, 0, 10], [0, 0, 0], 50.0, principal_point_sign="minuss")
    with pytest.raises(ValueError, match="focal_length"):
        camera.project([[0, 0, 0]], [0, 0, 10], [0, 0, 0], -1.0)
    with pytest.raises(ValueError, match="NaN"):
        camera.project([[np.nan, 0, 0]], [0, 0, 10], [0, 0, 0], 50.0)
    with pytest.raises(ValueError, match="w = 0"):
        camera.project([[1.0, 0, 10]], [0, 0, 10], [0, 0, 0], 50.0)


def test_undistort_inverts_distortion():
    xy0 = np.array([[0.05, -0.03], [0.08, 0.02]])
    coeff = dict(k1=-0.1097, k2=-0.0137, q1=1e-4, q2=-2e-4, s1=1e-4, s2=0.0)
    for model in ("printed", "brown"):
        distorted = xy0 + camera.distortion_offset(xy0, model=model, **coeff)
        assert np.allclose(camera.undistort(distorted, model=model, **coeff), xy0, atol=1e-13)
        first = camera.undistort_first_order(distorted, model=model, **coeff)
        assert np.abs(first - xy0).max() < 1e-4  # eqs. 12-13 are only a first-order inverse


def test_table4_coefficients_in_mm_cannot_be_inverted():
    # Table 4's k1 = -0.1097 applied to mm coordinates (eqs. 10-11 literally) has no convergent inverse
    with pytest.raises(ValueError, match="did not converge"):
        camera.undistort([[10.27, 2.575]], model="printed", k1=-0.1097, k2=-0.0137)


def test_point_a_with_table8_left_camera_projects_near_table6():
    # the lead's first check: Table 9's A through Table 8's left camera, f_1, principal point minus sign
    from rotref import paper
    eo = paper.table(8)["left photo"].to_numpy()
    xy = camera.project(paper.table(9).loc["A"].to_numpy(), eo[:3], eo[3:], 57.30, (-0.0787, -0.1242))
    assert np.allclose(xy, [0.842, -0.661], atol=5e-4)
    assert np.abs(xy - paper.table(6).loc["A", ["x-left (mm)", "y-left (mm)"]].to_numpy()).max() > 0.1
