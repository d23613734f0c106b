"""Checks for the course's exercises: the reader's function against the library's, on random inputs.

Each ``check_*`` helper draws random inputs from a seeded generator, calls the reader's function
and the library's on them and compares the results. It prints a one-line verdict and returns True
when they agree; otherwise it raises ``AssertionError`` with the first failing input, the expected
and the received values, and a hint. A reader's function that still raises
``NotImplementedError`` (the student stub) is reported as "not done yet" and the error is
re-raised, so the notebook shows where to start.

Every check takes `seed`, the seed of the generator that draws its inputs, and most take `atol`,
the absolute tolerance of the comparison (each check fixes its relative tolerance); each returns
True or raises ``AssertionError``. The docstrings below describe `seed` and `atol` only where a
check gives them a meaning of its own.

All lengths are in normalized shape units (the units of the transformation space).

The checks live in one module per part of the course (`foundations`: chapters 1-3; `detection`:
4-6; `evaluation`: 7 onwards) and are all importable from here, as the notebooks do:
``from symlib.exercises import check_embed``.
"""

from symlib.exercises.detection import (
    check_field,
    check_largest_region,
    check_mirror_support,
    check_pair_normals,
    check_plane_patch,
    check_plane_to_input,
    check_share_on_planes,
)
from symlib.exercises.evaluation import (
    check_association,
    check_decompress,
    check_fit_plane,
    check_greedy_matching,
    check_rotation_from_pair,
    check_rotation_from_reflections,
)
from symlib.exercises.foundations import (
    check_embed,
    check_langevin_step,
    check_mean_shift_step,
    check_outside_distance,
    check_reflect_across_vote,
    check_seam_walk,
    check_through_distance,
    mean_shift_vs_langevin,
)

__all__ = [
    "check_mean_shift_step",
    "check_langevin_step",
    "check_embed",
    "check_outside_distance",
    "check_through_distance",
    "check_reflect_across_vote",
    "check_seam_walk",
    "mean_shift_vs_langevin",
    "check_field",
    "check_mirror_support",
    "check_share_on_planes",
    "check_largest_region",
    "check_plane_patch",
    "check_pair_normals",
    "check_plane_to_input",
    "check_association",
    "check_greedy_matching",
    "check_rotation_from_pair",
    "check_fit_plane",
    "check_rotation_from_reflections",
    "check_decompress",
]
