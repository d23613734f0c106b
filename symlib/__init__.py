"""symlib: robust symmetry detection via Riemannian Langevin dynamics.

A small library and a course built on Je, Liu, Yang et al., "Robust Symmetry Detection via
Riemannian Langevin Dynamics", SIGGRAPH Asia 2024.

The public names are imported lazily, so ``import symlib`` stays fast and JAX is loaded only when
a function that needs it is first used.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

_EXPORTS = {
    # shapes
    "glyph_points": "symlib.shapes",
    "noisy_mesh": "symlib.shapes",
    "mesh_points": "symlib.shapes",
    "normalize": "symlib.shapes",
    "add_noise": "symlib.shapes",
    "sparse_view_points": "symlib.shapes",
    "FONTS": "symlib.shapes",
    "Normalization": "symlib.shapes",
    "load_shape": "symlib.library",
    "list_shapes": "symlib.library",
    # transformation spaces
    "ReflectionSpace": "symlib.space",
    "EuclideanSpace": "symlib.space",
    # results
    "Symmetry": "symlib.symmetry",
    "Detection": "symlib.symmetry",
    # detection
    "detect": "symlib.pipeline",
    # baselines and metrics
    "mitra": "symlib.baselines",
    "mitra_dbscan": "symlib.baselines",
    "precision_recall_f1": "symlib.metrics",
    "association": "symlib.association_score",
    "compress": "symlib.compression",
    "decompress": "symlib.compression",
    # applications (``symlib.apps.compress`` adds eps defaults and the reconstruction error to
    # the metric's compression; the top-level ``compress`` stays the metric)
    "symmetrize": "symlib.apps",
    "symmetrize_mesh": "symlib.apps",
    "asymmetry": "symlib.apps",
}

__all__ = sorted(_EXPORTS) + ["__version__"]


def __getattr__(name):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'symlib' has no attribute {name!r}")


def __dir__():
    return __all__
