import numpy as np
import pytest

from symlib.chance import chance_model, chance_regions, chance_support, part_chances
from symlib.regions import largest_region, region_graph, shape_parts, spacing_graph
from symlib.shapes import add_noise, glyph_points, normalize
from symlib.support import mirror_support


@pytest.fixture(scope="module")
def letter():
    points, _ = normalize(glyph_points("A", n=600, seed=0))
    return points


def test_chance_support_grows_with_noise_and_is_deterministic(letter):
    clean = chance_support(letter, 0.02)
    noisy_points = add_noise(letter, 0.05, seed=3)
    noisy = chance_support(noisy_points, 0.1)
    assert 0.0 < clean < 1.0 and noisy > clean
    assert chance_support(noisy_points, 0.1) == noisy
    # brute force: the same random pairs' bisector planes, one at a time
    rng = np.random.default_rng(0)
    n = len(letter)
    first = rng.integers(n, size=256)
    second = rng.integers(n - 1, size=256)
    second += second >= first
    graph = region_graph(letter)
    shares = []
    for i, j in zip(first, second, strict=True):
        normal = (letter[i] - letter[j]) / np.linalg.norm(letter[i] - letter[j])
        offset = normal @ (letter[i] + letter[j]) / 2
        mask = mirror_support(letter, normal, offset, 0.02)
        shares.append(largest_region(letter, mask, neighbors=graph).mean())
    np.testing.assert_allclose(np.sort(chance_regions(letter, 0.02)), np.sort(shares))
    assert clean == pytest.approx(np.quantile(shares, 0.98))


def test_part_chances_match_a_brute_force_over_each_parts_pairs(two_letters):
    points, _ = two_letters
    graph = spacing_graph(points)
    labels, shares = shape_parts(points, graph)
    assert shares.size == 2 and np.all(labels[:900] == 0) and np.all(labels[900:] == 1)
    eps = 0.02
    got = part_chances(points, eps, labels, 2, n_pairs=64, neighbors=graph)
    for part in range(2):
        idx = np.flatnonzero(labels == part)
        rng = np.random.default_rng([0, part])
        first = idx[rng.integers(len(idx), size=64)]
        second = idx[rng.integers(len(idx), size=64)]
        values = []
        for i, j in zip(first, second, strict=True):
            if np.linalg.norm(points[i] - points[j]) <= 1e-12:
                continue
            normal = (points[i] - points[j]) / np.linalg.norm(points[i] - points[j])
            offset = normal @ (points[i] + points[j]) / 2
            # supported against the whole shape, the region grown within the part
            mask = mirror_support(points, normal, offset, eps) & (labels == part)
            values.append(largest_region(points, mask, neighbors=graph).sum() / len(idx))
        assert got[part] == pytest.approx(np.quantile(values, 0.98))


def test_chance_model_of_one_whole_is_its_chance_support(letter, two_letters):
    model = chance_model(letter, 0.02)
    assert model.share == chance_support(letter, 0.02)
    assert model.part_shares.size == 0 and np.all(model.labels == -1)
    assert model.params() == {"chance_support": model.share, "part_shares": [],
                              "part_chances": []}
    points, _ = two_letters
    model = chance_model(points, 0.02)
    assert model.part_shares.size == 2 and np.all((model.part_chances > 0)
                                                  & (model.part_chances < 1))
    assert chance_model(points, 0.02).params() == model.params()
