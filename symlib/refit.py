"""The refit of a candidate plane on the shape, before verification measures its region.

A mode of the votes is a few degrees off the plane it stands for. `refine_planes` (and
`refine_plane` for one plane) moves it onto the shape, in the spirit of Mitra et al.'s ICP step:
capture the points whose mirror image lands within a radius of the shape, pair each with the
point nearest its image, refit, and shrink the radius. The refit is the point-to-point fit of
the pairs, or in 3D the point-to-plane step that moves each image onto the surface's tangent
plane at its partner (`tangent_residuals`). `default_refit` chooses which for
`symlib.support.verify_planes` (`REFIT`, `REFINE_REPEATS`, `NOISY_REFIT`, `PART_REFIT`). Lengths
are in the units of `points`.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from symlib.planes import mirror_normal
from symlib.regions import knn_graph, largest_region, largest_regions, nearest_within, part_regions
from symlib.symmetry import reflect_many
from symlib.tolerance import EPS_FLOOR

#: Refits after which `symlib.support.verify_planes` drops candidates below its threshold
#: (see `refine_planes`' ``floor``).
PRUNE_STEPS = 1
#: `symlib.support.verify_planes`' extra refits at 2 eps and eps (`refine_planes`' ``repeats``), by
#: dimension: in 3D a mode of the votes (kernel 0.08) is often 5-10 degrees off a small part's
#: plane, and the halving schedule alone leaves it outside the strict 5 degrees. The count was
#: chosen on the 3D benchmark's shapes (results/README.md, "The tangent refit"); each repeat costs
#: about half a second on the 5000-point library table (two nearest-neighbour queries per
#: candidate).
REFINE_REPEATS = {2: 0, 3: 4}
#: `symlib.support.verify_planes`' refit, by dimension (`refine_planes`' ``surface_normals``):
#: "tangent" moves each mirror image onto the tangent plane of the surface at its partner
#: (point-to-plane), "pairs" swaps the pairs themselves (point-to-point, Mitra et al. 2006). 2D
#: keeps "pairs": on the tuning font the tangent refit kept more lines at lower precision
#: (results/README.md).
REFIT = {2: "pairs", 3: "tangent"}
#: The refit and its repeats on a shape of separate parts (`symlib.regions.shape_parts`), by
#: dimension where they differ from `REFIT` and `REFINE_REPEATS`. In 2D a letter of a pair is
#: small next to the normalized shape, so its modes are as far off, relative to it, as a 3D
#: box's: at 3% noise the pairs' refit left the axes of composite letters_0 and letters_1 1-6
#: degrees and up to 0.07 off, outside the strict tolerance, and the tangent refit with two
#: repeats brings them in (results/README.md, "Judging each part on its own").
PART_REFIT = {2: ("tangent", 2)}
#: The refit and its repeats, by dimension, where the tolerance is set by the noise: when the
#: verification's `eps` is at least the factor times the dimension's clean floor
#: (`symlib.tolerance.EPS_FLOOR`; `default_eps` grows with the estimated noise). In 2D the
#: tangent refit with two repeats raised F1 on the tuning font at 3% and 5% noise but lowered it
#: clean, where "pairs" stays (results/README.md, "The refit under noise"). The factor 1.3 lies
#: between the tuning font's largest `default_eps` at 1% noise (1.14 floors) and its smallest at
#: 3% (1.46). Mitra's baselines share the verification, and it raised their F1 under noise more
#: than Langevin's. A sparse clean sampling, whose `default_eps` is set by the spacing, is refit
#: this way too.
NOISY_REFIT = {2: (1.3, "tangent", 2)}
#: Neighbours of the PCA surface normals that the tangent refit uses
#: (`symlib.shapes.estimate_normals`): about three sample spacings on a surface, so that noise of a
#: spacing's size along the normals tilts them little (on the 3D benchmark at 3% noise, F1 0.48 with
#: 10 neighbours, 0.55 with 30).
REFIT_NORMAL_NEIGHBORS = 30


def default_refit(dim, eps, has_parts):
    """The refit and its extra repeats that `symlib.support.verify_planes` uses by default.

    `REFIT` and `REFINE_REPEATS` of the dimension; `NOISY_REFIT`'s where `eps` (normalized
    units) is at least its factor times `symlib.tolerance.EPS_FLOOR`; `PART_REFIT`'s on a shape
    of separate parts (`has_parts`), which takes precedence.

    Returns
    -------
    refit : {"tangent", "pairs"}
    repeats : int
    """
    refit, repeats = REFIT.get(dim, "pairs"), REFINE_REPEATS.get(dim, 0)
    noisy = NOISY_REFIT.get(dim)
    if noisy is not None and eps >= noisy[0] * EPS_FLOOR[dim]:
        refit, repeats = noisy[1:]
    if has_parts:
        refit, repeats = PART_REFIT.get(dim, (refit, repeats))
    return refit, repeats


def refine_plane(points, normal, offset, eps, steps=3, n_neighbors=8, tree=None, neighbors=None):
    """Refine a candidate plane on the shape, in the spirit of Mitra et al.'s ICP step.

    Each step pairs every point p of the largest region supported within a capture radius
    (``eps * 2 ** (steps - 1 - step)``, halving down to `eps`) with the point q nearest its
    mirror image, and refits the plane to the pairs (`symlib.planes.fit_plane`): the normal is
    the leading eigenvector of sum (p - q)(p - q)^T over pairs at least `eps` apart (pairs
    straddling the plane closely give no stable direction), the offset the mean of
    n @ (p + q) / 2. A mode of the votes is blurred by the bandwidth; this moves it onto the
    symmetry the shape supports. `refine_planes` does the same for many planes at once.

    Parameters
    ----------
    points : array, shape (n, d)
        Normalized shape units.
    normal : array, shape (d,)
    offset : float
        Normalized shape units.
    eps : float
        Mirror-support tolerance, normalized shape units.
    steps : int
        Number of refits (0 returns the plane unchanged).
    n_neighbors : int
        For the region growing (`largest_region`).
    tree : scipy.spatial.cKDTree, optional
        Built on `points`.
    neighbors : array of int, optional
        `knn_graph` of the points (default: built with `n_neighbors`).

    Returns
    -------
    normal : array, shape (d,)
        Unit normal, oriented like the input normal.
    offset : float
    """
    tree = cKDTree(points) if tree is None else tree
    neighbors = knn_graph(points, n_neighbors, tree) if neighbors is None else neighbors
    normal = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    offset = float(offset)
    for step in range(steps):
        # A capture radius shrinking to eps: a blurred mode (a degree off, say) matches only
        # part of a long symmetric shape within eps, and fitting that part alone stays put.
        radius = eps * 2.0 ** (steps - 1 - step)
        images = points - 2.0 * (points @ normal - offset)[:, None] * normal
        dist, idx = nearest_within(tree, images, radius)
        region = largest_region(points, dist <= radius, neighbors=neighbors)
        p, q = points[region], points[idx[region]]
        new = mirror_normal(p, q, normal, eps)
        if new is None:  # too few pairs to set a direction: the plane stays
            break
        normal, offset = new, float(np.mean((p + q) @ new) / 2.0)
    return normal, offset


def refine_planes(points, normals, offsets, eps, steps=3, tree=None, neighbors=None,
                  n_neighbors=8, floor=None, floor_steps=PRUNE_STEPS, repeats=0,
                  surface_normals=None, parts=None):
    """`refine_plane` for many candidate planes at once (the same refits, batched).

    With `surface_normals`, each refit is instead a Gauss-Newton step on the point-to-plane
    residuals ((T(p) - q) . m_q, m_q the surface normal at the partner q; Chen and Medioni
    1992 for registration): the plane that moves each captured point's mirror image onto the
    tangent plane of the surface at its partner. Why: where the plane swaps two parallel flat
    faces (a thin slab's sides, a box's opposite faces), the nearest point to the image of p
    under a plane tilted by a small angle lies straight across, and the pairs' closed-form fit
    returns the same tilt: the point-to-point refit cannot correct a tilt there and drifts (on
    the library table's top, from the exact plane to 3.7 degrees off in eight refits). The
    residual along m_q measures that tilt, so the tangent refit corrects it.

    Parameters
    ----------
    points : array, shape (n, d)
        Normalized shape units.
    normals : array, shape (m, d)
    offsets : array, shape (m,)
    eps, steps, tree, neighbors, n_neighbors
        As in `refine_plane`.
    floor : float, optional
        After each of the first `floor_steps` refits, stop refining the candidates whose
        largest region at that step's capture radius (with `parts`, the region the refit
        follows) holds less than this share of the points.
    floor_steps : int
    repeats : int
        After the `steps` refits (capture radii 2^(steps-1) eps down to eps), refit this many
        times more at 2 eps and then eps: a mode several degrees off a plane of a small part
        (a box in a posed assembly) is still moving after the halving schedule
        (`REFINE_REPEATS`).
    surface_normals : array, shape (n, d), optional
        Unit normals of the surface at the points (their sign does not matter), for the
        tangent refit; None refits the pairs.
    parts : (labels (n,), shares (p,)), optional
        The shape's separate parts (`symlib.regions.shape_parts`). Each refit then fits the
        pairs of the candidate's largest region in the part where that region holds the
        largest share of the part, not of the whole shape: a plane of a small box holds a
        larger region by chance across a big box's flat face than on its own box, and
        following that region pulls it off its box. A candidate with no region in any part
        follows its largest region.

    Returns
    -------
    normals : array, shape (m, d)
    offsets : array, shape (m,)
    alive : array of bool, shape (m,)
        Only when `floor` is given: the candidates that were not dropped.

    Notes
    -----
    The floor is a heuristic, not a bound. A plane's supported share can only shrink as the
    radius shrinks, so a candidate below the floor at the first radius (8 eps) would need the
    later refits to move it far to reach the floor at eps; `symlib.support.verify_planes` passes
    the least share that can pass its test as the floor, after the first refit only
    (`PRUNE_STEPS`): there it saves much of the refinement without changing a detection, while a
    floor after the second refit (4 eps) already drops true partial planes that are still moving
    into place.
    """
    points = np.asarray(points, dtype=float)
    n, dim = points.shape
    tree = cKDTree(points) if tree is None else tree
    neighbors = knn_graph(points, n_neighbors, tree) if neighbors is None else neighbors
    normals = np.asarray(normals, dtype=float).reshape(-1, dim)
    normals = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    offsets = np.asarray(offsets, dtype=float).reshape(-1).copy()
    active = np.ones(len(normals), dtype=bool)
    alive = np.ones(len(normals), dtype=bool)
    radii = [2.0 ** (steps - 1 - step) for step in range(steps)]
    radii += [2.0, 1.0] * int(repeats) if steps else []
    for step, scale in enumerate(radii):
        if not active.any():
            break
        radius = eps * scale
        act = np.flatnonzero(active)
        images = reflect_many(points, normals[act], offsets[act])
        dist, idx = nearest_within(tree, images, radius)
        if parts is not None and len(parts[1]):
            region = _relative_largest(*part_regions(dist <= radius, neighbors, parts[0],
                                                     len(parts[1])), parts[1])
        else:
            region = largest_regions(dist <= radius, neighbors)
        if floor is not None and step < floor_steps:
            weak = region.mean(axis=1) < floor
            alive[act[weak]] = False
            active[act[weak]] = False
            keep = ~weak
            act, dist, idx, region = act[keep], dist[keep], idx[keep], region[keep]
        partner_idx = np.where(region, idx, 0)
        if surface_normals is None:
            new, new_offsets, enough = _pairs_step(points, points[partner_idx], region,
                                                   normals[act], eps)
        else:
            new, new_offsets, enough = _tangent_step(points, points[partner_idx],
                                                     surface_normals[partner_idx], region,
                                                     normals[act], offsets[act])
        upd = act[enough]
        normals[upd] = new[enough]
        offsets[upd] = new_offsets[enough]
        active[act[~enough]] = False
    if floor is not None:
        return normals, offsets, alive
    return normals, offsets


def _relative_largest(largest, in_parts, shares):
    """Per mask, its largest region in the part where that region is the largest share of it.

    `largest` (m, n) and `in_parts` (p, m, n) are `symlib.regions.part_regions` of the masks,
    and `shares` (p,) the parts' shares of the points; a mask with no region in any part keeps
    its largest region.
    """
    relative = in_parts.sum(axis=2) / np.asarray(shares)[:, None]  # (p, m)
    chosen = in_parts[relative.argmax(axis=0), np.arange(largest.shape[0])]
    return np.where(chosen.any(axis=1)[:, None], chosen, largest)


def _pairs_step(points, partner, region, normals, eps):
    """One point-to-point refit of many planes: `symlib.planes.fit_plane` of each one's pairs.

    Returns the new normals (a, d) and offsets (a,), and which planes had at least d pairs
    `eps` apart to set a direction (the others are not to be updated).
    """
    dim = points.shape[1]
    diff = points[None] - partner
    wide = region & (np.linalg.norm(diff, axis=-1) >= eps)
    enough = wide.sum(axis=1) >= dim
    scatter = np.einsum("an,ani,anj->aij", wide.astype(float), diff, diff)
    _, vectors = np.linalg.eigh(np.where(enough[:, None, None], scatter, np.eye(dim)))
    new = vectors[:, :, -1]
    new = np.where((np.sum(new * normals, axis=1) >= 0)[:, None], new, -new)
    mid = np.einsum("and,ad->an", points[None] + partner, new) / 2.0
    count = np.maximum(region.sum(axis=1), 1)
    return new, np.sum(np.where(region, mid, 0.0), axis=1) / count, enough


def tangent_residuals(points, partner, partner_normals, normals, offsets):
    """Point-to-plane residuals of many planes and their derivatives in the plane's parameters.

    For the plane {x : n . x = o} with reflection T(p) = p - 2 (n . p - o) n, the residual of a
    pair (p, q) is r = (T(p) - q) . m, with m the surface normal at q: how far the mirror image
    of p lies off the tangent plane of the surface at q. Its derivatives are
    dr/dn = -2 ((n . m) p + (n . p - o) m), projected onto the directions orthogonal to n (a
    unit normal moves only there), and dr/do = 2 (n . m).

    Parameters
    ----------
    points, partner, partner_normals : array, shape (a, n, d) or (n, d)
        p, q and m for every plane's pairs (or the same for all).
    normals : array, shape (a, d)
    offsets : array, shape (a,)

    Returns
    -------
    residuals : array, shape (a, n)
    jacobian : array, shape (a, n, d + 1)
        Derivatives in (n, o): the first d columns in n (tangent to the unit sphere), the last
        in o.
    """
    points = np.broadcast_to(points, np.shape(partner))
    side = np.einsum("and,ad->an", points, normals) - offsets[:, None]  # n . p - o
    images = points - 2.0 * side[..., None] * normals[:, None, :]
    residuals = np.einsum("and,and->an", images - partner, partner_normals)
    facing = np.einsum("ad,and->an", normals, partner_normals)  # n . m
    d_normal = -2.0 * (facing[..., None] * points + side[..., None] * partner_normals)
    d_normal -= np.einsum("and,ad->an", d_normal, normals)[..., None] * normals[:, None, :]
    return residuals, np.concatenate([d_normal, 2.0 * facing[..., None]], axis=-1)


def _tangent_step(points, partner, partner_normals, region, normals, offsets):
    """One Gauss-Newton step of many planes on their captured pairs' `tangent_residuals`.

    Solves the least-squares step (dn, do) of the linearized residuals over each plane's region
    (dn orthogonal to n: the normal equations get n n^T added, scaled to the system, so the
    step has no component along n), then n <- (n + dn) / |n + dn|, o <- o + do.

    Returns the new normals (a, d) and offsets (a,), and which planes had at least d + 1 pairs
    (the others are not to be updated).
    """
    dim = points.shape[1]
    residuals, jac = tangent_residuals(points, partner, partner_normals, normals, offsets)
    weighted = jac * region[..., None]
    system = np.matmul(weighted.transpose(0, 2, 1), jac)  # (a, d + 1, d + 1)
    rhs = -np.einsum("ani,an->ai", weighted, residuals)
    scale = np.trace(system, axis1=1, axis2=2)[:, None, None] / (dim + 1)
    pin = np.zeros_like(system)
    pin[:, :dim, :dim] = normals[:, :, None] * normals[:, None, :]
    # a tiny ridge keeps a system solvable where the pairs leave a direction free
    system = system + scale * (pin + 1e-6 * np.eye(dim + 1))
    enough = (region.sum(axis=1) >= dim + 1) & (scale[:, 0, 0] > 0)
    system = np.where(enough[:, None, None], system, np.eye(dim + 1))
    step = np.linalg.solve(system, np.where(enough[:, None], rhs, 0.0)[..., None])[..., 0]
    new = normals + step[:, :dim]
    new /= np.linalg.norm(new, axis=1, keepdims=True)
    return new, offsets + step[:, dim], enough
