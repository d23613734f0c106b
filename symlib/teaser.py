"""The README teaser figure (``symlib teaser``): detections on noisy letters and on a 3D shape.

Left, a grid: one row per letter (default A, H, M of "DejaVu Sans"), one column per noise level
(0, 1, 3 and 5% of the half-size of the normalized shape, the 2D noise levels of the paper's
Section 4.5). Each panel is the noisy letter with the strongest reflection axes `symlib.detect`
found (at most `MAX_AXES`; the title says how many were found), their supported points coloured
like their axis. Right, a 3D library shape (default the table) with its strongest detected planes
(at most `MAX_PLANES`) and their supports (`symlib.viz.plot_detection`).

The settings (`SETTINGS`) are the paper's sizes, 50,000 votes and 200 particles, with the
detector's default schedule: 13 detections, a minute or two on a 2-core CPU. ``quick=True``
uses tiny settings (`QUICK_SETTINGS`) to test the code path in seconds; its detections mean
nothing.
"""

from __future__ import annotations

from pathlib import Path

LETTERS = ("A", "H", "M")
NOISE = (0.0, 0.01, 0.03, 0.05)
SHAPE_3D = "table"

#: detect keyword arguments, and points per shape, of the real figure.
SETTINGS = {"n_pairs": 50_000, "n_particles": 200, "engine": "fast"}
POINTS = {2: 2000, 3: 3000}
#: Tiny settings of ``quick=True``: the exact engine compiles in seconds, the fast one does not.
QUICK_SETTINGS = {"n_pairs": 800, "n_particles": 16, "n_steps": 8, "engine": "exact"}
QUICK_POINTS = {2: 200, 3: 300}
#: Only the strongest axes (2D) and planes (3D) are drawn, ranked by verified support.
MAX_AXES = 3
MAX_PLANES = 4


def _clean_axes(ax, title):
    legend = ax.get_legend()
    if legend is not None:
        legend.remove()
    ax.set_title(title, fontsize=9)
    ax.set_xticks([])
    ax.set_yticks([])


def make_teaser(out="results/teaser.png", quick=False, letters=LETTERS, noise=NOISE,
                shape=SHAPE_3D, seed=0, dpi=90):
    """Draw the teaser figure and save it as a PNG.

    Parameters
    ----------
    out : path
        The PNG to write (its folder is created).
    quick : bool
        Tiny settings (a test of the code path, not a figure to show).
    letters : sequence of str
        Capital letters of "DejaVu Sans", one row each.
    noise : sequence of float
        Gaussian noise standard deviations, normalized units (shape in [-1, 1]^2), one column
        each.
    shape : str
        A 3D shape of `symlib.library`.
    seed : int
        Seeds the sampling, the noise and the detections.
    dpi : int

    Returns
    -------
    Path
        The PNG written.
    """
    # a Figure of its own, outside pyplot, so a notebook's backend is left alone
    from matplotlib.figure import Figure

    from symlib.library import load_shape
    from symlib.pipeline import detect
    from symlib.shapes import add_noise, glyph_points, normalize
    from symlib.viz import plot_detection

    settings = QUICK_SETTINGS if quick else SETTINGS
    points = QUICK_POINTS if quick else POINTS
    rows, cols = len(letters), len(noise)
    fig = Figure(figsize=(1.9 * cols + 4.6, 2.0 * rows + 0.4))
    grid = fig.add_gridspec(rows, cols + 2, width_ratios=[1] * cols + [0.15, 2.3])
    for i, letter in enumerate(letters):
        clean, _ = normalize(glyph_points(letter, "DejaVu Sans", n=points[2], seed=seed))
        for j, level in enumerate(noise):
            noisy = add_noise(clean, level, seed=seed + 100 * i + j)
            det = detect(noisy, seed=seed, **settings)
            ax = fig.add_subplot(grid[i, j])
            plot_detection(det, ax=ax, max_planes=MAX_AXES, point_size=2.0)
            n = len(det.symmetries)
            title = f"{n} found" + (f", {MAX_AXES} drawn" if n > MAX_AXES else "")
            _clean_axes(ax, f"noise {level:.0%}\n{title}" if i == 0 else title)
            if j == 0:
                ax.set_ylabel(letter, rotation=0, fontsize=14, labelpad=12)
    mesh = load_shape(shape, n=points[3], seed=seed)
    det = detect(mesh.points, seed=seed, **settings)
    ax = fig.add_subplot(grid[:, cols + 1], projection="3d")
    plot_detection(det, ax=ax, max_planes=MAX_PLANES, point_size=1.5)
    legend = ax.get_legend()
    if legend is not None:
        legend.remove()
    n = len(det.symmetries)
    drawn = f", the strongest {MAX_PLANES} drawn" if n > MAX_PLANES else ""
    ax.set_title(f"{shape}: {n} plane{'' if n == 1 else 's'} found{drawn}\n"
                 "(points coloured by the plane that supports them)", fontsize=9)
    ax.view_init(elev=22, azim=-58)
    ax.set_axis_off()
    fig.suptitle("Reflective symmetries by Riemannian Langevin dynamics (symlib.detect, "
                 f"{settings['n_pairs']} votes, {settings['n_particles']} particles, "
                 + (f"{settings['n_steps']} steps)" if "n_steps" in settings else
                    "default schedule)"), fontsize=10)
    fig.subplots_adjust(left=0.03, right=0.99, top=0.9, bottom=0.02, wspace=0.08, hspace=0.25)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    return out
