"""How close a mirror image must land to count as supported: the verification tolerance.

Every detector in symlib (`symlib.detect` and the baselines of `symlib.baselines`) verifies
its candidates on the shape at one tolerance, `default_eps`, so that their supports are
comparable. It grows with the point spacing (mirror images of a sparse sampling fall between
samples) and with the noise (noisy points scatter their mirror images), and never drops below
a floor per dimension. Lengths are in normalized shape units (the shape in [-1, 1]^d).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from symlib.validation import check_points

#: The floor of `default_eps` by dimension (normalized units): the tolerance of a dense, clean
#: sampling, where spacing and noise are tiny and what remains is the error of a refitted plane.
#: Chosen with `benchmarks/study_eps.py` on the tuning sets only: in 2D (DejaVu Sans, ten
#: letters and four letter pairs) 0.016 gave strict F1 at 0% noise 0.89 for Langevin and 0.81
#: for Mitra, against 0.77 and 0.69 at 0.02, and left 3% unchanged
#: (``results/study_eps_2d_tuning.md``); in 3D (the library and its composites) tightening every
#: term to 0.7 of it left F1 flat (``results/study_eps_3d_library.md``).
EPS_FLOOR = {2: 0.016, 3: 0.02}
#: `default_eps` is at least this many median point spacings.
EPS_SPACINGS = 2.0
#: `default_eps` is at least this many noise estimates (`estimate_noise`).
EPS_NOISES = 2.0
#: Neighbours of each point in `estimate_noise`'s local covariance.
NOISE_NEIGHBORS = 16


def estimate_noise(points, n_neighbors=NOISE_NEIGHBORS, tree=None):
    """Typical deviation of the points from a locally flat curve or surface.

    The square root of the smallest eigenvalue of the covariance of each point's
    `n_neighbors` nearest neighbours, medianed over the shape: about the standard deviation of
    the noise across the curve (2D) or surface (3D), and near 0 on a clean sampling.

    Parameters
    ----------
    points : array, shape (n, 2) or (n, 3)
    n_neighbors : int
    tree : scipy.spatial.cKDTree, optional
        A tree of `points`, to reuse.

    Returns
    -------
    float
        In the units of `points`.
    """
    points = check_points(points)
    return _noise(points, n_neighbors, cKDTree(points) if tree is None else tree)


def _noise(points, n_neighbors, tree):
    """`estimate_noise` of points already checked."""
    kk = min(n_neighbors, len(points))
    _, nbr = tree.query(points, k=kk, workers=-1)
    local = points[nbr] - points[nbr].mean(axis=1, keepdims=True)
    cov = np.einsum("nki,nkj->nij", local, local) / kk
    smallest = np.linalg.eigvalsh(cov)[:, 0]
    return float(np.median(np.sqrt(np.maximum(smallest, 0.0))))


def default_eps(points, tree=None, floor=None, spacings=None, noises=None):
    """Mirror-support tolerance for a sampled, possibly noisy shape (normalized units).

    The largest of the floor of the dimension (`EPS_FLOOR`), a few median nearest-neighbour
    spacings (`EPS_SPACINGS`: on a sparse sampling mirror images fall between samples) and a
    few times the estimated noise (`EPS_NOISES` times `estimate_noise`: noisy points scatter
    their mirror images by about that much).

    Parameters
    ----------
    points : array, shape (n, 2) or (n, 3)
        Normalized shape units.
    tree : scipy.spatial.cKDTree, optional
        A tree of `points`, to reuse.
    floor, spacings, noises : float, optional
        The floor and the two factors instead of the module's (for studies of them,
        `benchmarks/study_eps.py`, and for the noise-free tolerance of the benchmark's
        association and compression, `symlib.bench_scoring.metric_eps`).

    Returns
    -------
    float
    """
    points = check_points(points)
    tree = cKDTree(points) if tree is None else tree
    dist, _ = tree.query(points, k=2, workers=-1)
    spacing = float(np.median(dist[:, 1]))
    floor = EPS_FLOOR[points.shape[1]] if floor is None else floor
    spacings = EPS_SPACINGS if spacings is None else spacings
    noises = EPS_NOISES if noises is None else noises
    noise = _noise(points, NOISE_NEIGHBORS, tree) if noises else 0.0  # 0: not needed
    return max(floor, spacings * spacing, noises * noise)
