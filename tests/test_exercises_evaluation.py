import numpy as np
import pytest

from symlib.compression import decompress
from symlib.exercises.evaluation import check_decompress, check_rotation_from_reflections
from symlib.symmetry import reflect_points


def _rotation_from_reflections(n1, o1, n2, o2):
    turn = np.arctan2(n1[0] * n2[1] - n1[1] * n2[0], n1 @ n2)
    return (2 * turn) % (2 * np.pi), np.linalg.solve(np.stack([n1, n2]), [o1, o2])


def _angle_not_doubled(n1, o1, n2, o2):
    angle, centre = _rotation_from_reflections(n1, o1, n2, o2)
    return angle / 2, centre


def _wrong_order(n1, o1, n2, o2):
    return _rotation_from_reflections(n2, o2, n1, o1)


def _decode(retained, planes, source_masks):
    out = np.asarray(retained, dtype=float)
    d = out.shape[1]
    for plane, mask in zip(planes[::-1], source_masks[::-1], strict=True):
        out = np.concatenate([out, reflect_points(out[mask], plane[:d], plane[d])])
    return out


def _decode_first_step_first(retained, planes, source_masks):
    out = np.asarray(retained, dtype=float)
    d = out.shape[1]
    for plane, mask in zip(planes, source_masks, strict=True):
        out = np.concatenate([out, reflect_points(out[mask], plane[:d], plane[d])])
    return out


def _decode_everything(retained, planes, source_masks):
    out = np.asarray(retained, dtype=float)
    d = out.shape[1]
    for plane in planes[::-1]:
        out = np.concatenate([out, reflect_points(out, plane[:d], plane[d])])
    return out


def _library_decode(retained, planes, source_masks):
    from symlib.compression import Compressed

    packed = Compressed(retained, planes, np.arange(len(planes)), source_masks, (), 0, 0.01, 0, 1)
    return decompress(packed)


def _stub(*args):
    raise NotImplementedError("Exercise 2: ...")


@pytest.mark.parametrize(("check", "fn"), [(check_rotation_from_reflections,
                                            _rotation_from_reflections),
                                           (check_decompress, _decode),
                                           (check_decompress, _library_decode)])
def test_checks_accept_a_correct_answer(check, fn, capsys):
    assert check(fn) is True
    assert "correct" in capsys.readouterr().out


@pytest.mark.parametrize(("check", "fn", "words"), [
    (check_rotation_from_reflections, _angle_not_doubled, "twice the angle"),
    (check_rotation_from_reflections, _wrong_order, "the other order"),
    (check_decompress, _decode_first_step_first, "last first"),
    (check_decompress, _decode_everything, "decodes to"),
])
def test_checks_reject_a_plausible_wrong_answer_with_a_hint(check, fn, words):
    with pytest.raises(AssertionError, match=words):
        check(fn)


@pytest.mark.parametrize("check", [check_rotation_from_reflections, check_decompress])
def test_checks_report_a_stub(check, capsys):
    with pytest.raises(NotImplementedError):
        check(_stub)
    assert "not done yet" in capsys.readouterr().out


def test_the_decompress_cases_have_several_steps():
    # The check is only a test of the order if some of its compressions take several steps.
    from symlib.compression import compress
    from symlib.exercises.evaluation import _symmetric_cloud

    rng = np.random.default_rng(0)
    pts, planes = _symmetric_cloud(rng, 3, 3)
    assert len(compress(pts, planes, 0.01).planes) >= 2
