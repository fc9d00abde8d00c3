"""The particle arrays a scene's ``build()`` hands to the engine, and the cell-centred
lattice the built-in scenes place them on. Plain numpy: no Taichi."""

from __future__ import annotations

import numpy as np

__all__ = ["lattice", "particle_arrays"]

def lattice(lo, hi, dx) -> np.ndarray:
    """Cell-centred square lattice filling the box [lo, hi)."""
    axes = [np.arange(lo[a] + 0.5 * dx, hi[a] - 1e-9 * dx, dx) for a in range(len(lo))]
    grids = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.ravel() for g in grids], axis=1)


def particle_arrays(x: np.ndarray, kind: np.ndarray, rho0: float, dx: float,
                    v: np.ndarray | None = None) -> dict:
    n, dim = x.shape
    return {
        "x": x.astype(np.float64),
        "v": np.zeros((n, dim)) if v is None else v.astype(np.float64),
        "rho": np.full(n, rho0),
        "m": np.full(n, rho0 * dx ** dim),
        "kind": kind.astype(np.int32),
        "p": np.zeros(n),
    }
