"""The letters of the 2D dataset and their global axes, from a hand-checked table.

``"letter/<A-Z>/<font>"`` names the glyph outline of a letter in one of the fonts of
`symlib.shapes.FONTS`; its global axes (the vertical and the horizontal line through the
outline's centre of mass, where they are symmetries) come from ``symlib/data/letter_axes.json``,
whose ``"rule"`` says how the table was made (`letter_axis_support` is the measurement behind it).
"""

from __future__ import annotations

import json
import string
from functools import lru_cache
from importlib import resources

import numpy as np

from symlib.parts import Plane, Shape
from symlib.shapes import FONTS, glyph_outline, outline_normalization, sample_polylines
from symlib.support import mirror_support

LETTERS = tuple(string.ascii_uppercase)
LETTER_PREFIX = "letter/"
_AXIS_NORMALS = {"vertical": (1.0, 0.0), "horizontal": (0.0, 1.0)}


@lru_cache(maxsize=1)
def letter_table():
    """The letter-axes table shipped with symlib (``data/letter_axes.json``), read once.

    A dict with ``"fonts"`` (per font and letter, its axes by the written review rule of
    `symlib.groundtruth`) and ``"near"`` (letters with near-symmetries that are not listed).
    """
    text = resources.files("symlib").joinpath("data/letter_axes.json").read_text("utf-8")
    return json.loads(text)


def check_letter_font(letter, font):
    """Raise ValueError unless `letter` is A-Z and `font` is one of the table's fonts."""
    if not isinstance(letter, str) or letter not in LETTERS:
        raise ValueError(f"letter: expected an upper-case letter A-Z, got {letter!r}")
    if font not in FONTS:
        raise ValueError(f"font: the letter table covers {list(FONTS)}, got {font!r}")


def glyph_normalization(letter, font="DejaVu Sans"):
    """Return the exact normalization of a glyph outline (`outline_normalization`), em units."""
    return outline_normalization(glyph_outline(letter, font))


def letter_axes(letter, font="DejaVu Sans", normalization=None):
    """Global reflection axes of a letter, from the hand-checked table.

    The candidates are the vertical and the horizontal line through the outline's centre of
    mass; ``symlib/data/letter_axes.json`` records which are symmetries (its ``"rule"`` says how
    the table was made).

    Parameters
    ----------
    letter : str
        ``"A"`` to ``"Z"``.
    font : str
        An entry of FONTS.
    normalization : Normalization, optional
        Report the axes in these normalized coordinates (e.g. the one `normalize` returned for
        ``glyph_points(letter, font)``). By default the exact normalization of the outline
        (`glyph_normalization`) is used, in which every axis has offset 0.

    Returns
    -------
    list of (normal, offset)
        normal : array, shape (2,), unit; offset : float, normalized units.
    """
    check_letter_font(letter, font)
    entry = letter_table()["fonts"][font]
    names = [axis for axis in ("vertical", "horizontal") if letter in entry[axis]]
    axes = [(np.array(_AXIS_NORMALS[axis]), 0.0) for axis in names]
    if normalization is None or not axes:
        return axes
    exact = glyph_normalization(letter, font)
    return [normalization.plane_to_normalized(*exact.plane_to_input(n, c)) for n, c in axes]


def letter_axis_support(letter, font="DejaVu Sans", n=4000, eps=0.01, seed=1):
    """Mirror support of the vertical and horizontal candidate axes of a clean letter outline.

    The measurement behind the letter table: the outline is sampled (n points), normalized
    exactly (`glyph_normalization`), and each candidate axis through the centre of mass is
    checked with `symlib.support.mirror_support` at tolerance `eps` (normalized units).

    Returns
    -------
    dict
        ``{"vertical": share, "horizontal": share}``, shares of points in [0, 1].
    """
    outline = glyph_outline(letter, font)
    points = outline_normalization(outline).to_normalized(sample_polylines(outline, n, seed))
    return {
        axis: float(mirror_support(points, normal, 0.0, eps).mean())
        for axis, normal in _AXIS_NORMALS.items()
    }


def load_letter(name, n, seed):
    """The `Shape` named ``"letter/<A-Z>/<font>"``: `n` outline points and its global axes."""
    parts = name[len(LETTER_PREFIX) :].split("/", 1)
    if len(parts) != 2:
        raise ValueError(f"name: expected 'letter/<A-Z>/<font>', got {name!r}")
    letter, font = parts
    check_letter_font(letter, font)
    outline = glyph_outline(letter, font)
    exact = outline_normalization(outline)
    planes = tuple(
        Plane(*exact.plane_to_input(normal, offset), (0,), "global", 1.0)
        for normal, offset in letter_axes(letter, font)
    )
    points = sample_polylines(outline, n, seed=seed)
    return Shape(
        name=name,
        dim=2,
        points=points,
        normals=None,
        planes=planes,
        mesh=None,
        part_labels=np.zeros(n, dtype=int),
        part_names=("glyph",),
    )
