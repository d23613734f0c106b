"""The ``symlib`` command line."""

from __future__ import annotations

import argparse
import sys


def build_parser():
    """Return the argument parser of the ``symlib`` command."""
    parser = argparse.ArgumentParser(
        prog="symlib",
        description="Robust symmetry detection via Riemannian Langevin dynamics.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.add_parser("detect", help="detect reflective symmetries of a mesh, point cloud or glyph")
    sub.add_parser("bench", help="run the 2D or 3D benchmark and write tables into results/")
    sub.add_parser("teaser", help="draw the README teaser figure into results/teaser.png")
    return parser


def main(argv=None):
    """Entry point of the ``symlib`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    print(f"symlib {args.command}: not available yet", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
