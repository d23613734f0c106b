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
