import numpy as np
import pytest

from symlib import exercises, langevin, space


def _library_langevin_step(x, votes, sigma, alpha, beta, eps):
    moved = x + np.sqrt(2 * alpha) * beta * eps
    mean = np.asarray(langevin.mean_shift_step(moved, votes, sigma))
    return moved + alpha * (mean - moved) / sigma**2


def _library_outside(x, y, k):
    return float(space.outside_distance(np.float32(x), np.float32(y), k))


def _library_through(x, y, k):
    return float(space.through_distance(np.float32(x), np.float32(y), k))


def _embed_always_plus_k(p, q, k):
    n = (p - q) / np.linalg.norm(p - q, axis=1, keepdims=True)
    offset = (0.5 * (p + q) * n).sum(axis=1)
    return n * (k + offset)[:, None]


def _through_with_minus(x, y, k):
    t = np.linspace(0, 2 * np.pi, 2000, endpoint=False)
    z = k * np.stack([np.cos(t), np.sin(t)], axis=1)
    return float((np.linalg.norm(x - z, axis=1) + np.linalg.norm(y - z, axis=1)).min())


def _score_before_noise(x, votes, sigma, alpha, beta, eps):
    mean = np.asarray(langevin.mean_shift_step(x, votes, sigma))
    return x + alpha * (mean - x) / sigma**2 + np.sqrt(2 * alpha) * beta * eps


ACCEPT = [
    (exercises.check_mean_shift_step, langevin.mean_shift_step),
    (exercises.check_langevin_step, _library_langevin_step),
    (exercises.check_embed, lambda p, q, k: space.embed(p, q, k)),
    (exercises.check_outside_distance, _library_outside),
    (exercises.check_through_distance, _library_through),
]

REJECT = [
    # the kernel of N(x; y, h^2): exp(-d^2 / 2h^2) instead of exp(-d^2 / h^2)
    (exercises.check_mean_shift_step,
     lambda x, v, h: langevin.mean_shift_step(x, v, h * np.sqrt(2))),
    (exercises.check_langevin_step, _score_before_noise),
    (exercises.check_embed, _embed_always_plus_k),
    (exercises.check_outside_distance, lambda x, y, k: float(np.linalg.norm(x - y))),
    (exercises.check_through_distance, _through_with_minus),
]


@pytest.mark.parametrize("check, fn", ACCEPT, ids=[c.__name__ for c, _ in ACCEPT])
def test_checks_accept_the_library(check, fn, capsys):
    assert check(fn) is True
    assert "correct" in capsys.readouterr().out


@pytest.mark.parametrize("check, fn", REJECT, ids=[c.__name__ for c, _ in REJECT])
def test_checks_reject_a_wrong_answer_with_a_helpful_message(check, fn):
    with pytest.raises(AssertionError, match="expected") as info:
        check(fn)
    message = str(info.value)
    assert "differ" in message or "shape" in message
    assert "First at" in message or "shape" in message


def test_checks_reject_wrong_shapes_and_nan():
    with pytest.raises(AssertionError, match="wrong shape"):
        exercises.check_mean_shift_step(lambda x, v, h: np.asarray(x)[:, :1])
    with pytest.raises(AssertionError, match="NaN"):
        exercises.check_embed(lambda p, q, k: np.full(np.shape(p), np.nan))


def test_a_stub_is_reported_and_its_error_kept(capsys):
    def stub(x, votes, bandwidth):
        raise NotImplementedError("Exercise 1: write stub")

    with pytest.raises(NotImplementedError, match="Exercise 1"):
        exercises.check_mean_shift_step(stub)
    assert "not done yet" in capsys.readouterr().out


def test_checks_are_deterministic():
    seen = []

    def record(x, votes, bandwidth):
        seen.append(np.array(x))
        return langevin.mean_shift_step(x, votes, bandwidth)

    exercises.check_mean_shift_step(record, n_trials=2, seed=3)
    exercises.check_mean_shift_step(record, n_trials=2, seed=3)
    np.testing.assert_array_equal(seen[0], seen[2])
    assert not np.array_equal(seen[0], seen[1])


def test_mean_shift_vs_langevin_gap_is_rounding_for_mean_shift_only():
    rng = np.random.default_rng(0)
    votes = rng.normal(scale=0.3, size=(300, 2)).astype(np.float32)
    init = votes[:10]
    gaps, moves = exercises.mean_shift_vs_langevin(langevin.mean_shift_step, votes, init, 0.2,
                                                   n_steps=4)
    assert gaps.shape == moves.shape == (4,)
    assert gaps.max() < 1e-5 and moves.min() > 1e-4
    half = exercises.mean_shift_vs_langevin(lambda x, v, h: 0.5 * (x + langevin.mean_shift_step(
        x, v, h)), votes, init, 0.2, n_steps=4)[0]
    assert half.max() > 1e-3


# --- chapters 4 to 7 -------------------------------------------------------------------------
from scipy.spatial import cKDTree  # noqa: E402

from symlib.symmetry import reflect_points  # noqa: E402


def _field_at(x, votes, sigma, k):
    dist, grad = (np.asarray(a, dtype=float) for a in space.geodesic_and_grad(
        np.asarray(x, np.float32)[None], np.asarray(votes, np.float32), k))
    logits = -dist**2 / sigma**2
    w = np.exp(logits - logits.max())
    w /= w.sum()
    gn2 = np.maximum((grad**2).sum(axis=1), 1e-12)
    return -(w * dist / gn2) @ grad


def _field_gaussian_weights(x, votes, sigma, k):
    return _field_at(x, votes, sigma * np.sqrt(2), k)


def _mirror_support(points, normal, offset, eps):
    dist, _ = cKDTree(points).query(reflect_points(points, normal, offset))
    return dist <= eps


def _association(points, planes, eps):
    if not planes:
        return 0.0
    tree = cKDTree(points)
    fractions = []
    for n, o in planes:
        dist, idx = tree.query(reflect_points(points, n, o), k=2)
        other = np.where(idx[:, 0] == np.arange(len(points)), dist[:, 1], dist[:, 0])
        fractions.append(np.mean(other <= eps))
    return float(np.mean(fractions))


def _greedy(pred, gt, max_angle, max_offset, orient=True):
    d = pred.shape[1] - 1 if len(pred) else 2
    taken, tp = np.zeros(len(gt), bool), 0
    for row in pred:
        best, best_j = np.inf, -1
        for j, g in enumerate(gt):
            cos = row[:d] @ g[:d]
            angle = np.degrees(np.arccos(min(1.0, abs(cos))))
            if not orient:
                off = abs(row[d] - g[d])
            elif cos > 0:
                off = abs(row[d] - g[d])
            elif cos < 0:
                off = abs(row[d] + g[d])
            else:
                off = min(abs(row[d] - g[d]), abs(row[d] + g[d]))
            cost = angle / max_angle + off / max_offset
            if not taken[j] and angle <= max_angle and off <= max_offset and cost < best:
                best, best_j = cost, j
        if best_j >= 0:
            taken[best_j], tp = True, tp + 1
    if len(pred) == 0 and len(gt) == 0:
        return 1.0, 1.0
    return (tp / len(pred) if len(pred) else 0.0), (tp / len(gt) if len(gt) else 0.0)


LATER_ACCEPT = [
    (exercises.check_field, _field_at),
    (exercises.check_mirror_support, _mirror_support),
    (exercises.check_association, _association),
    (exercises.check_greedy_matching, _greedy),
]

LATER_REJECT = [
    (exercises.check_field, _field_gaussian_weights),
    (exercises.check_mirror_support, lambda p, n, o, e: _mirror_support(p, n, o, 2 * e)),
    (exercises.check_association,
     lambda p, planes, e: float(np.mean([_mirror_support(p, n, o, e).mean() for n, o in planes]))),
    (exercises.check_greedy_matching, lambda p, g, a, o: _greedy(p, g, a, o, orient=False)),
]


@pytest.mark.parametrize("check, fn", LATER_ACCEPT, ids=[c.__name__ for c, _ in LATER_ACCEPT])
def test_later_checks_accept_a_correct_answer(check, fn, capsys):
    assert check(fn) is True
    assert "correct" in capsys.readouterr().out


@pytest.mark.parametrize("check, fn", LATER_REJECT, ids=[c.__name__ for c, _ in LATER_REJECT])
def test_later_checks_reject_a_wrong_answer(check, fn):
    with pytest.raises(AssertionError) as info:
        check(fn)
    assert "expected" in str(info.value)


@pytest.mark.parametrize("check", [c for c, _ in LATER_ACCEPT], ids=lambda c: c.__name__)
def test_later_checks_report_a_stub(check, capsys):
    def stub(*args):
        raise NotImplementedError("Exercise 1: write stub")

    with pytest.raises(NotImplementedError, match="Exercise 1"):
        check(stub)
    assert "not done yet" in capsys.readouterr().out


# --- chapters 8 and 9 ----------------------------------------------------------------------
def _rotation_from_pair(p, q, n_p, n_q, flip_centre=False):
    angle = np.arctan2(n_p[0] * n_q[1] - n_p[1] * n_q[0], n_p @ n_q)
    d = q - p
    side = -1.0 if flip_centre else 1.0
    centre = (p + q) / 2 + side * 0.5 / np.tan(angle / 2) * np.array([-d[1], d[0]])
    return angle % (2 * np.pi), centre


def _fit_plane(p, q, prior, smallest=False):
    diff = p - q
    _, vectors = np.linalg.eigh(diff.T @ diff)
    normal = vectors[:, 0 if smallest else -1]
    normal = normal if normal @ prior >= 0 else -normal
    return normal, float(np.mean((p + q) @ normal) / 2)


CHAPTER_8 = [
    (exercises.check_rotation_from_pair, _rotation_from_pair,
     lambda *a: _rotation_from_pair(*a, flip_centre=True)),
    (exercises.check_fit_plane, _fit_plane, lambda *a: _fit_plane(*a, smallest=True)),
]


@pytest.mark.parametrize("check, right, wrong", CHAPTER_8, ids=[c.__name__ for c, *_ in CHAPTER_8])
def test_chapter_8_and_9_checks_accept_a_correct_answer_and_reject_a_wrong_one(check, right, wrong,
                                                                          capsys):
    assert check(right) is True
    assert "correct" in capsys.readouterr().out
    with pytest.raises(AssertionError, match="expected") as info:
        check(wrong)
    assert "First at" in str(info.value)

    def stub(*args):
        raise NotImplementedError("Exercise 1: write stub")

    with pytest.raises(NotImplementedError, match="Exercise 1"):
        check(stub)
    assert "not done yet" in capsys.readouterr().out


def test_fit_plane_check_rejects_an_offset_without_the_half():
    def doubled(p, q, prior):
        normal, offset = _fit_plane(p, q, prior)
        return normal, 2 * offset

    with pytest.raises(AssertionError, match="offset"):
        exercises.check_fit_plane(doubled)
