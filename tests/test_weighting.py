"""Tests of rotref.weighting (eqs. 12-15): synthetic cases, the eq. 14 geometry, bad input."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from rotref.camera import distortion_offset, project, undistort
from rotref.weighting import (AS_PRINTED, DIRECTIONS, WeightingVariant, angle_between, bisector_offsets,
                              bisector_weights, centre_offset, chord_midpoints, ideal_image_points,
                              normalised_weights, variants)

DIST = dict(k1=-0.004, k2=-0.001, q1=1e-4, s2=-2e-4)  # mild, so that eqs. 12-13 stay first-order accurate


def synthetic():
    """Four points on a circle of radius 125 mm and two cameras looking at it (no noise)."""
    centre = np.array([250.0, 258.0, 118.5])
    t = np.deg2rad([-60.0, -30.0, 0.0, 30.0])
    u, v = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
    points = centre + 125.0 * (np.cos(t)[:, None] * u + np.sin(t)[:, None] * v)
    cameras = [dict(position=np.array([300.0, 200.0, 2500.0]), angles=np.array([0.02, -0.01, 0.05]),
                    focal_length=57.3, principal_point=np.array([-0.0787, -0.1242])),
               dict(position=np.array([150.0, 300.0, 2600.0]), angles=np.array([-0.03, 0.02, 0.3]),
                    focal_length=57.3, principal_point=np.array([-0.0787, -0.1242]))]
    ideal = np.stack([project(points, c["position"], c["angles"], c["focal_length"], c["principal_point"])
                      for c in cameras])
    measured = ideal + distortion_offset(ideal, **DIST)
    return centre, points, cameras, ideal, measured


def test_ideal_points_first_order_inverse():
    _, _, _, ideal, measured = synthetic()
    back = ideal_image_points(measured, DIST)
    # eqs. 12-13 evaluate the distortion at the measured point: first-order accurate only
    assert np.abs(back - ideal).max() < 0.5 * np.abs(measured - ideal).max()
    exact = undistort(measured, **DIST)
    assert np.allclose(exact, ideal, atol=1e-12)


def test_focal_units_scale():
    _, _, _, _, measured = synthetic()
    a = ideal_image_points(measured, DIST, units="focal", focal_length=57.3)
    expected = 57.3 * (measured / 57.3 - distortion_offset(measured / 57.3, **DIST))
    assert np.allclose(a, expected, rtol=1e-14)


def test_chord_midpoints():
    xy = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 4.0]])
    assert np.allclose(chord_midpoints(xy), [[1.0, 0.0], [2.0, 2.0]])


def test_eq14_is_the_base_of_the_isosceles_triangle():
    rng = np.random.default_rng(3)
    for _ in range(20):
        h1 = rng.normal(size=2)
        o2 = h1 + rng.normal(size=2) * 3
        theta = rng.uniform(0, np.pi)
        c, s = np.cos(theta), np.sin(theta)
        o1 = h1 + np.array([[c, -s], [s, c]]) @ (o2 - h1)
        assert np.isclose(centre_offset(np.linalg.norm(o2 - h1), angle_between(o1 - h1, o2 - h1)),
                          np.linalg.norm(o1 - o2), rtol=1e-12)


@pytest.mark.parametrize("variant", variants()[::7])
def test_weights_finite_and_normalised(variant):
    centre, points, cameras, _, measured = synthetic()
    w, doo = bisector_weights(points, measured, cameras, DIST, centre, variant)
    assert w.shape == (3,) and doo.shape == (2, 3)
    assert np.all(np.isfinite(w)) and np.all(w > 0)
    assert np.isclose(w.sum(), 1.0, rtol=1e-14)


def test_variants_count_and_names():
    vs = variants()
    assert len(vs) == 144
    assert len({v.name for v in vs}) == 144
    assert AS_PRINTED.direction == "distortion_shift" and AS_PRINTED.weight_sense == "inverse"
    assert set(DIRECTIONS) == {v.direction for v in vs}


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(0.01, 100.0), min_size=2, max_size=6), st.integers(1, 4))
def test_eq15_inverse_and_direct(values, photos):
    doo = np.tile(np.asarray(values), (photos, 1))
    w = normalised_weights(doo, "inverse")
    assert np.isclose(w.sum(), 1.0)
    assert np.allclose(w * doo.sum(axis=0), (w * doo.sum(axis=0))[0])  # w proportional to 1/sum
    d = normalised_weights(doo, "direct")
    assert np.allclose(d, doo.sum(axis=0) / doo.sum())


def test_bad_input():
    centre, points, cameras, _, measured = synthetic()
    with pytest.raises(ValueError, match="direction"):
        WeightingVariant(direction="nonsense")
    with pytest.raises(ValueError, match="cameras"):
        bisector_weights(points, measured, cameras[:1], DIST, centre)
    with pytest.raises(ValueError, match="NaN"):
        bisector_weights(points, np.full_like(measured, np.nan), cameras, DIST, centre)
    with pytest.raises(ValueError, match="at least 3"):
        bisector_offsets(measured[0, :2], centre, cameras[0], DIST)
    with pytest.raises(ValueError, match="centre"):
        bisector_offsets(measured[0], centre[:2], cameras[0], DIST)
    with pytest.raises(ValueError, match="unknown distortion"):
        bisector_offsets(measured[0], centre, cameras[0], dict(k3=1.0))
    with pytest.raises(ValueError, match="zero offset"):
        normalised_weights(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="object points"):
        bisector_offsets(measured[0], centre, cameras[0], DIST, WeightingVariant("projected_bisector"))
    # zero distortion: H1 = h1, the distortion_shift direction is undefined
    with pytest.raises(ValueError, match="zero length"):
        bisector_offsets(measured[0], centre, cameras[0], {}, AS_PRINTED)
