"""Test-suite settings shared by every module.

Hypothesis runs derandomized (its examples follow from the test's source, not from a clock), so
a test run is reproducible on any machine: the same seed gives the same result, for the property
tests as for everything else in symlib.
"""

import matplotlib
import matplotlib.pyplot as plt
import pytest
from hypothesis import settings

settings.register_profile("symlib", derandomize=True, database=None, deadline=None)
settings.load_profile("symlib")


@pytest.fixture
def svg_pyplot():
    """Pyplot on the svg backend (a notebook's inline backend, say) for the test, then restored.

    A library function that draws a PNG must leave it there: switching pyplot to Agg would
    silence every later ``plt.show()`` of the notebook that called it.
    """
    before = matplotlib.get_backend()
    plt.switch_backend("svg")
    yield "svg"
    plt.switch_backend(before)


@pytest.fixture(scope="session")
def two_letters():
    """An H (900 points) and a smaller T (500) side by side, apart: a shape of two parts.

    Returns the normalized points (the H first) and their `Normalization`.
    """
    import numpy as np

    from symlib.shapes import glyph_points, normalize

    h = glyph_points("H", n=900, seed=0)
    t = glyph_points("T", n=500, seed=1)
    h = (h - h.mean(axis=0)) / np.ptp(h, axis=0).max()
    t = 0.7 * (t - t.mean(axis=0)) / np.ptp(t, axis=0).max()
    return normalize(np.vstack([h - [0.7, 0.0], t + [0.7, 0.0]]))


@pytest.fixture(scope="session")
def letter():
    """The glyph A of the default font, 600 points, normalized."""
    from symlib.shapes import glyph_points, normalize

    points, _ = normalize(glyph_points("A", n=600, seed=0))
    return points


@pytest.fixture(scope="session")
def candidates():
    """A function (points, m, seed) -> m candidate planes (normals, offsets): half of them near
    the A's axis x = 0, half random, so that a refit both moves and stops."""
    import numpy as np

    def make(points, m, seed):
        rng = np.random.default_rng(seed)
        normals, offsets = [], []
        for i in range(m):
            if i % 2:
                angle = rng.normal(0.0, 0.05)
                normals.append([np.cos(angle), np.sin(angle)])
                offsets.append(rng.normal(0.0, 0.02))
            else:
                angle = rng.uniform(0, np.pi)
                normals.append([np.cos(angle), np.sin(angle)])
                offsets.append(rng.uniform(-0.5, 0.5))
        return np.array(normals), np.array(offsets)

    return make


@pytest.fixture(scope="session")
def rectangle_and_square():
    """A long rectangle's outline and, above it, a small square's, 0.01 apart along the outlines.

    The square's vertical axis x = 0 crosses the rectangle at a right angle off its centre, so
    it maps a stretch of each long edge onto itself: each stretch is a region longer than the
    whole square.
    """
    def outline(x0, x1, y0, y1, step=0.01):
        xs, ys = np.arange(x0, x1, step), np.arange(y0, y1, step)
        return np.vstack([np.c_[xs, np.full_like(xs, y0)], np.c_[np.full_like(ys, x1), ys],
                          np.c_[xs[::-1] + step, np.full_like(xs, y1)],
                          np.c_[np.full_like(ys, x0), ys[::-1] + step]])

    import numpy as np
    from scipy.spatial import cKDTree

    from symlib.regions import region_graph, shape_parts

    points = np.vstack([outline(-0.5, 1.1, -0.3, 0.0), outline(-0.1, 0.1, 0.3, 0.5)])
    tree = cKDTree(points)
    graph = region_graph(points, tree=tree)
    labels, shares = shape_parts(points, graph)
    return points, tree, graph, labels, shares
