"""The ``symlib`` command line: ``symlib detect``, ``symlib bench`` and ``symlib teaser``.

``symlib detect`` runs `symlib.detect` on a mesh or point-cloud file or on a font glyph and prints
the symmetries as a table, writes them as JSON (``--json``) and draws them (``--plot``).
Everything it reports is in the input's coordinates; ``--noise`` is given in normalized shape
units (a fraction of the shape's half-size, paper Section 4.5), like the benchmark's noise levels.

Heavy modules (JAX, trimesh, matplotlib, the benchmark) are imported only by the command that needs
them, so ``symlib --help`` stays fast. Compiled JAX programs are kept in a persistent cache
(``$SYMLIB_CACHE_DIR``, default ``~/.cache/symlib/jax``) so that a second run skips compilation.

Exit status: 0 on success, 2 on a usage error or an input the library refuses (a missing file,
an unreadable mesh, an unknown glyph or font); the error is one line on stderr.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import sys
import time
from pathlib import Path

CACHE_ENV = "SYMLIB_CACHE_DIR"
"""Environment variable naming the JAX compilation cache folder."""

DEFAULT_CACHE_DIR = Path("~/.cache/symlib/jax")
"""Cache folder used when ``$SYMLIB_CACHE_DIR`` is unset or empty."""

CACHE_MIN_COMPILE_SECS = 0.5
"""Only programs that took at least this long to compile are written to the cache."""

DEFAULT_POINTS = {"glyph": 2000, "mesh": 5000}
"""Samples taken from a glyph outline or a mesh surface (the benchmark's sizes)."""


class CommandError(Exception):
    """An error to report as ``symlib: error: ...`` with exit status 2."""


# --------------------------------------------------------------------------------------------
# argument parsing
# --------------------------------------------------------------------------------------------


def _positive_int(text):
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def _number(text, lower, lower_ok, upper=math.inf, what="number"):
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a {what}, got {text!r}") from None
    above = value >= lower if lower_ok else value > lower
    if not (math.isfinite(value) and above and value <= upper):
        raise argparse.ArgumentTypeError(f"expected a {what}, got {text!r}")
    return value


def _positive_float(text):
    return _number(text, 0.0, False, what="positive number")


def _non_negative_float(text):
    return _number(text, 0.0, True, what="non-negative number")


def _share(text):
    return _number(text, 0.0, True, 1.0, what="share in [0, 1]")


def add_detect_parser(subparsers):
    """Add the ``detect`` subcommand to an argparse subparsers object; return its parser.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        From ``ArgumentParser.add_subparsers``.

    Returns
    -------
    argparse.ArgumentParser
        Its default ``func`` is `run_detect`.
    """
    parser = subparsers.add_parser(
        "detect",
        help="detect reflective symmetries of a mesh, point cloud or glyph",
        description="Detect reflective symmetries with annealed Riemannian Langevin dynamics "
                    "(symlib.detect). Planes {x : normal . x = offset} are reported in the "
                    "input's coordinates, strongest first.",
        epilog="examples:\n"
               "  symlib detect --glyph A --plot A.png\n"
               "  symlib detect chair.obj --noise 0.01 --top 3 --json chair.json\n"
               "  symlib detect --glyph H --pairs 2000 --particles 24 --steps 12 --json -",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    source = parser.add_argument_group("input (a file or --glyph)")
    source.add_argument("input", nargs="?", metavar="INPUT",
                        help="mesh (.obj .ply .stl .off .glb .gltf) or point cloud "
                             "(.xyz .txt .csv .npy) file")
    source.add_argument("--glyph", metavar="CHAR", help="a single character of a font instead")
    source.add_argument("--font", default="DejaVu Sans", metavar="NAME_OR_PATH",
                        help="font family (e.g. 'DejaVu Serif:bold') or .ttf/.otf file "
                             "(default: %(default)s)")
    source.add_argument("--points", type=_positive_int, metavar="N",
                        help=f"samples on the glyph outline or mesh surface (default "
                             f"{DEFAULT_POINTS['glyph']} for glyphs, {DEFAULT_POINTS['mesh']} "
                             f"for meshes; a point cloud keeps at most N of its points)")
    source.add_argument("--noise", type=_non_negative_float, default=0.0, metavar="LEVEL",
                        help="add Gaussian noise of std LEVEL in normalized units (a fraction "
                             "of the shape's half-size): isotropic for glyphs, along the normals "
                             "for meshes and point clouds (default 0)")

    algo = parser.add_argument_group("detection (symlib.detect; lengths in normalized units)")
    algo.add_argument("--kind", choices=("reflection", "rotation", "translation"),
                      default="reflection", help="symmetry type (default reflection)")
    algo.add_argument("--kernel-size", type=_positive_float, metavar="SIGMA",
                      help="final noise level of the annealing (default 0.025 in 2D, 0.08 in 3D)")
    algo.add_argument("-k", "--k", type=_positive_float, metavar="K",
                      help="radius of the invalid region (default 0.3 in 2D, 0.5 in 3D)")
    algo.add_argument("--steps", type=_positive_int, metavar="N",
                      help="total Langevin steps (default: the per-dimension schedule)")
    algo.add_argument("--particles", type=_positive_int, default=200, metavar="N",
                      help="Langevin particles (default %(default)s)")
    algo.add_argument("--pairs", type=_positive_int, default=50_000, metavar="N",
                      help="point pairs sampled as votes (default %(default)s)")
    algo.add_argument("--engine", choices=("fast", "exact"), default="fast",
                      help="field computation (default %(default)s)")
    algo.add_argument("--seed", type=int, default=0,
                      help="seeds sampling, noise and dynamics (default %(default)s)")
    algo.add_argument("--min-support", type=_share, default=None, metavar="SHARE",
                      help="drop symmetries whose largest supported region holds less than this "
                           "share of the points (the paper's tau; default: none for reflections, "
                           "which keep every plane above chance, symlib.motions' for the others)")

    out = parser.add_argument_group("output")
    out.add_argument("--top", type=_positive_int, metavar="N",
                     help="report only the N strongest symmetries (default: all)")
    out.add_argument("--json", metavar="PATH",
                     help="write the symmetries and parameters as JSON ('-': stdout, which then "
                          "gets no table)")
    out.add_argument("--plot", metavar="PATH", help="draw the shape, its planes and supports (PNG)")
    parser.set_defaults(func=run_detect)
    return parser


def build_parser():
    """Return the argument parser of the ``symlib`` command.

    ``bench`` is a placeholder here: its options belong to `symlib.bench`, which `main` imports
    only when the command is ``bench``.
    """
    parser = argparse.ArgumentParser(
        prog="symlib",
        description="Robust symmetry detection via Riemannian Langevin dynamics.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    add_detect_parser(sub)
    bench = sub.add_parser("bench", add_help=False,
                           help="run the 2D or 3D benchmark and write tables into results/")
    bench.set_defaults(func=run_bench)
    teaser = sub.add_parser("teaser", help="draw the README teaser figure into results/teaser.png")
    teaser.add_argument("--out", default="results/teaser.png",
                        help="PNG to write (default results/teaser.png)")
    teaser.add_argument("--quick", action="store_true",
                        help="tiny detection settings: a test of the code path, not the figure")
    teaser.set_defaults(func=run_teaser)
    return parser


# --------------------------------------------------------------------------------------------
# JAX compilation cache
# --------------------------------------------------------------------------------------------


def cache_dir():
    """Return the folder of the persistent JAX compilation cache.

    Returns
    -------
    pathlib.Path
        ``$SYMLIB_CACHE_DIR`` if set and non-empty, else ``~/.cache/symlib/jax``.
    """
    return Path(os.environ.get(CACHE_ENV) or DEFAULT_CACHE_DIR).expanduser()


def enable_compilation_cache(path=None):
    """Point JAX's persistent compilation cache at `path`, if it can be created and written.

    Call this before the first JAX compilation of the process: JAX decides once per process
    whether the cache is used.

    Parameters
    ----------
    path : str or os.PathLike, optional
        Default `cache_dir()`.

    Returns
    -------
    pathlib.Path or None
        The folder in use, or None when it is not writable (a read-only home, say); detection
        then works as before, only without the cache.
    """
    path = cache_dir() if path is None else Path(path).expanduser()
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    if not os.access(path, os.W_OK | os.X_OK):
        return None
    import jax

    try:
        jax.config.update("jax_compilation_cache_dir", str(path))
        jax.config.update("jax_persistent_cache_min_compile_time_secs", CACHE_MIN_COMPILE_SECS)
    except (AttributeError, ValueError):  # an older or newer JAX without these options
        return None
    return path


# --------------------------------------------------------------------------------------------
# detect
# --------------------------------------------------------------------------------------------


@contextlib.contextmanager
def _renamed(names):
    """Re-raise a library ValueError "param: ..." under the command-line name of `param`."""
    try:
        yield
    except ValueError as exc:
        name, sep, rest = str(exc).partition(": ")
        if sep and name in names:
            raise ValueError(f"{names[name]}: {rest}") from None
        raise


def load_input(args):
    """Load the points that ``symlib detect`` works on, with the requested noise.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed ``detect`` arguments (`add_detect_parser`).

    Returns
    -------
    points : array, shape (n, d)
        Input units (em units for glyphs).
    info : dict
        What was loaded: ``source`` ("glyph" or "file"), ``glyph``/``font`` or ``path``,
        ``n_points`` and ``noise`` (normalized units).

    Raises
    ------
    CommandError
        Neither or both of INPUT and --glyph, or a missing file.
    ValueError
        From `symlib.shapes` for an unreadable file or an unknown glyph or font.
    """
    from symlib.shapes import add_noise, glyph_points, mesh_points, normalize

    if (args.input is None) == (args.glyph is None):
        raise CommandError("give either INPUT (a mesh or point-cloud file) or --glyph CHAR")
    if args.glyph is not None:
        n = args.points or DEFAULT_POINTS["glyph"]
        with _renamed({"letter": "--glyph", "font": "--font"}):
            points = glyph_points(args.glyph, font=args.font, n=n, seed=args.seed)
        normals = None
        info = {"source": "glyph", "glyph": args.glyph, "font": str(args.font)}
    else:
        path = Path(args.input)
        if not path.exists():
            raise CommandError(f"INPUT: no such file: {str(path)!r}")
        if not path.is_file():
            raise CommandError(f"INPUT: not a file: {str(path)!r}")
        n = args.points or DEFAULT_POINTS["mesh"]
        with _renamed({"mesh_or_path": "INPUT"}):
            points, normals = mesh_points(path, n=n, seed=args.seed)
        info = {"source": "file", "path": str(path)}
    if args.noise > 0:
        # LEVEL is in normalized units; the points stay in input units, so scale it up.
        scale = normalize(points)[1].scale
        points = add_noise(points, args.noise * scale, seed=args.seed, normals=normals)
    info.update(n_points=len(points), noise=args.noise)
    return points, info


def _finite_or_none(value):
    """Make `value` strict JSON: NaN and infinities (e.g. an unknown density) become null."""
    if isinstance(value, dict):
        return {str(k): _finite_or_none(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite_or_none(v) for v in value]
    if hasattr(value, "tolist"):  # NumPy scalars and arrays
        return _finite_or_none(value.tolist())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    return str(value)


def detection_record(det, info, top=None):
    """Build the JSON document that ``symlib detect --json`` writes.

    Parameters
    ----------
    det : symlib.symmetry.Detection
    info : dict
        From `load_input`.
    top : int, optional
        Keep only the strongest `top` symmetries.

    Returns
    -------
    dict
        ``{"symmetries": [{"kind", "normal", "offset", "support", "strength", "density",
        "score", "mass"}, ...], "params": {...}, "input": info}``; normals are unit vectors and
        offsets are in input units; a density or mass that is not finite is null.
    """
    record = det.to_dict()
    record["symmetries"] = record["symmetries"][:top]
    record["input"] = info
    return _finite_or_none(record)


def _describe(info):
    if info["source"] == "glyph":
        what = f"glyph {info['glyph']!r} ({info['font']})"
    else:
        what = info["path"]
    noise = f", noise {info['noise']:g}" if info["noise"] else ""
    return f"{what}: {info['n_points']} points{noise}"


def format_table(symmetries):
    """Format symmetries as a fixed-width text table.

    Parameters
    ----------
    symmetries : sequence of symlib.symmetry.Symmetry

    Returns
    -------
    str
        One header line and one line per symmetry: rank, unit normal and offset (input units)
        of a reflection (centre, axis and angle of a rotation; vector and length of a
        translation), score, support, strength, density and mass (the share of the particles
        at it).
    """
    import numpy as np

    def vec(v):
        return "(" + ", ".join(f"{x:+.4f}" for x in np.asarray(v, dtype=float)) + ")"

    symmetries = list(symmetries)
    kinds = {getattr(s, "kind", "reflection") for s in symmetries} or {"reflection"}
    rows = []
    for rank, sym in enumerate(symmetries, start=1):
        if sym.kind == "rotation":
            what = (f"centre {vec(sym.center)}" + ("" if sym.axis is None else
                                                  f" axis {vec(sym.axis)}"))
            amount = f"{np.degrees(sym.angle):.2f} deg"
        elif sym.kind == "translation":
            what, amount = vec(sym.vector), f"{np.linalg.norm(sym.vector):.5g}"
        else:
            what, amount = vec(sym.normal), f"{sym.offset:+.5g}"
        rows.append((str(rank), what, amount, f"{sym.confidence:.3f}", f"{sym.support:.3f}",
                     f"{sym.strength:.3f}", f"{sym.density:.4g}", f"{sym.mass:.3f}"))
    names = {"reflection": ("normal", "offset"), "rotation": ("centre / axis", "angle"),
             "translation": ("vector", "length")}
    first, second = names[kinds.pop()] if len(kinds) == 1 else ("symmetry", "amount")
    header = ("rank", first, second, "score", "support", "strength", "density", "mass")
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    lines = ["  ".join(cell.rjust(w) if i != 1 else cell.ljust(w)
                       for i, (cell, w) in enumerate(zip(row, widths, strict=True))).rstrip()
             for row in [header, *rows]]
    return "\n".join(lines)


def save_plot(det, path, title, top=None):
    """Draw a detection with `symlib.viz.plot_detection` and save it as an image.

    Parameters
    ----------
    det : symlib.symmetry.Detection
    path : str or os.PathLike
        Output file; the format follows the suffix (PNG for ``.png``).
    title : str
    top : int, optional
        Draw only the strongest `top` planes.
    """
    from matplotlib.figure import Figure

    from symlib.viz import plot_detection

    # A bare Figure renders with Agg and leaves pyplot's global state (and backend) alone.
    dim = det.points.shape[1]
    fig = Figure(figsize=(6.5, 6.0) if dim == 3 else (5.5, 5.5))
    ax = fig.add_subplot(projection="3d" if dim == 3 else None)
    plot_detection(det, ax=ax, max_planes=top)
    fig.suptitle(title, fontsize="medium")
    # tight bounds keep the legend of the planes, drawn outside the axes, in the image
    fig.savefig(path, dpi=120, bbox_inches="tight")


def run_detect(args):
    """Run ``symlib detect`` from parsed arguments; return the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        From `add_detect_parser`.

    Returns
    -------
    int
        0 on success.

    Raises
    ------
    CommandError, ValueError, OSError
        Reported by `main` as one line with exit status 2.
    """
    points, info = load_input(args)
    enable_compilation_cache()
    from symlib.pipeline import detect

    start = time.perf_counter()
    det = detect(
        points,
        kind=args.kind,
        kernel_size=args.kernel_size,
        k=args.k,
        n_steps=args.steps,
        n_particles=args.particles,
        n_pairs=args.pairs,
        engine=args.engine,
        seed=args.seed,
        min_support=args.min_support,
    )
    elapsed = time.perf_counter() - start
    shown = det.symmetries[:args.top]

    if args.json is not None:
        text = json.dumps(detection_record(det, info, args.top), indent=2, allow_nan=False)
        if args.json == "-":
            print(text)
        else:
            Path(args.json).write_text(text + "\n")
    if args.plot is not None:
        save_plot(det, args.plot, _describe(info), args.top)
    if args.json != "-":
        found = len(det.symmetries)
        more = f", showing the strongest {len(shown)}" if len(shown) < found else ""
        print(f"{_describe(info)}; {found} symmetr{'y' if found == 1 else 'ies'} "
              f"in {elapsed:.1f} s{more}")
        if shown:
            print(format_table(shown))
        for label, path in (("json", args.json), ("plot", args.plot)):
            if path is not None:
                print(f"wrote {label}: {path}")
    return 0


# --------------------------------------------------------------------------------------------
# bench, teaser
# --------------------------------------------------------------------------------------------


def run_bench(args):
    """Run ``symlib bench`` with `symlib.bench`, parsing the options it defines.

    Parameters
    ----------
    args : argparse.Namespace
        ``args.rest`` holds the arguments after ``bench``.

    Returns
    -------
    int
        The benchmark's exit status; 2 if this version has no benchmark.
    """
    try:
        from symlib.bench import add_bench_parser
        from symlib.bench import run_bench as bench
    except ImportError:
        raise CommandError("symlib bench: not available in this version") from None
    parser = argparse.ArgumentParser(prog="symlib")
    add_bench_parser(parser.add_subparsers(dest="command"))
    parsed = parser.parse_args(["bench", *args.rest])
    enable_compilation_cache()  # Dask workers started by the run share it (bench_runner)
    return bench(parsed)


def run_teaser(args):
    """``symlib teaser [--out PATH] [--quick]``: draw the README figure with `symlib.teaser`.

    Returns
    -------
    int
        0 once the PNG is written.
    """
    from symlib.teaser import make_teaser

    enable_compilation_cache()
    path = make_teaser(out=args.out, quick=args.quick)
    print(f"wrote teaser: {path}")
    return 0


# --------------------------------------------------------------------------------------------
# entry point
# --------------------------------------------------------------------------------------------


def _one_line(exc):
    return " ".join(str(exc).split()) or type(exc).__name__


def main(argv=None):
    """Entry point of the ``symlib`` console script and of ``python -m symlib.cli``.

    Parameters
    ----------
    argv : list of str, optional
        Arguments after the program name (default ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit status: 0 on success, 2 on a usage error or a refused input. argparse usage
        errors raise ``SystemExit(2)`` as usual.
    """
    parser = build_parser()
    args, rest = parser.parse_known_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    if args.command == "bench":
        args.rest = rest
    elif rest:
        parser.error(f"unrecognized arguments: {' '.join(rest)}")
    try:
        return args.func(args)
    except (CommandError, ValueError, OSError) as exc:
        message = _one_line(exc)
        if not message.startswith("symlib"):
            message = f"symlib: error: {message}"
        print(message, file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
