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
    (exercises.check_to_plane, lambda x, k: space.to_plane(x, k)),
    (exercises.check_outside_distance, _library_outside),
    (exercises.check_through_distance, _library_through),
]

REJECT = [
    # the kernel of N(x; y, h^2): exp(-d^2 / 2h^2) instead of exp(-d^2 / h^2)
    (exercises.check_mean_shift_step,
     lambda x, v, h: langevin.mean_shift_step(x, v, h * np.sqrt(2))),
    (exercises.check_langevin_step, _score_before_noise),
    (exercises.check_embed, _embed_always_plus_k),
    (exercises.check_to_plane,
     lambda x, k: (x / np.linalg.norm(x, axis=1, keepdims=True), np.linalg.norm(x, axis=1))),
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
