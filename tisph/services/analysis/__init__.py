"""Post-processing that any scene can use: the d-dimensional time-averaged field
(:mod:`~tisph.services.analysis.averaging`, a Taichi kernel, imported on demand), statistical
steadiness and batch-means intervals of a series (:mod:`~tisph.services.analysis.stats`), the
density-variation statistics (:mod:`~tisph.services.analysis.density`) and the force on each
solid body (:mod:`~tisph.services.analysis.body_force`). Step-specific analysis lives in
:mod:`tisph.cases.bfs`.

Importing this package imports no Taichi: the names below are plain numpy.
"""

from tisph.services.analysis.stats import (
    batch_means_interval,
    mser_truncation,
    statistically_steady,
)

__all__ = ["batch_means_interval", "mser_truncation", "statistically_steady"]
