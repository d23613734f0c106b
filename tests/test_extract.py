import numpy as np
import pytest

from symlib.extract import cluster_centroid, extract_modes, pairwise_geodesic, vote_density
from symlib.space import ReflectionSpace

SPACE = ReflectionSpace(2, 0.3)


def _ring(point, n, spread, seed):
    rng = np.random.default_rng(seed)
    return (point + rng.normal(0, spread, (n, 2))).astype(np.float32)


def test_antipodal_copies_of_a_plane_through_the_origin_form_one_mode():
    t = np.array([0.3, 0.0], np.float32)
    a = _ring(t * 1.001, 10, 1e-4, 0)
    b = _ring(-t * 1.001, 10, 1e-4, 1)
    c = _ring(np.array([0.0, 0.8], np.float32), 10, 1e-4, 2)
    parts = np.concatenate([a, b, c])
    modes = extract_modes(SPACE, parts, parts, 0.025)
    assert len(modes) == 2
    seam = [m for m in modes if m.count == 20]
    assert seam and abs(seam[0].offset) < 1e-3 and abs(abs(seam[0].normal[0]) - 1) < 1e-4
    other = [m for m in modes if m.count == 10][0]
    np.testing.assert_allclose(other.normal, [0.0, 1.0], atol=1e-3)
    np.testing.assert_allclose(other.offset, 0.5, atol=1e-3)


def test_centroid_across_the_seam_is_the_plane_through_the_origin():
    members = np.array([[0.3001, 0.01], [-0.3001, 0.01]], np.float32)
    c = cluster_centroid(SPACE, members, members[0])
    normal, offset = (np.asarray(v) for v in SPACE.to_plane(c[None]))
    # The two members are planes of normals (1, 0.033) and (-1, 0.033) through ~ the origin,
    # i.e. normals (1, +-0.033) up to sign: the mean is the normal (1, 0) (or its negative).
    np.testing.assert_allclose(abs(normal[0, 0]), 1.0, atol=1e-6)
    assert offset[0] < 1e-3


def test_pairwise_geodesic_is_symmetric_with_zero_diagonal():
    pts = np.random.default_rng(0).normal(size=(15, 2)).astype(np.float32)
    pts *= (0.3 + np.abs(pts[:, :1])) / np.linalg.norm(pts, axis=1, keepdims=True)
    d = pairwise_geodesic(SPACE, pts)
    np.testing.assert_array_equal(d, d.T)
    assert (np.diag(d) == 0).all() and (d >= 0).all()
    # 15 rows are padded to 16 inside; the padding must not leak into the result
    direct = np.asarray(SPACE.geodesic(pts[:, None, :], pts[None]), np.float64)
    off = ~np.eye(15, dtype=bool)
    np.testing.assert_allclose(d[off], np.minimum(direct, direct.T)[off], rtol=1e-6)


@pytest.mark.parametrize(("n_votes", "n_points", "sigma", "rtol"), [
    (500, 4, 0.1, 1e-5),      # one padded chunk; 4 points padded to 8
    (20_000, 5, 0.2, 1e-4),   # a full chunk of 16,384 and a padded one; 5 points padded to 8
])
def test_vote_density_matches_brute_force(n_votes, n_points, sigma, rtol):
    rng = np.random.default_rng(n_votes)
    votes = (rng.normal(size=(n_votes, 2)) * 0.5 + [0.6, 0.0]).astype(np.float32)
    votes = votes[np.linalg.norm(votes, axis=1) > 0.35]
    x = votes[:n_points]
    dens = vote_density(SPACE, x, votes, sigma)
    d = np.asarray(SPACE.geodesic(x[:, None, :], votes[None]), np.float64)
    np.testing.assert_allclose(dens, np.exp(-(d**2) / sigma**2).mean(axis=1), rtol=rtol)
