"""Checks of chapters 4-6: the Riemannian field, annealed Langevin, support, 3D detection."""

from __future__ import annotations

import numpy as np

from symlib import langevin as _langevin
from symlib import space as _space
from symlib.exercises._common import (
    _call,
    _compare,
    _each,
    _letter_like,
    _planes_with_axis,
    _random_votes,
    _unit_rows,
    _verdict,
)


def check_field(fn, n_cases=40, seed=0, atol=2e-4):
    """Check the Riemannian field g_sigma at one point against `symlib.langevin.field`.

    Parameters
    ----------
    fn : callable
        ``fn(x (2,), votes (n, 2), sigma, k) -> (2,)``: with d_i, grad_i from
        ``symlib.space.geodesic_and_grad(x, votes, k)``,
        g = -sum_i w_i d_i grad_i / |grad_i|^2, w = softmax(-d^2 / sigma^2) (paper Section 3.3).
    n_cases : int
        Random points, each against 200 random votes of the 2D reflection space, k = 0.3 and 0.5,
        sigma from 0.03 to 0.3.
    """
    rng = np.random.default_rng(seed)
    for k in (0.3, 0.5):
        space = _space.ReflectionSpace(2, k)
        votes = _random_votes(rng, 200, k)
        x = _random_votes(rng, n_cases, k)
        sigma = float(rng.uniform(0.03, 0.3))
        got = np.stack([np.asarray(g, dtype=float).reshape(-1)
                        for g in _each(fn, "Field", (x,), votes, sigma, k)])
        expected = np.asarray(_langevin.field(space, x, votes, sigma))
        _compare("Field", got, expected, {"x": x, "sigma": sigma, "k": k}, atol, 1e-3,
                 "Weights are softmax(-d^2 / sigma^2) over the votes (subtract the largest logit); "
                 "each vote contributes -d grad / |grad|^2, the move that would reach it.")
    return _verdict("Field", 2 * n_cases)


def check_mirror_support(fn, n_cases=12, seed=0):
    """Check the mirror support of a plane against `symlib.support.mirror_support`.

    Parameters
    ----------
    fn : callable
        ``fn(points (n, d), normal (d,), offset, eps) -> bool array (n,)``: True where the
        reflection x - 2 (n.x - offset) n of a point lies within eps of some point of the shape.
    n_cases : int
        Random planes (the mirror axis among them) on a random half-mirrored 2D set.
    """
    from symlib.support import mirror_support

    rng = np.random.default_rng(seed)
    pts = _letter_like(rng)
    for normal, offset in _planes_with_axis(rng, n_cases, 0):
        eps = float(rng.uniform(0.01, 0.05))
        got = np.asarray(_call(fn, "Mirror support", pts, normal, offset, eps)).astype(bool)
        expected = mirror_support(pts, normal, offset, eps)
        # as 0 / 1, compared exactly, one case per point
        _compare("Mirror support", got, expected,
                 {"point": pts, "normal": normal, "offset": offset, "eps": eps}, 0.0, 0.0,
                 "Return one bool per point: reflect every point, then ask a k-d tree for its "
                 "nearest neighbour's distance.")
    return _verdict("Mirror support", n_cases)


# --- second edition: exercises that need the idea, not its transcription -------------------
def _plane_point(normal, offset, k):
    """The point T = n (k + o) of the reflection space for the plane n.x = o, with o >= 0."""
    normal = np.asarray(normal, dtype=float)
    if offset < 0:
        normal, offset = -normal, -offset
    return normal * (k + offset)


def check_share_on_planes(fn, n_cases=12, seed=0):
    """Check the share of particles that sit on given planes, in the 2D reflection space.

    The expected value is computed here, independently: each plane (n, o) is the point
    T = n (k + o) after flipping to o >= 0, and a particle is on it when its premetric distance
    (``symlib.space.ReflectionSpace(2, k).geodesic``) to T is below `tol` - so a particle at -T
    across the seam counts for a plane through the centre.

    Parameters
    ----------
    fn : callable
        ``fn(particles (p, 2), planes [(normal (2,), offset), ...], k, tol) -> float``.
    n_cases : int
        Random cases: 3 planes (one through the centre, one with a negative offset), 40
        particles near T, near -T or anywhere, k = 0.3 or 0.5, tol = 0.03.
    """
    rng = np.random.default_rng(seed)
    got, expected, shown = [], [], []
    for case in range(n_cases):
        k, tol = (0.3, 0.5)[case % 2], 0.03
        normals = _unit_rows(rng, 3, 2)
        offsets = np.array([0.0, -rng.uniform(0.1, 0.6), rng.uniform(0.1, 0.6)])
        planes = [(n, float(o)) for n, o in zip(normals, offsets, strict=True)]
        centres = np.array([_plane_point(n, o, k) for n, o in planes])
        which = rng.integers(0, 3, 40)
        particles = centres[which] + rng.normal(0, 0.005, (40, 2))
        particles[:10] = -centres[0] + rng.normal(0, 0.005, (10, 2))  # across the seam
        particles[30:] = _random_votes(rng, 10, k)
        space = _space.ReflectionSpace(2, k)
        d = np.asarray(space.geodesic(particles[:, None].astype(np.float32),
                                      centres[None].astype(np.float32)))
        expected.append(float((d.min(axis=1) < tol).mean()))
        got.append(float(_call(fn, "Share on planes", particles, planes, k, tol)))
        shown.append(offsets)
    _compare("Share on planes", np.array(got), np.array(expected),
             {"offsets": np.array(shown)}, 1e-6, 0,
             "A plane with a negative offset is the same plane as (-n, -o): flip it before "
             "T = n (k + o). Measure with the premetric, not |x - T|: for a plane through the "
             "centre, T lies on the seam and a particle at -T is on the same plane.")
    return _verdict("Share on planes", n_cases)


def _components(points, mask, n_neighbors):
    """Connected parts of `mask` on the undirected k-nearest-neighbour graph (independent)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    n = len(points)
    _, nbr = cKDTree(points).query(points, k=n_neighbors + 1)
    rows = np.repeat(np.arange(n), n_neighbors + 1)
    cols = nbr.reshape(-1)
    keep = mask[rows] & mask[cols]
    graph = coo_matrix((np.ones(keep.sum()), (rows[keep], cols[keep])), shape=(n, n))
    _, labels = connected_components(graph, directed=True, connection="weak")
    labels = np.where(mask, labels, -1)
    sizes = np.bincount(labels[mask]) if mask.any() else np.zeros(0, int)
    return labels, sizes


def check_largest_region(fn, n_cases=8, seed=0):
    """Check the largest connected supported region against `symlib.regions.largest_region`.

    Parameters
    ----------
    fn : callable
        ``fn(points (n, 2), mask (n,) bool, n_neighbors) -> (n,) bool``: two supported points
        are connected when one is among the other's `n_neighbors` nearest neighbours *among all
        the points*; return the largest connected set of supported points.
    n_cases : int
        Random letter-like shapes, masks made of a few bands (so that they fall apart into
        pieces), n_neighbors 4 to 8; cases whose largest piece is not unique are redrawn.
    """
    from symlib.regions import largest_region

    rng = np.random.default_rng(seed)
    done = 0
    while done < n_cases:
        points = _letter_like(rng, 300)
        n_neighbors = int(rng.integers(4, 9))
        mask = np.zeros(len(points), bool)
        for _ in range(3):
            axis, lo = rng.integers(0, 2), rng.uniform(-1, 0.6)
            mask |= (points[:, axis] > lo) & (points[:, axis] < lo + rng.uniform(0.1, 0.4))
        _, sizes = _components(points, mask, n_neighbors)
        if len(sizes) < 2 or np.sort(sizes)[-1] == np.sort(sizes)[-2]:
            continue
        expected = largest_region(points, mask, n_neighbors)
        got = np.asarray(_call(fn, "Largest region", points, mask.copy(), n_neighbors), bool)
        if got.shape != expected.shape:
            raise AssertionError(f"Largest region: expected a boolean array of shape "
                                 f"{expected.shape}, got {got.shape}.")
        if not np.array_equal(got, expected):
            hint = ("Your region contains points outside the mask: keep supported points only."
                    if (got & ~mask).any() else
                    "Take the neighbours among all the points (not only the supported ones), "
                    "then keep the edges whose two ends are supported, and treat an edge as "
                    "going both ways (scipy.sparse.csgraph.connected_components, "
                    "connection='weak').")
            raise AssertionError(
                f"Largest region: on a case with n_neighbors={n_neighbors}, {mask.sum()} "
                f"supported points in {len(sizes)} pieces, expected a region of "
                f"{expected.sum()} points, got {got.sum()} ({(got != expected).sum()} points "
                f"differ). {hint}")
        done += 1
    return _verdict("Largest region", n_cases)


def check_plane_patch(fn, n_cases=20, seed=0):
    """Check the polygon where a plane cuts a box against `symlib.viz3d.plane_patch`.

    Parameters
    ----------
    fn : callable
        ``fn(normal (3,) unit, offset, lo (3,), hi (3,)) -> (m, 3)``: the vertices of the convex
        polygon plane-inside-box, in cyclic order (m = 0 rows when the plane misses the box).
    n_cases : int
        Random unit normals and boxes; planes through a random point of the box, plus one
        that misses it.

    The vertices must lie on the plane and in the box, their number must match, and the area of
    the polygon they trace (in the order given) must match the library's.
    """
    from symlib.viz3d import plane_patch, polygon_area

    rng = np.random.default_rng(seed)
    for case in range(n_cases + 1):
        lo = rng.uniform(-1, 0, 3)
        hi = lo + rng.uniform(0.3, 2, 3)
        normal = _unit_rows(rng, 1, 3)[0]
        offset = float(normal @ rng.uniform(lo, hi)) if case < n_cases else 10.0
        expected = plane_patch(normal, offset, lo, hi)
        got = np.asarray(_call(fn, "Plane patch", normal, offset, lo, hi), dtype=float)
        got = got.reshape(-1, 3) if got.size else np.zeros((0, 3))
        where = (f"normal={np.array2string(normal, precision=3)}, offset={offset:.3f}, "
                 f"lo={np.array2string(lo, precision=3)}, hi={np.array2string(hi, precision=3)}")
        if len(got) != len(expected):
            raise AssertionError(
                f"Plane patch: at {where} expected {len(expected)} vertices, got {len(got)}. "
                "The vertices are where the plane crosses the box's 12 edges: for each edge "
                "whose two corners lie on opposite sides (signs of normal . x - offset), "
                "interpolate linearly; drop duplicates where it passes through a corner.")
        if not len(got):
            continue
        if not (np.allclose(got @ normal, offset, atol=1e-6)
                and np.all((got >= lo - 1e-6) & (got <= hi + 1e-6))):
            raise AssertionError(f"Plane patch: at {where} some vertices are off the plane or "
                                 "outside the box.")
        if not np.isclose(polygon_area(got), polygon_area(expected), rtol=1e-6, atol=1e-9):
            raise AssertionError(
                f"Plane patch: at {where} the right vertices, but in an order that traces a "
                f"polygon of area {polygon_area(got):.4f} instead of "
                f"{polygon_area(expected):.4f}. Sort them by their angle around their centre, "
                "measured in two directions that span the plane.")
    return _verdict("Plane patch", n_cases + 1)


def check_pair_normals(fn, n_cases=60, seed=0):
    """Check the normal test of a point pair (Mitra et al. 2006), computed independently.

    Parameters
    ----------
    fn : callable
        ``fn(p (3,), q (3,), normal_p (3,), normal_q (3,), max_angle) -> bool``: the pair's
        plane is the one that maps p onto q (unit normal (q - p) / |q - p|); True when the
        mirror image of the direction normal_p in it is within `max_angle` degrees of normal_q
        or of -normal_q.
    n_cases : int
        Mirror pairs of random planes with mirrored normals, slightly or strongly perturbed
        (about half pass at 20 degrees).
    """
    rng = np.random.default_rng(seed)
    got, expected = [], []
    cases = {"p": [], "q": [], "normal_p": [], "normal_q": []}
    for case in range(n_cases):
        plane = _unit_rows(rng, 1, 3)[0]
        offset = rng.uniform(-0.5, 0.5)
        p = rng.uniform(-1, 1, 3)
        q = p - 2.0 * (p @ plane - offset) * plane
        normal_p = _unit_rows(rng, 1, 3)[0]
        normal_q = normal_p - 2.0 * (normal_p @ plane) * plane
        normal_q = normal_q * (-1.0 if case % 3 == 0 else 1.0)  # unoriented normals
        normal_q = normal_q + rng.normal(0, (0.05, 0.2, 0.6)[case % 3 - 1], 3)
        normal_q /= np.linalg.norm(normal_q)
        unit = (q - p) / np.linalg.norm(q - p)
        mirrored = normal_p - 2.0 * (normal_p @ unit) * unit
        expected.append(abs(mirrored @ normal_q) >= np.cos(np.radians(20.0)))
        got.append(bool(_call(fn, "Pair normals", p, q, normal_p, normal_q, 20.0)))
        for name, value in zip(cases, (p, q, normal_p, normal_q), strict=True):
            cases[name].append(value)
    _compare("Pair normals", np.array(got, float), np.array(expected, float),
             {name: np.array(v) for name, v in cases.items()}, 0.5, 0,
             "The plane of the pair has the unit normal (q - p) / |q - p|; reflect normal_p as a "
             "direction (no offset), then compare |cos| with cos(max_angle), since normals may "
             "point either way.")
    return _verdict("Pair normals", n_cases)


def check_plane_to_input(fn, n_cases=30, seed=0):
    """Check the map of a plane from normalized to input units against `Normalization`.

    Parameters
    ----------
    fn : callable
        ``fn(normal (d,) unit, offset, center (d,), scale) -> (normal (d,), offset)`` for the
        normalization x_norm = (x - center) / scale: the same plane in input units, unit normal.
    n_cases : int
        Random 2D and 3D planes, centres and scales from 0.01 to 100.
    """
    from symlib.shapes import Normalization

    rng = np.random.default_rng(seed)
    got, expected, inputs = [], [], {"offset": [], "scale": []}
    for case in range(n_cases):
        d = 2 + case % 2
        normal = _unit_rows(rng, 1, d)[0]
        offset = float(rng.uniform(-1, 1))
        center = rng.uniform(-50, 50, d)
        scale = float(10.0 ** rng.uniform(-2, 2))
        n_in, o_in = Normalization(center=center, scale=scale).plane_to_input(normal, offset)
        g_n, g_o = _call(fn, "Plane to input", normal, offset, center, scale)
        g_n = np.asarray(g_n, dtype=float).reshape(-1)
        if g_n.shape == (d,) and g_n @ n_in < 0:  # the same plane written as (-n, -o)
            g_n, g_o = -g_n, -g_o
        got.append(np.append(np.pad(g_n, (0, 3 - len(g_n))), g_o))
        expected.append(np.append(np.pad(n_in, (0, 3 - d)), o_in))
        inputs["offset"].append(offset)
        inputs["scale"].append(scale)
    _compare("Plane to input", np.array(got), np.array(expected),
             {k: np.array(v) for k, v in inputs.items()}, 1e-6, 1e-6,
             "Substitute x_norm = (x - center) / scale into normal . x_norm = offset: the normal "
             "keeps its direction, and the offset is scaled and then shifted by normal . center.")
    return _verdict("Plane to input", n_cases)
