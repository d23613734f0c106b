"""Checks of chapters 7-9: evaluation measures, other symmetry types, applications."""

from __future__ import annotations

import numpy as np

from symlib.exercises._common import (
    _call,
    _compare,
    _each,
    _letter_like,
    _planes_with_axis,
    _random_pairs,
    _random_planes,
    _unit_rows,
    _verdict,
)
from symlib.symmetry import reflect_points


def check_association(fn, n_trials=4, seed=0, atol=2e-3):
    """Check an association score against `symlib.association_score.association` (Section 4.6).

    Parameters
    ----------
    fn : callable
        ``fn(points (n, d), planes list of (normal, offset), eps) -> float``: for each plane the
        share f_j of points whose mirror image lies within eps of a point *other than itself*;
        then the area under S(tau) = share of planes with f_j > tau, tau in [0, 1] (0 for no
        planes).
    n_trials : int
    atol : float
        The library integrates S on a grid of 1001 values of tau.
    """
    from symlib.association_score import association

    rng = np.random.default_rng(seed)
    for trial in range(n_trials):
        pts = _letter_like(rng)
        planes = _planes_with_axis(rng, 1 + trial, 0)
        eps = float(rng.uniform(0.01, 0.05))
        got = float(_call(fn, "Association", pts, planes, eps))
        expected = association(pts, planes, eps)
        _compare("Association", np.array([got]), np.array([expected]),
                 {"eps": eps, "planes": len(planes)}, atol, 0.0,
                 "A point on the plane maps onto itself: query the two nearest neighbours and "
                 "skip the point itself. The area under the survival curve is about the mean "
                 "of the fractions.")
    return _verdict("Association", n_trials)


def check_greedy_matching(fn, n_trials=20, seed=0):
    """Check greedy one-to-one matching (precision and recall) against `symlib.metrics`.

    Parameters
    ----------
    fn : callable
        ``fn(pred (m, d + 1), gt (g, d + 1), max_angle, max_offset) -> (precision, recall)``:
        rows ``[*unit_normal, offset]``; predictions in order, each matched to the unmatched
        ground-truth plane of least cost angle / max_angle + offset / max_offset among those with
        angle <= max_angle and offset <= max_offset (`symlib.metrics.plane_distance`, which
        identifies (n, o) with (-n, -o)). Empty sets follow `precision_recall_f1`.
    n_trials : int
        Random 2D problems under the strict protocol (5 degrees, 0.05).
    """
    from symlib.metrics import PROTOCOLS, precision_recall_f1

    max_angle, max_offset, _ = PROTOCOLS["strict"]
    rng = np.random.default_rng(seed)
    for trial in range(n_trials):
        g = int(rng.integers(0, 5))
        normals, offsets = _random_planes(rng, g)
        gt = np.column_stack([normals, offsets])
        m = int(rng.integers(0, 6)) if trial else 0
        pick = rng.integers(0, max(g, 1), m)
        angle = np.radians(rng.uniform(0, 8, m)) * rng.choice([-1, 1], m)
        base = gt[pick] if g else np.column_stack(_random_planes(rng, m))
        rot = np.stack([np.cos(angle), -np.sin(angle), np.sin(angle), np.cos(angle)], 1)
        pn = np.einsum("mij,mj->mi", rot.reshape(m, 2, 2), base[:, :2])
        po = base[:, 2] + rng.uniform(-0.08, 0.08, m)
        flip = rng.choice([-1.0, 1.0], (m, 1))
        pred = np.column_stack([pn, po]) * flip
        scores = precision_recall_f1(pred, gt, "strict")
        expected = np.array([scores["precision"], scores["recall"]])
        got = np.asarray(_call(fn, "Greedy matching", pred, gt, max_angle, max_offset),
                         dtype=float).reshape(-1)
        _compare("Greedy matching", got[None], expected[None],
                 {"n_pred": m, "n_gt": g}, 1e-9, 0.0,
                 "Orient each ground-truth normal to agree with the prediction (flip the offset "
                 "with it) before comparing offsets; no predictions and no ground truth scores "
                 "(1, 1), an empty side otherwise scores 0.")
    return _verdict("Greedy matching", n_trials)


def check_rotation_from_pair(fn, n_cases=300, seed=0, atol=1e-4):
    """Check the 2D rotation voted for by a pair of points with normals (`symlib.motions`).

    Compared with ``symlib.motions.RotationSpace(2)``: its `embed` of the pair, read back with
    `to_motion`.

    Parameters
    ----------
    fn : callable
        ``fn(p (2,), q (2,), n_p (2,), n_q (2,)) -> (angle, centre (2,))``: the rotation taking p
        to q and the unit normal n_p to n_q; the angle counter-clockwise in [0, 2 pi), the centre
        on the bisector of p q. Called one pair at a time.
    n_cases : int
        Random pairs in [-1, 1]^2 with random unit normals, angles between 30 and 330 degrees
        (nearer the identity the centre runs off: the library drops those votes).
    atol : float
        The library computes in float32.
    """
    from symlib.motions import RotationSpace

    rng = np.random.default_rng(seed)
    space = RotationSpace(2)
    p, q = _random_pairs(rng, 4 * n_cases, 2)
    n_p, n_q = _unit_rows(rng, 4 * n_cases, 2), _unit_rows(rng, 4 * n_cases, 2)
    turn = np.arctan2(n_p[:, 0] * n_q[:, 1] - n_p[:, 1] * n_q[:, 0], np.sum(n_p * n_q, axis=1))
    keep = np.flatnonzero(np.abs(turn) >= np.radians(30))[:n_cases]
    p, q, n_p, n_q = p[keep], q[keep], n_p[keep], n_q[keep]
    votes, _ = space.embed(p, q, n_p, n_q)
    expected = np.array([np.r_[a, c] for a, c, _ in map(space.to_motion, np.asarray(votes))])
    got = np.array([np.r_[float(angle) % (2 * np.pi), np.asarray(centre, dtype=float).reshape(-1)]
                    for angle, centre in _each(fn, "Rotation from a pair", (p, q, n_p, n_q))])
    hint = ("The angle is the signed angle from n_p to n_q (arctan2 of their cross and dot "
            "products), taken modulo 2 pi; the centre is "
            "(p + q) / 2 + cot(angle / 2) / 2 J (q - p) with J the rotation by +90 degrees, "
            "J (x, y) = (-y, x).")
    _compare("Rotation from a pair", got, expected,
             {"p": p, "q": q, "n_p": n_p, "n_q": n_q}, atol, 1e-4, hint)
    return _verdict("Rotation from a pair", len(keep))


def check_fit_plane(fn, n_trials=12, seed=0, atol=1e-6):
    """Check the least-squares plane of mirror pairs against `symlib.apps.fit_plane`.

    Parameters
    ----------
    fn : callable
        ``fn(p (m, d), q (m, d), prior (d,)) -> (normal (d,), offset)``: the unit normal is the
        leading eigenvector of sum_i (p_i - q_i)(p_i - q_i)^T, oriented so that
        ``normal @ prior >= 0``, and the offset the mean of ``normal @ (p_i + q_i) / 2``
        (Mitra et al. 2007).
    n_trials : int
        Random planes in 2D and 3D in turn; q is the mirror image of p plus noise, 40 to 200
        pairs, and the prior a perturbed copy of the true normal, sometimes flipped.
    """
    from symlib.apps import fit_plane

    rng = np.random.default_rng(seed)
    for trial in range(n_trials):
        d = 2 + trial % 2
        m = int(rng.integers(40, 201))
        normal = _unit_rows(rng, 1, d)[0]
        offset = float(rng.uniform(-0.5, 0.5))
        p = rng.uniform(-1, 1, (m, d))
        q = reflect_points(p, normal, offset) + rng.normal(scale=0.02, size=(m, d))
        prior = (normal + rng.normal(scale=0.2, size=d)) * rng.choice([-1.0, 1.0])
        exp_n, exp_o = fit_plane(p, q, prior)
        got_n, got_o = _call(fn, "Plane fit", p, q, prior)
        inputs = {"dimension": d, "pairs": m, "prior": prior}
        hint = ("Take the eigenvector of the largest eigenvalue of D^T D with D = p - q "
                "(np.linalg.eigh sorts them in ascending order), flip it when it points away from "
                "the prior, then average normal . (p + q) / 2.")
        _compare("Plane fit (normal)", np.asarray(got_n, dtype=float)[None], exp_n[None], inputs,
                 atol, 1e-6, hint)
        _compare("Plane fit (offset)", np.array([float(got_o)]), np.array([exp_o]), inputs, atol,
                 1e-6, hint)
    return _verdict("Plane fit", n_trials)


def _rotate_about(points, angle, centre):
    """Rotate 2D points (m, 2) counter-clockwise by `angle` about `centre` (2,)."""
    c, s = np.cos(angle), np.sin(angle)
    rot = np.array([[c, -s], [s, c]])
    return (points - centre) @ rot.T + centre


def check_rotation_from_reflections(fn, n_cases=200, seed=0, atol=1e-6):
    """Check the rotation made by two reflections against reflecting twice (Cartan-Dieudonné).

    An independent computation: random points are reflected in line 1 and then in line 2
    (`symlib.symmetry.reflect_points`), and compared with the same points rotated by the
    reader's angle about the reader's centre.

    Parameters
    ----------
    fn : callable
        ``fn(n1 (2,), o1, n2 (2,), o2) -> (angle, centre (2,))``: the rotation x -> T2(T1(x)),
        with T_i the reflection in the line ``n_i . x = o_i`` (unit normals); the angle
        counter-clockwise in [0, 2 pi). Called one pair of lines at a time.
    n_cases : int
        Random pairs of lines, offsets in [-0.5, 0.5], at least 15 degrees from parallel (two
        parallel lines make a translation, not a rotation).
    """
    rng = np.random.default_rng(seed)
    n1, n2 = _unit_rows(rng, 4 * n_cases, 2), _unit_rows(rng, 4 * n_cases, 2)
    keep = np.flatnonzero(np.abs(np.sum(n1 * n2, axis=1)) <= np.cos(np.radians(15)))[:n_cases]
    n1, n2 = n1[keep], n2[keep]
    o1, o2 = rng.uniform(-0.5, 0.5, len(keep)), rng.uniform(-0.5, 0.5, len(keep))
    probe = rng.uniform(-1, 1, (len(keep), 6, 2))
    expected = np.stack([reflect_points(reflect_points(x, a, b), c, d)
                         for x, a, b, c, d in zip(probe, n1, o1, n2, o2, strict=True)])
    got = []
    for i, (angle, centre) in enumerate(_each(fn, "Rotation from two reflections",
                                              (n1, o1, n2, o2))):
        got.append(_rotate_about(probe[i], float(angle),
                                 np.asarray(centre, dtype=float).reshape(2)))
    hint = ("Reflecting in line 1 and then in line 2 turns every direction by twice the angle "
            "from n1 to n2 (counter-clockwise; the other order turns the other way), about the "
            "one point both reflections leave where it is: the intersection of the two lines, "
            "where n1 . c = o1 and n2 . c = o2.")
    _compare("Rotation from two reflections", np.stack(got).reshape(len(keep), -1),
             expected.reshape(len(keep), -1), {"n1": n1, "o1": o1, "n2": n2, "o2": o2}, atol,
             1e-6, hint)
    return _verdict("Rotation from two reflections", len(keep))


def _symmetric_cloud(rng, d, n_planes):
    """Points symmetric under the first `n_planes` coordinate mirrors, a few others, posed."""
    pts = rng.uniform(0.05, 1.0, (int(rng.integers(30, 80)), d))
    normals = np.eye(d)[:n_planes]
    for normal in normals:
        pts = np.concatenate([pts, reflect_points(pts, normal, 0.0)])
    pts = np.concatenate([pts, rng.uniform(1.2, 1.5, (int(rng.integers(3, 10)), d))])
    pose, _ = np.linalg.qr(rng.normal(size=(d, d)))
    shift = rng.uniform(-0.5, 0.5, d)
    pts = pts @ pose.T + shift
    normals = normals @ pose.T
    planes = np.column_stack([normals, normals @ shift])
    return pts + 1e-4 * rng.standard_normal(pts.shape), planes


def check_decompress(fn, n_trials=8, seed=0, atol=1e-9):
    """Check decoding a sequential compression against `symlib.compression.decompress`.

    Parameters
    ----------
    fn : callable
        ``fn(retained (k, d), planes (s, d + 1), source_masks tuple of s bool arrays) ->
        array (n', d)``: the decoded points, in the library's order - the retained points, then
        the reflections appended as each step is undone.
    n_trials : int
        Point sets in 2D and 3D, symmetric under one to three planes, compressed by
        `symlib.compression.compress` (eps 0.01) with their planes in a shuffled order.
    """
    from symlib.compression import compress, decompress

    rng = np.random.default_rng(seed)
    exercise = "Decompress"
    hint = ("Undo the steps last first: start from the retained points and, for t = s - 1 down "
            "to 0, source_masks[t] marks points among all those you hold at that moment (the "
            "retained ones plus every reflection appended so far); append their mirror images "
            "in planes[t].")
    for trial in range(n_trials):
        d = 2 + trial % 2
        pts, planes = _symmetric_cloud(rng, d, 1 + trial % d)
        packed = compress(pts, planes[rng.permutation(len(planes))], 0.01)
        expected = decompress(packed)
        try:
            got = _call(fn, exercise, packed.retained.copy(), packed.planes.copy(),
                        tuple(m.copy() for m in packed.source_masks))
        except (IndexError, ValueError) as err:
            raise AssertionError(f"{exercise}: your function raised {type(err).__name__} "
                                 f"({err}) on a {len(packed.planes)}-step compression. "
                                 f"{hint}") from err
        got = np.asarray(got, dtype=float)
        if got.shape != expected.shape:
            raise AssertionError(
                f"{exercise}: a {len(packed.planes)}-step compression in {d}D decodes to "
                f"{len(expected)} points, got {len(got)} (shape {got.shape}). {hint}")
        _compare(exercise, got, expected, {"dimension": d, "steps": len(packed.planes)}, atol,
                 0.0, hint)
    return _verdict(exercise, n_trials)
