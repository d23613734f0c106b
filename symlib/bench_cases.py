"""The inputs of the benchmark (`symlib.bench`): its shape sets, noise levels and ground truth.

Datasets (`benchmark_cases`, `DATASETS`)
----------------------------------------
* ``2d`` ``letters`` (the default): the 26 capital letters in each of the 10 fonts of
  `symlib.shapes.FONTS` (260 shapes), 2000 arc-length samples each (`symlib.shapes.glyph_points`,
  seed 0). Ground truth: `symlib.groundtruth.letter_ground_truth` (global and partial axes), all
  significant.
* ``2d`` ``composites``: the 2D composites of `symlib.library` (``list_shapes(2,
  composites=True)`` less the plain 2D shapes), 2000 samples each.
* ``3d`` ``all`` (the default): the 3D shapes of `symlib.library` and its 3D composites
  (``list_shapes(3, composites=True)``; the shapes of ``list_shapes(3)`` where the library has no
  composites), 5000 surface samples each; ``3d`` ``library``: the plain 3D shapes only;
  ``3d`` ``generated``: the 200 assemblies of `symlib.generated` (``generated/<i>``), 5000
  surface samples each, ground truth by construction, 50 of them with a global plane.

2D noise levels are 0, 0.01, 0.03, 0.05; 3D ones 0, 0.01, 0.03. Library and composite ground
truth: the planes by construction (`load_shape(name).planes`), each with the share of the shape
its part holds (``Plane.share``; 1 where the library gives none). A plane whose share is below
`SIGNIFICANT_SHARE` (10%) is *don't care*: a prediction matched to it is neither a true nor a
false positive, and missing it is no false negative (`symlib.metrics`).

Every shape is first normalized (`symlib.shapes.normalize`: centre of mass at the origin, inside
[-1, 1]^d); Gaussian noise of standard deviation ``noise`` (normalized units) is then added,
isotropically in 2D and along the surface normals in 3D (`symlib.shapes.add_noise`; the paper
displaces the mesh vertices along their normals, and the library's boxes have too few vertices for
that, so the samples are displaced instead). The noisy normalized points are what a method gets;
its planes come back in those coordinates, which are the clean shape's normalized units, where the
ground truth is expressed too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from symlib.validation import check_choice, check_count, check_nonnegative

NOISE_LEVELS = {2: (0.0, 0.01, 0.03, 0.05), 3: (0.0, 0.01, 0.03)}
N_POINTS = {2: 2000, 3: 5000}

#: The shape sets of each dimension (``--set``), the default first.
DATASETS = {2: ("letters", "composites"), 3: ("all", "library", "generated")}

#: A ground-truth plane counts (is significant) when its part holds at least this share of the
#: shape (``Plane.share``); smaller ones are "don't care" (see the module docstring).
SIGNIFICANT_SHARE = 0.1

#: The ``--quick`` subset: two shapes per dimension, two noise levels, few points.
QUICK_SHAPES = {2: ("letter/A/DejaVu Sans", "letter/E/DejaVu Sans"), 3: ("box", "table")}
QUICK_NOISE = (0.0, 0.03)
QUICK_POINTS = {2: 500, 3: 1000}


@dataclass(frozen=True, eq=False)
class Case:
    """One benchmark input.

    Attributes
    ----------
    name : str
        Shape name (`symlib.library` naming, e.g. ``"letter/A/DejaVu Sans"``).
    noise : float
        Noise standard deviation, normalized units.
    points : array, shape (n, d)
        The noisy normalized points handed to a method.
    clean : array, shape (m, d)
        The clean normalized points, for association and compression.
    planes : array, shape (g, d + 1)
        Ground truth rows ``[*unit_normal, offset]``, normalized units.
    shares : array, shape (g,), optional
        Share of the shape held by each plane's part, in [0, 1]; None: 1 for every plane.
    """

    name: str
    noise: float
    points: np.ndarray
    clean: np.ndarray
    planes: np.ndarray
    shares: np.ndarray | None = None

    @property
    def dont_care(self):
        """Bool array, shape (g,): the planes whose share is below `SIGNIFICANT_SHARE`."""
        if self.shares is None:
            return np.zeros(len(self.planes), dtype=bool)
        return np.asarray(self.shares, dtype=float) < SIGNIFICANT_SHARE


# --------------------------------------------------------------------------------------------
# arguments
# --------------------------------------------------------------------------------------------


def parse_dim(dim):
    """The dimension 2 or 3 from ``2``, ``3``, ``"2d"`` or ``"3d"`` (any case)."""
    text = str(dim).strip().lower()
    if text in ("2", "2d"):
        return 2
    if text in ("3", "3d"):
        return 3
    raise ValueError(f"dim: expected '2d' or '3d', got {dim!r}")


def parse_list(value, name, convert=str):
    """A comma-separated string or a sequence as a list of `convert`-ed items; None stays None.

    Empty items are skipped; an item `convert` rejects, or no item at all, is a ValueError.
    """
    if value is None:
        return None
    items = value.split(",") if isinstance(value, str) else list(value)
    out = []
    for item in items:
        item = item.strip() if isinstance(item, str) else item
        if item == "":
            continue
        try:
            out.append(convert(item))
        except (TypeError, ValueError):
            raise ValueError(f"{name}: could not read {item!r}") from None
    if not out:
        raise ValueError(f"{name}: expected at least one value")
    return out


def check_noise(levels):
    """Noise levels as a tuple of floats, each a non-negative finite number."""
    return tuple(check_nonnegative(level, "noise") for level in levels)


def parse_dataset(dim, dataset):
    """`dataset` checked against ``DATASETS[dim]``; None means the dimension's default set."""
    if dataset is None:
        return DATASETS[dim][0]
    return check_choice(dataset, "dataset", DATASETS[dim])


# --------------------------------------------------------------------------------------------
# shapes
# --------------------------------------------------------------------------------------------


def _composite_names(dim):
    """`symlib.library`'s shapes of `dim` with its composites; None where it has none."""
    from symlib.library import list_shapes

    try:
        return list_shapes(dim, composites=True)
    except TypeError:  # a library without composites
        return None


def _dataset_names(dim, dataset):
    from symlib.letters import LETTERS
    from symlib.library import list_shapes
    from symlib.shapes import FONTS

    if dataset == "letters":
        return [f"letter/{c}/{font}" for font in FONTS for c in LETTERS]
    if dataset == "library":
        return list_shapes(3)
    if dataset == "generated":
        from symlib.generated import generated_names

        return generated_names()
    names = _composite_names(dim)
    if dataset == "all":
        return list_shapes(3) if names is None else names
    plain = set(list_shapes(2))
    names = [n for n in names or () if n not in plain]
    if not names:
        raise ValueError("dataset: symlib.library has no 2D composites")
    return names


def shape_names(dim, quick=False, limit=None, dataset=None):
    """Names of the shapes of a benchmark, in run order.

    Parameters
    ----------
    dim : {2, 3, "2d", "3d"}
    quick : bool
        The `QUICK_SHAPES` subset where the `dataset` holds it, else as many of its first shapes.
    limit : int, optional
        Keep the first `limit` names.
    dataset : str, optional
        One of ``DATASETS[dim]`` (see the module docstring); default the first.

    Returns
    -------
    list of str
    """
    dim = parse_dim(dim)
    names = _dataset_names(dim, parse_dataset(dim, dataset))
    if quick:
        subset = QUICK_SHAPES[dim]
        names = list(subset) if set(subset) <= set(names) else names[: len(subset)]
    if limit is not None:
        names = names[: check_count(limit, "limit")]
    return names


def _case_seed(seed, *keys):
    return int(np.random.SeedSequence([int(seed), *keys]).generate_state(1)[0])


def plane_rows(planes):
    """Rows ``[*normal, offset]``, shape (g, d + 1), of planes given as objects or pairs."""
    return np.array([np.append(p.normal if hasattr(p, "normal") else p[0],
                               p.offset if hasattr(p, "offset") else p[1]) for p in planes],
                    dtype=float).reshape(len(planes), -1)


def _shares(planes):
    """Share of the shape held by each ground-truth plane's part, array of shape (g,)."""
    return np.array([float(getattr(p, "share", 1.0)) for p in planes], dtype=float)


def _load_letter(name, n_points, seed):
    """Clean normalized points and ground truth of ``"letter/<A-Z>/<font>"`` (see `load_clean`)."""
    from symlib.groundtruth import letter_ground_truth
    from symlib.shapes import glyph_points, normalize

    parts = name.split("/")
    if len(parts) != 3:
        raise ValueError(f"name: expected 'letter/<A-Z>/<font>', got {name!r}")
    raw = glyph_points(parts[1], parts[2], n=n_points, seed=seed)
    points, norm = normalize(raw)
    planes = letter_ground_truth(parts[1], parts[2], normalization=norm)
    # Letters without a reflection axis (F, G, ...) have an empty ground truth.
    rows = plane_rows(planes) if len(planes) else np.zeros((0, 3))
    return points, None, rows, np.ones(len(rows))


def load_clean(name, dim, n_points, seed=0):
    """Clean normalized points and normalized ground truth of one benchmark shape.

    Parameters
    ----------
    name : str
        A letter ``"letter/<A-Z>/<font>"`` (2D; ground truth from `symlib.groundtruth`) or any
        other shape `symlib.library.load_shape` knows, composites included (2D or 3D).
    dim : int
    n_points : int
    seed : int
        Sampling seed.

    Returns
    -------
    points : array, shape (n_points, d)
        Normalized units.
    normals : array, shape (n_points, d) or None
        Unit surface normals (3D).
    planes : array, shape (g, d + 1)
        Ground truth ``[*unit_normal, offset]`` in the same normalized units.
    shares : array, shape (g,)
        Share of the shape held by each plane's part (``Plane.share``; 1 for letters and where
        the library gives none).
    """
    from symlib.library import load_shape
    from symlib.shapes import normalize

    if dim == 2 and name.startswith("letter/"):
        return _load_letter(name, n_points, seed)
    shape = load_shape(name, n=n_points, seed=seed)
    if shape.dim != dim:
        raise ValueError(f"name: {name!r} is a {shape.dim}D shape, not {dim}D")
    points, norm = normalize(shape.points)
    planes = [norm.plane_to_normalized(p.normal, p.offset) for p in shape.planes]
    rows = plane_rows(planes) if planes else np.zeros((0, dim + 1))
    return points, shape.normals, rows, _shares(shape.planes)


def _case_names(dim, quick, limit, shapes, dataset):
    """The shape names `benchmark_cases` runs: `shapes` (checked) or the dataset's."""
    if shapes is None:
        return shape_names(dim, quick, limit, dataset)
    parse_dataset(dim, dataset)
    names = parse_list(shapes, "shapes")
    if limit is not None:
        names = names[: check_count(limit, "limit")]
    return names


def benchmark_cases(dim, noise=None, quick=False, limit=None, seed=0, n_points=None, shapes=None,
                    dataset=None):
    """Build the benchmark inputs (see the module docstring), deterministic under `seed`.

    Parameters
    ----------
    dim : {2, 3, "2d", "3d"}
    noise : sequence of float, optional
        Noise standard deviations in normalized units; default `NOISE_LEVELS` (or `QUICK_NOISE`).
    quick : bool
    limit : int, optional
        First `limit` shapes only.
    seed : int
        Seeds the noise (one stream per shape and level).
    n_points : int, optional
        Samples per shape; default `N_POINTS` (or `QUICK_POINTS`).
    shapes : sequence of str, optional
        These shape names (see `load_clean`) instead of the dataset's; `limit` still applies.
    dataset : str, optional
        One of ``DATASETS[dim]`` (default the first); see `shape_names`.

    Returns
    -------
    list of Case
        Shape-major order: every noise level of the first shape, then of the next.
    """
    from symlib.shapes import add_noise

    dim = parse_dim(dim)
    if noise is None:
        noise = QUICK_NOISE if quick else NOISE_LEVELS[dim]
    noise = check_noise(noise)
    if n_points is None:
        n_points = (QUICK_POINTS if quick else N_POINTS)[dim]
    cases = []
    for i, name in enumerate(_case_names(dim, quick, limit, shapes, dataset)):
        clean, normals, planes, shares = load_clean(name, dim, n_points)
        for j, level in enumerate(noise):
            noisy = add_noise(clean, level, seed=_case_seed(seed, i, j), normals=normals)
            cases.append(Case(name, level, noisy, clean, planes, shares))
    return cases


def sparse_view_cases(views, quick=False, limit=None, seed=0, dataset="library"):
    """Benchmark cases from back-projected depth maps of the 3D library (appendix, sparse views).

    Parameters
    ----------
    views : int
        Number of random viewpoints (`symlib.shapes.sparse_view_points`).
    quick, limit, seed
        As in `benchmark_cases`.
    dataset : {"library", "all"}
        The 3D shape set (`DATASETS`).

    Returns
    -------
    list of Case
        ``noise`` is 0; ``points`` and ``clean`` are both the normalized view cloud.
    """
    from symlib.library import load_shape
    from symlib.shapes import normalize, sparse_view_points

    cases = []
    for i, name in enumerate(shape_names(3, quick, limit, dataset)):
        shape = load_shape(name, n=QUICK_POINTS[3] if quick else N_POINTS[3])
        cloud = sparse_view_points(shape.mesh, views=views, seed=_case_seed(seed, i, views),
                                   resolution=32 if quick else 64)
        points, norm = normalize(cloud)
        planes = plane_rows([norm.plane_to_normalized(p.normal, p.offset) for p in shape.planes])
        cases.append(Case(name, 0.0, points, points, planes, _shares(shape.planes)))
    return cases
