"""Verification of rotations and translations on the shape, and their group completion.

The motion counterpart of `symlib.support` (reflections), used by `symlib.pipeline.detect`
through `symlib.kinds`. Each space of `symlib.motions` supplies what differs between rotations
and translations (its rigid motion, the fit of a motion to matched points, its powers and
products); what follows is shared.

As for reflections (`symlib.support`): each mode is refined on the shape (an ICP refit of the
rigid motion to the points its supported region maps onto, projected back onto the symmetry
type), then the support is the share of points whose image lands within `eps` of the shape and
the strength the share of the largest connected supported region (`largest_region` on the k-NN
graph). For a translation both t and -t are tried (each point's image under one of them lands on
the shape where the other's does not) and the support is their mean. The powers R^2, R^3 ... of
a verified rotation (until they come back within the near-identity angle), its roots (by theta / j)
and the multiples 2t, 3t ... of a verified translation (while they stay in the box) are
candidates too: a 72 degree rotation of a star implies the 144, 216 and 288 degree ones, and these
are separate symmetries; a 120 degree rotation of a hexagonal prism finds the axis on which the
60 degree one is then verified. So are the products R_a R_b of the strongest verified rotations
(`RotationSpace.products`): the prism's half-turn through two opposite face centres is neither a
power nor a root of another symmetry, only a product (a half-turn across the axis with a
rotation about it), which the prism's votes alone did not yield. Only motions at least
half as strong as the strongest are multiplied.
Duplicates (premetric below `merge`) are merged, the stronger kept.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree
from sklearn.cluster import DBSCAN

from symlib.extract import pairwise_geodesic
from symlib.regions import knn_graph, largest_region

#: DBSCAN radius in units of the kernel size (as `symlib.extract`).
DBSCAN_EPS = 0.5
#: Candidates whose embeddings are closer than this (normalized units: about 6 degrees at the
#: lever arm, or a centre 0.1 away) are one symmetry.
MERGE = 0.1
#: ICP refits at the final capture radius eps, after the shrinking ones (`_refine`).
EXTRA_REFITS = 3
#: Group completion: the powers of this many of the strongest verified motions are verified
#: (and, for rotations, their pairwise products).
MAX_CLOSED = 8
#: Group completion: products R_a R_b are formed of the strongest motions whose strength is at
#: least this share of the strongest one's.
PRODUCT_SHARE = 0.5


def extract_motions(space, particles, kernel_size, eps=None):
    """Cluster converged particles with DBSCAN on the premetric; centroids on the manifold.

    Parameters
    ----------
    space : RotationSpace or TranslationSpace
    particles : array, shape (p, D)
    kernel_size : float
    eps : float, optional
        DBSCAN radius (default ``DBSCAN_EPS * kernel_size``), normalized units.

    Returns
    -------
    centres : array, shape (m, D)
        Each cluster's members flipped to the side of its medoid (x and -x are one motion),
        averaged and projected onto the space; the largest cluster first.
    counts : array of int, shape (m,)
    """
    particles = np.asarray(particles, np.float32)
    eps = DBSCAN_EPS * kernel_size if eps is None else float(eps)
    dist = pairwise_geodesic(space, particles)
    labels = DBSCAN(eps=eps, min_samples=1, metric="precomputed").fit(dist).labels_
    centres, counts = [], []
    for lab in np.unique(labels):
        idx = np.flatnonzero(labels == lab)
        medoid = particles[idx[np.argmin(dist[np.ix_(idx, idx)].sum(axis=1))]]
        members = particles[idx]
        flip = np.sum((members - medoid) ** 2, 1) > np.sum((members + medoid) ** 2, 1)
        members = np.where(flip[:, None], -members, members)
        centres.append(np.asarray(space.project(members.mean(axis=0))))
        counts.append(len(idx))
    order = np.argsort(-np.asarray(counts), kind="stable")
    return np.asarray(centres, np.float64)[order], np.asarray(counts)[order]


def motion_density(x, votes, sigma, tree=None):
    """Kernel density of the votes at `x`: mean_i exp(-d(x, y_i)^2 / sigma^2), d the chord.

    The same quantity as `symlib.extract.vote_density`, by a k-d tree search around x and -x
    (votes beyond 4 sigma weigh less than e^-16): NumPy, so no compilation per batch size.

    Parameters
    ----------
    x : array, shape (m, D)
    votes : array, shape (n, D)
    sigma : float
    tree : scipy.spatial.cKDTree, optional
        Built on `votes`.

    Returns
    -------
    array, shape (m,)
    """
    votes = np.asarray(votes, np.float64)
    tree = cKDTree(votes) if tree is None else tree
    out = np.zeros(len(x))
    for i, xi in enumerate(np.asarray(x, np.float64)):
        near = np.union1d(tree.query_ball_point(xi, 4 * sigma),
                          tree.query_ball_point(-xi, 4 * sigma)).astype(int)
        y = votes[near]
        d2 = np.minimum(np.sum((y - xi) ** 2, axis=1), np.sum((y + xi) ** 2, axis=1))
        out[i] = np.exp(-d2 / sigma**2).sum()
    return out / len(votes)


@dataclass(frozen=True)
class _Verifier:
    """The shape, its k-d tree and k-NN graph, and the tolerance, shared by every candidate."""

    points: np.ndarray
    eps: float
    n_neighbors: int = 8
    tree: cKDTree = field(init=False, repr=False)
    neighbors: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        object.__setattr__(self, "tree", cKDTree(self.points))
        object.__setattr__(self, "neighbors", knn_graph(self.points, self.n_neighbors, self.tree))

    def matches(self, rot, shift, radius):
        """Distance of each point's image to the shape (inf beyond `radius`), and its match."""
        images = self.points @ rot.T + shift
        return self.tree.query(images, distance_upper_bound=np.nextafter(radius, np.inf))

    def region(self, mask):
        return largest_region(self.points, mask, n_neighbors=self.n_neighbors, tree=self.tree,
                              neighbors=self.neighbors)


def _refine(space, verifier, x, steps, min_share=0.0, max_move=0.1):
    """ICP on the shape: refit the motion to the matches of its largest supported region.

    The capture radius halves from ``eps 2^(steps - 1)`` down to `eps`, as
    `symlib.refit.refine_plane` does for reflections: a mode blurred by the kernel maps only part
    of the shape within eps.

    Returns None (rejected) when fewer than `min_share` of the points map within 2 eps before
    refining (a mode is within about a kernel size of its symmetry, so a genuine one maps its
    support that close, and most modes are scattered stragglers), or when the refit moves
    the motion farther than `max_move` in the premetric (normalized units): refinement polishes
    a mode, and a long slide ends at trivial near-identity motions that flat faces support (on a
    hexagonal prism, rotations by 15 degrees with support 0.4-0.55 and no votes around them).
    """
    dim = verifier.points.shape[1]
    start = np.asarray(x, np.float64)
    rot, shift = space.rigid(x)
    if np.mean(verifier.matches(rot, shift, 2 * verifier.eps)[0] <= 2 * verifier.eps) < min_share:
        return None
    # after the shrinking radii, a few more refits at eps itself: a 3D axis a few degrees off
    # needs them to converge
    for step in range(steps + EXTRA_REFITS):
        radius = verifier.eps * 2.0 ** max(0, steps - 1 - step)
        rot, shift = space.rigid(x)
        dist, idx = verifier.matches(rot, shift, radius)
        region = verifier.region(dist <= radius)
        if region.sum() <= dim:
            break
        new = space.refit(verifier.points[region], verifier.points[idx[region]], x)
        if new is None:
            break  # the refit slid towards the identity: keep the mode
        x = new
    x = np.asarray(x, np.float64)
    if min(np.linalg.norm(x - start), np.linalg.norm(x + start)) > max_move:
        return None
    return x


def _score(space, verifier, x):
    """Support, strength, support mask and region mask of a motion (normalized units)."""
    masks = [verifier.matches(rot, shift, verifier.eps)[0] <= verifier.eps
             for rot, shift in space.rigid_variants(x)]
    regions = [verifier.region(m) for m in masks]
    support = float(np.mean([m.mean() for m in masks]))
    region = max(regions, key=lambda r: r.sum())
    return support, float(region.mean()), np.logical_or.reduce(masks), region


def _same_motion(space, verifier, x, y, merge):
    """Whether x and y are one symmetry.

    Close in the premetric, or moving every point of the shape to within 2 eps of each other: on
    a coarse sampling eps is wide, and two rotations a few degrees apart about one axis both
    verify.
    """
    if min(np.linalg.norm(x - y), np.linalg.norm(x + y)) <= merge:
        return True
    ra, ta = space.rigid(x)
    pts = verifier.points
    gap = min(np.max(np.linalg.norm(pts @ (ra - rb).T + (ta - tb), axis=1))
              for rb, tb in space.rigid_variants(y))
    return gap <= 2 * verifier.eps


def verify_motions(space, points, candidates, densities, votes, kernel_size, eps, min_support,
                   refine_steps=4, merge=MERGE, close_group=True):
    """Refine, score, complete under powers, rank and deduplicate candidate motions.

    Parameters
    ----------
    space : RotationSpace or TranslationSpace
    points : array, shape (n, dim)
        The normalized shape.
    candidates : array, shape (m, D)
        Embedded candidates (e.g. `extract_motions`' centres), in order of preference.
    densities : array, shape (m,)
        Vote density at each candidate (kept as `Symmetry.density`, breaks ties).
    votes : array, shape (v, D)
        For the density of the candidates the group completion adds.
    kernel_size : float
    eps : float
        Support tolerance, normalized units.
    min_support : float
        Keep a motion when its largest connected supported region holds at least this share.
    refine_steps : int
        ICP refits before scoring (`_refine`).
    merge : float
        Candidates closer than this in the premetric are one symmetry.
    close_group : bool
        Also verify the powers of every kept motion (module docstring).

    Returns
    -------
    list of tuple
        ``(x (D,), support, strength, density, support_mask, region_mask)``, strongest first.
    """
    verifier = _Verifier(np.asarray(points, np.float64), float(eps))
    kept = []

    def near_kept(x):
        # the premetric in NumPy: a jitted call would recompile for every number of motions
        return [i for i, f in enumerate(kept)
                if min(np.linalg.norm(x - f[0]), np.linalg.norm(x + f[0])) <= merge]

    def consider(batch, dens, skip_near=True):
        for x, density in zip(batch, dens, strict=True):
            # a mode within `merge` of a verified motion would refine onto it: skip it. A power
            # or product is not skipped: it is exact where its factors are, and may land beside
            # a weaker refit of the same symmetry from a mode that ICP left a little off
            if skip_near and near_kept(x):
                continue
            x = _refine(space, verifier, x, refine_steps, min_support)
            if x is None:
                continue
            near = near_kept(x)
            if near and skip_near:
                continue
            support, strength, mask, region = _score(space, verifier, x)
            if strength < min_support or any(kept[i][2] >= strength for i in near):
                continue
            for i in sorted(near, reverse=True):  # the stronger refit replaces the weaker ones
                del kept[i]
            kept.append((x, support, strength, float(density), mask, region))

    consider(np.asarray(candidates, np.float64), densities)
    closed = 0
    # two rounds: a root found in the first (60 degrees from 120) has powers of its own
    for _ in range(2 if close_group else 0):
        # the strongest few only: on a flat-faced solid dozens of weak near-identity motions
        # pass, and each would add up to 23 powers
        strongest = sorted(kept[closed:], key=lambda f: -f[2])[:MAX_CLOSED]
        closed = len(kept)
        if not strongest:
            break
        extra = np.concatenate([space.powers(f[0]) for f in strongest])
        # products of strong motions only: weak partial rotations about scattered centres
        # compose into dozens more of them
        strong = [f[0] for f in strongest if f[2] >= PRODUCT_SHARE * strongest[0][2]]
        if len(strong) > 1:
            extra = np.concatenate([extra, space.products(strong)])
        if len(extra):
            consider(extra, motion_density(extra, votes, kernel_size), skip_near=False)
    kept.sort(key=lambda f: (-f[2], -f[1], -f[3]))
    out = []
    for f in kept:
        if not any(_same_motion(space, verifier, f[0], o[0], merge) for o in out):
            out.append(f)
    return out
