import numpy as np
import pytest

from symlib.shapes import glyph_points, normalize
from symlib.tolerance import EPS_FLOOR, EPS_NOISES, EPS_SPACINGS, default_eps, estimate_noise


def _brute_median_spacing(points):
    dist = np.linalg.norm(points[:, None] - points[None], axis=-1)
    np.fill_diagonal(dist, np.inf)
    return float(np.median(dist.min(axis=1)))


def _noisy_line(n, sigma, seed):
    rng = np.random.default_rng(seed)
    x = np.linspace(-1.0, 1.0, n)
    return np.column_stack([x, rng.normal(0.0, sigma, n)])


def test_a_dense_clean_outline_gets_the_floor_of_its_dimension():
    letter = normalize(glyph_points("A", n=2000, seed=0))[0]
    assert default_eps(letter) == EPS_FLOOR[2]
    rng = np.random.default_rng(0)
    grid = np.stack(np.meshgrid(*[np.linspace(-0.2, 0.2, 50)] * 2), -1).reshape(-1, 2)
    plane = np.column_stack([grid, np.zeros(len(grid))])  # a clean, dense square in 3D
    assert default_eps(plane[rng.permutation(len(plane))]) == EPS_FLOOR[3]


def test_a_sparse_sampling_gets_twice_its_median_spacing():
    rng = np.random.default_rng(1)
    points = rng.uniform(-1, 1, size=(60, 2))
    spacing = _brute_median_spacing(points)
    assert EPS_SPACINGS * spacing > EPS_FLOOR[2]  # the case tests the spacing term
    assert default_eps(points, noises=0.0) == pytest.approx(EPS_SPACINGS * spacing, rel=1e-12)


@pytest.mark.parametrize("sigma", [0.002, 0.01])
def test_the_noise_estimate_recovers_the_spread_across_a_line(sigma):
    # 200 points on a length of 2: a neighbourhood of 16 spans 0.16, well above the noise
    points = _noisy_line(200, sigma, seed=2)
    assert estimate_noise(points) == pytest.approx(sigma, rel=0.15)
    assert estimate_noise(_noisy_line(200, 0.0, seed=2)) < 1e-9


def test_a_noisy_shape_gets_a_multiple_of_its_noise():
    points = _noisy_line(200, 0.02, seed=3)
    assert default_eps(points) == pytest.approx(EPS_NOISES * estimate_noise(points), rel=1e-12)
    bare = default_eps(points, floor=0.0, spacings=0.0, noises=1.0)
    assert bare == pytest.approx(estimate_noise(points), rel=1e-12)
    assert default_eps(points, floor=1.0) == 1.0


@pytest.mark.parametrize("bad, match", [
    (np.zeros((10, 4)), "dimension"),
    (np.array([[0.0, 0.0], [1.0, np.nan], [2.0, 0.0]]), "NaN"),
    (np.array([[0.0, 0.0], [1.0, 1.0]]), "at least 3"),
])
def test_bad_points_are_refused_by_name(bad, match):
    with pytest.raises(ValueError, match=f"points: .*{match}"):
        default_eps(bad)
    with pytest.raises(ValueError, match=f"points: .*{match}"):
        estimate_noise(bad)
