import numpy as np
import pytest

from symlib import groundtruth as gt
from symlib.letters import LETTERS, glyph_normalization, letter_axes
from symlib.metrics import plane_distance
from symlib.shapes import FONTS, glyph_points, normalize, sample_polylines
from symlib.support import mirror_support


def _rectangle(n, seed=0):
    outline = [np.array([[-1, -0.5], [1, -0.5], [1, 0.5], [-1, 0.5], [-1, -0.5]], float)]
    return sample_polylines(outline, n, seed=seed)


def test_loader_returns_the_global_axes_of_the_letter_table():
    for font in FONTS:
        for letter in LETTERS:
            exact = glyph_normalization(letter, font)
            expected = [exact.plane_to_input(n, c) for n, c in letter_axes(letter, font)]
            got = gt.letter_ground_truth(letter, font, kind="global")
            assert len(got) == len(expected), (letter, font)
            for (n1, c1), (n2, c2) in zip(got, expected, strict=True):
                angle, offset = plane_distance((n1, c1), (n2, c2))
                assert angle < 1e-3 and offset < 1e-5, (letter, font)
            # Global axes come first in the full list.
            assert [(tuple(n), c) for n, c in gt.letter_ground_truth(letter, font)][
                : len(got)] == [(tuple(n), c) for n, c in got]


def test_every_stored_plane_is_supported_on_a_fresh_sample():
    # A different sample size and seed from the pipeline's, normalized by `normalize`.
    for font in FONTS:
        for letter in LETTERS:
            points, norm = normalize(glyph_points(letter, font, n=3000, seed=11))
            entry = gt.letter_ground_truth_entry(letter, font)
            planes = gt.letter_ground_truth(letter, font, normalization=norm)
            for stored, (normal, offset) in zip(entry["planes"], planes, strict=True):
                share = mirror_support(points, normal, offset, gt.REVIEW_EPS).mean()
                threshold = 0.95 if stored["kind"] == "global" else gt.MIN_SUPPORT
                assert share >= threshold, (letter, font, stored)


def test_stored_partial_planes_follow_the_review_rule():
    counts = []
    for font in FONTS:
        for letter in LETTERS:
            planes = gt.letter_ground_truth_entry(letter, font)["planes"]
            partial = [p for p in planes if p["kind"] == "partial"]
            counts.append(len(partial))
            assert len(partial) <= gt.MAX_PARTIAL
            for p in partial:
                assert p["support"] >= gt.MIN_SUPPORT and p["pinned"] >= gt.MIN_PINNED
                assert p["region"] >= gt.MIN_REGION
            # Distinctness: no two stored axes within the review's tolerance.
            for i, a in enumerate(planes):
                for b in planes[i + 1 :]:
                    angle, offset = plane_distance((a["normal"], a["offset_normalized"]),
                                                   (b["normal"], b["offset_normalized"]))
                    assert angle > gt.DISTINCT_ANGLE or offset > gt.DISTINCT_OFFSET
    assert sum(counts) > 0


def test_stored_em_and_normalized_offsets_agree():
    entry = gt.letter_ground_truth_entry("E", "DejaVu Serif")
    exact = glyph_normalization("E", "DejaVu Serif")
    np.testing.assert_allclose(entry["center"], exact.center, atol=1e-9)
    for p in entry["planes"]:
        _, offset = exact.plane_to_normalized(p["normal"], p["offset"])
        assert abs(offset - p["offset_normalized"]) < 1e-5


def test_pipeline_is_deterministic_and_reproduces_the_stored_entry():
    first = gt.annotate_letter("E", "DejaVu Sans")
    second = gt.annotate_letter("E", "DejaVu Sans")
    assert first == second
    assert first == gt.letter_ground_truth_entry("E", "DejaVu Sans")
    assert any(p["kind"] == "partial" for p in first["planes"])


def test_proposal_scores_and_refinement_on_a_rectangle():
    dense, candidates = _rectangle(8000, seed=1), _rectangle(256, seed=0)
    normals = np.array([[1.0, 0.0], [0.0, 1.0], [np.sqrt(0.5), np.sqrt(0.5)], [1.0, 0.0]])
    offsets = np.array([0.0, 0.0, 0.0, 0.4])
    scores = gt.proposal_scores(candidates, dense, normals, offsets)
    assert scores[0] > 0.95 and scores[1] > 0.95  # the two axes
    assert scores[2] < 0.3 and scores[3] < 0.8  # a diagonal and a shifted line
    tilted = np.array([np.cos(0.03), np.sin(0.03)])
    normal, offset = gt.refine_axis(dense, tilted, 0.01)
    assert abs(normal[1]) < 1e-3 and abs(offset) < 1e-3
    support, pinned, region = gt.review_measure(dense, [1.0, 0.0], 0.0)
    # Only the short edges (a third of the outline) pin the vertical axis.
    assert support > 0.95 and 0.3 < pinned < 0.37 and region > 0.95
    # The long edges slide along themselves under any vertical line: support but no pinning.
    support, pinned, _ = gt.review_measure(dense, [1.0, 0.0], 0.3)
    assert support > 0.4 and pinned < 0.05  # 2 x 1.4 of the 6 units of outline slide


def test_clustering_suppresses_neighbours():
    normals = np.array([[1.0, 0.0], [np.cos(0.02), np.sin(0.02)], [0.0, 1.0]])
    centres = gt.cluster_proposals(normals, np.array([0.0, 0.01, 0.0]), np.array([0.9, 0.8, 0.5]))
    assert len(centres) == 2 and centres[0][2] == 0.9 and centres[1][2] == 0.5


def test_bad_arguments():
    with pytest.raises(ValueError, match="letter"):
        gt.letter_ground_truth("a", "DejaVu Sans")
    with pytest.raises(ValueError, match="font"):
        gt.letter_ground_truth("A", "Comic Sans")
    with pytest.raises(ValueError, match="kind"):
        gt.letter_ground_truth("A", "DejaVu Sans", kind="local")


def test_review_plot_writes_a_png_and_leaves_pyplot_alone(tmp_path, svg_pyplot):
    import matplotlib

    (png,) = gt.plot_review(["A"], ["DejaVu Sans"], tmp_path)
    assert matplotlib.get_backend() == svg_pyplot
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
