"""The checks that chapters 2 and 3 added in the second edition: accept, reject, stub."""

import numpy as np
import pytest

from symlib import space
from symlib.exercises.foundations import check_reflect_across_vote, check_seam_walk
from symlib.symmetry import reflect_points


def _reflect(points, vote, k):
    normal, offset = space.to_plane(vote, k)
    return reflect_points(points, np.asarray(normal), float(offset))


def _reflect_forgetting_k(points, vote, k):
    radius = np.linalg.norm(vote)
    return reflect_points(points, vote / radius, radius)


def _walk(x, v, k):
    return np.asarray(space.walk(np.float32(x), np.float32(v), k))


def _walk_without_flip(x, v, k):
    """Stops at the seam point Y and goes on from -Y with the rest of the move unchanged."""
    a, b, c = v @ v, 2 * x @ v, x @ x - k**2
    disc = b * b - 4 * a * c
    t = (-b - np.sqrt(disc)) / (2 * a) if disc > 0 else 2.0
    if not 0 <= t <= 1:
        return x + v
    return -(x + t * v) + (1 - t) * v


def _stub(*args):
    raise NotImplementedError("Exercise N: ...")


def test_accepts_correct_answers(capsys):
    assert check_reflect_across_vote(_reflect)
    assert check_seam_walk(_walk)
    assert capsys.readouterr().out.count("correct") == 2


@pytest.mark.parametrize("check, fn, hint", [
    (check_reflect_across_vote, _reflect_forgetting_k, "offset |T| - k"),
    (check_seam_walk, _walk_without_flip, "2 (r . m) m - r"),
])
def test_rejects_a_plausible_mistake_with_a_hint(check, fn, hint):
    with pytest.raises(AssertionError, match="differ") as err:
        check(fn)
    assert hint in str(err.value)


@pytest.mark.parametrize("check", [check_reflect_across_vote, check_seam_walk])
def test_reports_a_stub_as_not_done(check, capsys):
    with pytest.raises(NotImplementedError):
        check(_stub)
    assert "not done yet" in capsys.readouterr().out
