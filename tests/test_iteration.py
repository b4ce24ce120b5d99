"""Tests of rotref.iteration (eq. 8, eq. 16 and the loop of Fig. 9)."""

import numpy as np
import pytest

from rotref import circle
from rotref.circle import line_distances, weighted_radius
from rotref.iteration import (IterationVariant, radius_reading, weighted_fit,
                              weighted_meeting_point, weighted_objective)
from rotref.weighting import WeightingVariant
from tests.test_weighting import DIST, synthetic


@pytest.mark.parametrize("objective", ["squared", "sum"])
@pytest.mark.parametrize("plane", ["svd", "eq1"])
def test_synthetic_circle_recovered(objective, plane):
    centre, points, cameras, _, measured = synthetic()
    for weighting in (WeightingVariant(), WeightingVariant("ideal_perpendicular", "brown", "focal", "plus")):
        fit = weighted_fit(points, measured, cameras, DIST, centre + [3.0, -2.0, 1.0], max_iterations=3,
                           variant=IterationVariant(weighting, objective, plane))
        r = fit.result
        assert np.allclose(r.centre, centre, rtol=1e-9, atol=1e-9 * 125)
        assert np.isclose(r.radius, 125.0, rtol=1e-9)
        assert r.objective < 1e-9
        assert np.all(np.isfinite(r.weights)) and np.isclose(r.weights.sum(), 1.0)


def test_threshold_stops_at_first_loop():
    centre, points, cameras, _, measured = synthetic()
    fit = weighted_fit(points, measured, cameras, DIST, centre, threshold=4.0)
    assert len(fit.records) == 1 and fit.stopped == "threshold" and fit.chosen == 0
    assert fit.first_below_threshold == 1


def test_cap_outputs_minimum_objective():
    # noisy points: the objective never reaches 0, so with threshold 0 the loop runs to the cap
    centre, points, cameras, _, measured = synthetic()
    noisy = points + np.array([[0.3, -0.2, 0.1], [-0.4, 0.1, 0.0], [0.2, 0.5, -0.1], [0.0, -0.3, 0.2]])
    fit = weighted_fit(noisy, measured, cameras, DIST, centre, threshold=0.0, max_iterations=4)
    assert fit.stopped == "cap" and len(fit.records) == 4
    objectives = [r.objective for r in fit.records]
    assert fit.chosen == int(np.argmin(objectives))
    assert fit.first_below_threshold is None


def test_meeting_point_and_radius_exact():
    rng = np.random.default_rng(7)
    centre = np.array([10.0, -4.0, 2.0])
    t = np.sort(rng.uniform(0, 2 * np.pi, 5))
    n = np.array([0.2, -0.1, 1.0]) / np.linalg.norm([0.2, -0.1, 1.0])
    u = np.cross(n, [1.0, 0, 0]); u /= np.linalg.norm(u); v = np.cross(n, u)
    pts = centre + 40.0 * (np.cos(t)[:, None] * u + np.sin(t)[:, None] * v)
    _, normal = circle.fit_plane(pts)
    feet, dirs = circle.bisectors(pts, normal)
    w = rng.uniform(0.1, 1.0, 4)
    for obj in ("squared", "sum"):
        c = weighted_meeting_point(feet, dirs, w, obj)
        assert np.allclose(c, centre, atol=1e-9)
    assert np.isclose(weighted_radius(pts, centre, w), 40.0, rtol=1e-12)
    for rule in ("iteration", "distance", "inverse_distance", "equal"):
        assert np.isclose(radius_reading(pts, centre, w, "points", rule), 40.0, rtol=1e-12)
    half_chords = 0.5 * np.linalg.norm(pts[1:] - pts[:-1], axis=-1)
    midpoint_radius = (w * np.sqrt(40.0**2 - half_chords**2)).sum() / w.sum()
    assert np.isclose(radius_reading(pts, centre, w, "midpoints"), midpoint_radius, rtol=1e-12)
    assert weighted_objective(centre, feet, dirs, w) < 1e-9
    assert np.allclose(line_distances(centre, feet, dirs), 0.0, atol=1e-9)


def test_bad_input():
    centre, points, cameras, _, measured = synthetic()
    with pytest.raises(ValueError, match="collinear"):
        weighted_fit(np.array([[0.0, 0, 0], [1, 1, 1], [2, 2, 2], [3, 3, 3]]), measured, cameras, DIST, centre)
    with pytest.raises(ValueError, match="repeated"):
        weighted_fit(np.array([points[0], points[0], points[1], points[2]]), measured, cameras, DIST, centre)
    with pytest.raises(ValueError, match="NaN"):
        weighted_fit(points, measured, cameras, DIST, [np.nan, 0, 0])
    with pytest.raises(ValueError, match="max_iterations"):
        weighted_fit(points, measured, cameras, DIST, centre, max_iterations=0)
    with pytest.raises(ValueError, match="threshold"):
        weighted_fit(points, measured, cameras, DIST, centre, threshold=-1.0)
    with pytest.raises(ValueError, match="objective"):
        IterationVariant(objective="cubic")
    feet, dirs = circle.bisectors(points, circle.fit_plane(points)[1])
    with pytest.raises(ValueError, match="weights"):
        weighted_meeting_point(feet, dirs, [1.0, 1.0])
    with pytest.raises(ValueError, match="parallel"):
        weighted_meeting_point(feet, np.tile(dirs[:1], (3, 1)), [1.0, 1.0, 1.0])
