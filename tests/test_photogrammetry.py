"""Space resection and forward intersection (rotref.photogrammetry) on synthetic noise-free data."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rotref import photogrammetry as pg
from rotref.camera import project, rotation_matrix

CONTROL = np.array([[0, 0, 400], [500, 0, 100], [0, 0, 100], [500, 500, 0], [0, 100, 200], [0, 500, 100.0]])
TEST = np.array([[375.6, 242.2, 120.5], [366.7, 305.5, 121.2], [329.6, 357.2, 121.4], [272.2, 383.3, 120.7]])
CAMS = [dict(position=np.array([3597.183, 958.450, 1146.403]), angles=np.array([-1.277, -0.196, 0.066])),
        dict(position=np.array([2381.019, 2861.613, 1169.353]), angles=np.array([-1.148, -0.852, 0.339]))]
F, PP = 57.30, np.array([-0.0787, -0.1242])


def _images(points, sign="minus"):
    return np.stack([project(points, c["position"], c["angles"], F, PP, sign) for c in CAMS], axis=-2)


@pytest.mark.parametrize("sign", ["minus", "plus", "none"])
@pytest.mark.parametrize("n", [4, 6])
def test_resection_recovers_noise_free_camera(sign, n):
    img = _images(CONTROL, sign)
    for k, cam in enumerate(CAMS):
        r = pg.resection(CONTROL[:n], img[:n, k], F, PP, sign)
        assert r.converged and r.redundancy == 2 * n - 6
        assert np.allclose(r.position, cam["position"], rtol=1e-9, atol=0)
        assert np.allclose(r.angles, cam["angles"], rtol=1e-9, atol=1e-12)
        assert np.abs(r.residuals).max() < 1e-9


def test_resection_with_normalised_distortion_recovers_camera():
    coeff = dict(k1=-0.1097, k2=-0.0137)
    ideal = project(CONTROL, CAMS[0]["position"], CAMS[0]["angles"], F, PP)
    from rotref.camera import distortion_offset
    measured = ideal + F * distortion_offset(ideal / F, model="brown", **coeff)
    r = pg.resection(CONTROL, measured, F, PP, distortion=coeff, distortion_units="normalised")
    assert np.allclose(r.position, CAMS[0]["position"], rtol=1e-9)


def test_intersection_recovers_noise_free_points():
    img = _images(TEST)
    res = pg.intersect(img, CAMS, F, PP)
    assert res.points.shape == (4, 3) and res.redundancy == 1
    assert np.allclose(res.points, TEST, rtol=1e-9, atol=0)
    assert np.abs(res.residuals).max() < 1e-9
    # batch axes are kept
    assert pg.intersect(img[None], CAMS, F, PP).points.shape == (1, 4, 3)


def test_resection_then_intersection_recovers_points_end_to_end():
    img_c, img_t = _images(CONTROL), _images(TEST)
    cams = []
    for k in range(2):
        r = pg.resection(CONTROL[:4], img_c[:4, k], F, PP)
        cams.append(dict(position=r.position, angles=r.angles))
    assert np.allclose(pg.intersect(img_t, cams, F, PP).points, TEST, rtol=1e-9)


@settings(max_examples=25, deadline=None)
@given(st.floats(-np.pi, np.pi), st.floats(-1.2, 1.2), st.floats(-np.pi, np.pi), st.floats(2000, 6000))
def test_resection_finds_arbitrary_orientation_without_prior(phi, omega, kappa, distance):
    # camera on the -w side of the scene centre, looking at it, in any orientation
    R = rotation_matrix(phi, omega, kappa)
    centre = CONTROL.mean(axis=0)
    position = centre + distance * R[:, 2]
    img = project(CONTROL, position, [phi, omega, kappa], F)
    r = pg.resection(CONTROL, img, F, principal_point_sign="none")
    assert np.allclose(r.position, position, rtol=1e-9)
    assert np.allclose(rotation_matrix(*r.angles), R, atol=1e-9)


def test_canonical_angles_keep_the_rotation():
    rng = np.random.default_rng(0)
    a = rng.uniform(-40, 40, (200, 3))
    c = pg.canonical_angles(a)
    assert np.allclose(rotation_matrix(*a.T), rotation_matrix(*c.T), atol=1e-12)
    assert np.all(np.abs(c[:, 1]) <= np.pi / 2 + 1e-15) and np.all(np.abs(c[:, [0, 2]]) <= np.pi + 1e-15)
    assert np.isclose(pg.wrap_to_reference(1.450, 26.583), 1.450 + 8 * np.pi)


def test_bad_input_raises_value_error():
    img = _images(CONTROL)[:, 0]
    with pytest.raises(ValueError, match="at least 3"):
        pg.resection(CONTROL[:2], img[:2], F)
    with pytest.raises(ValueError, match="NaN"):
        pg.resection(np.where(CONTROL == 500, np.nan, CONTROL), img, F)
    with pytest.raises(ValueError, match="must match"):
        pg.resection(CONTROL[:4], img[:5], F)
    with pytest.raises(ValueError, match="focal_length"):
        pg.resection(CONTROL, img, 0.0)
    with pytest.raises(ValueError, match="principal_point_sign"):
        pg.resection(CONTROL, img, F, principal_point_sign="minus_")
    with pytest.raises(ValueError, match="did not converge"):
        pg.resection(CONTROL, img, F, max_iterations=1)
    with pytest.raises(ValueError, match="at least 2 photos"):
        pg.intersect(_images(TEST)[:, :1], CAMS[:1], F)
    with pytest.raises(ValueError, match="position"):
        pg.intersect(_images(TEST), [dict(angles=[0, 0, 0]), CAMS[1]], F)
    with pytest.raises(ValueError, match="units"):
        pg.ideal_image_points(img, F, dict(k1=0.1), units="cm")
