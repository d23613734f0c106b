"""Smoothing before verification (`symlib.smoothing`): MLS projection and when it applies."""

import numpy as np
import pytest

from symlib.smoothing import (
    SMOOTH_FROM,
    SMOOTH_WIDTH,
    mls_project,
    verification_points,
)
from symlib.tolerance import EPS_FLOOR, EPS_NOISES, default_eps, estimate_noise


def _noisy_circle(n=2000, radius=0.8, noise=0.02, seed=0):
    rng = np.random.default_rng(seed)
    angle = rng.uniform(0, 2 * np.pi, n)
    r = radius + rng.normal(0, noise, n)
    return np.c_[r * np.cos(angle), r * np.sin(angle)], r


def test_points_on_a_line_or_a_plane_stay_where_they_are():
    # the weighted fit of collinear (coplanar) neighbours is the line (plane) itself
    rng = np.random.default_rng(1)
    s = np.sort(rng.uniform(-1, 1, 300))
    line = np.c_[s, 0.3 * s + 0.1]
    np.testing.assert_allclose(mls_project(line, 0.05), line, atol=1e-12)
    u, v = rng.uniform(-1, 1, (2, 500))
    rot = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    plane = np.c_[u, v, np.full(500, 0.2)] @ rot.T
    np.testing.assert_allclose(mls_project(plane, 0.1), plane, atol=1e-12)


def test_noise_across_a_circle_shrinks_and_its_radius_stays():
    # radial noise of 0.02 on a circle of radius 0.8: projected onto local lines of width 3
    # noise levels, the points lie within a quarter of that of the circle, and its radius is
    # pulled in by less than the width^2 / (2 r) of a line fitted across an arc
    points, r = _noisy_circle()
    width = 0.06
    after = np.linalg.norm(mls_project(points, width), axis=1)
    before_rms = np.sqrt(np.mean((r - 0.8) ** 2))
    after_rms = np.sqrt(np.mean((after - 0.8) ** 2))
    assert after_rms < 0.3 * before_rms
    assert 0.8 - width**2 / (2 * 0.8) < after.mean() < 0.8


def test_the_projection_keeps_the_order_and_moves_each_point_along_its_normal():
    points, _ = _noisy_circle(n=500, seed=2)
    moved = mls_project(points, 0.06) - points
    # on a circle about the origin the local normal is radial: each move is along its point
    cross = np.abs(moved[:, 0] * points[:, 1] - moved[:, 1] * points[:, 0])
    assert np.median(cross / np.linalg.norm(points, axis=1)) < 0.1 * np.median(
        np.linalg.norm(moved, axis=1))


def test_verification_smooths_only_where_the_noise_sets_the_tolerance():
    points, r = _noisy_circle(noise=0.02)
    noise = estimate_noise(points)
    assert EPS_NOISES * noise >= SMOOTH_FROM[2] * EPS_FLOOR[2]
    expected = mls_project(points, SMOOTH_WIDTH * noise)
    np.testing.assert_array_equal(verification_points(points), expected)
    # closer to the circle (the width, 3 noise estimates, is 0.032 here: the estimate over 16
    # neighbours reads about half the noise of 0.02)
    rms = np.sqrt(np.mean((np.linalg.norm(expected, axis=1) - 0.8) ** 2))
    assert rms < 0.7 * np.sqrt(np.mean((r - 0.8) ** 2))
    # a light noise, and a clean sparse square outline (whose tolerance its spacing sets), stay
    light, _ = _noisy_circle(noise=0.002)
    assert EPS_NOISES * estimate_noise(light) < SMOOTH_FROM[2] * EPS_FLOOR[2]
    np.testing.assert_array_equal(verification_points(light), light)
    t = np.linspace(-1, 1, 50, endpoint=False)
    one = np.ones_like(t)
    sparse = np.concatenate([np.c_[t, -one], np.c_[one, t], np.c_[-t, one], np.c_[-one, -t]])
    assert default_eps(sparse) >= SMOOTH_FROM[2] * EPS_FLOOR[2]
    np.testing.assert_array_equal(verification_points(sparse), sparse)
    # 3D shapes are verified as they are
    rng = np.random.default_rng(3)
    cloud = rng.normal(size=(400, 3))
    np.testing.assert_array_equal(verification_points(cloud), cloud)


def test_bad_arguments_are_named():
    points, _ = _noisy_circle(n=100)
    with pytest.raises(ValueError, match="width"):
        mls_project(points, 0.0)
    with pytest.raises(ValueError, match="width"):
        mls_project(points, np.nan)
    with pytest.raises(ValueError, match="n_neighbors"):
        mls_project(points, 0.05, n_neighbors=1)
    bad = points.copy()
    bad[3, 0] = np.inf
    with pytest.raises(ValueError, match="points"):
        verification_points(bad)
