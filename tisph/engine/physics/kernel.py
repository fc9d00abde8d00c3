"""Smoothing kernels W(r, h) with compact support 2h, in 2D and 3D.

Both are written branch-free (``max(0, .)`` powers), so that out-of-support pairs contribute
exactly zero without a mispredicted branch.
"""

from __future__ import annotations

import math

import taichi as ti


@ti.data_oriented
class SmoothingKernel:
    name = "base"

    def __init__(self, dim: int, h: float):
        if dim not in (1, 2, 3):
            raise ValueError("dim must be 1, 2 or 3")
        if h <= 0:
            raise ValueError("smoothing length must be positive")
        self.dim = dim
        self.h = float(h)
        self.support = 2.0 * self.h
        self.inv_h = 1.0 / self.h
        self.sigma = self.normalisation(dim) / self.h ** dim

    def normalisation(self, dim: int) -> float:  # pragma: no cover - abstract
        raise NotImplementedError

    def w_numpy(self, r):
        raise NotImplementedError

    def dwdr_numpy(self, r):
        """dW/dr on numpy arrays (lattice sums, brute-force checks): the ``dwdr`` of the
        Taichi kernels."""
        raise NotImplementedError

    @ti.func
    def grad(self, xij, r):
        """∇_a W_ab = (dW/dr) x_ab / r; zero for coincident points."""
        return self.grad_factor(r) * xij

    @ti.func
    def grad_factor(self, r):
        """(dW/dr)/r, so that ∇_a W_ab = grad_factor · x_ab (finite as r → 0)."""
        return self.dwdr(r) / (r + 1e-12 * self.h)


@ti.data_oriented
class WendlandC2(SmoothingKernel):
    """Wendland (1995) C2 kernel: W = σ (1 − q/2)^4 (2q + 1), q = r/h, support 2h.

    σ = 7/(4π h²) in 2D, 21/(16π h³) in 3D (Dehnen & Aly 2012, Table 1 rescaled to support 2h),
    5/(8h) in 1D for (1 − q/2)³(1.5q + 1) (host-side only, for 1D moments).
    """

    name = "wendland"

    def normalisation(self, dim: int) -> float:
        return {1: 5.0 / 8.0, 2: 7.0 / (4.0 * math.pi), 3: 21.0 / (16.0 * math.pi)}[dim]

    @ti.func
    def w(self, r):
        q = r * self.inv_h
        t = ti.max(0.0, 1.0 - 0.5 * q)
        return self.sigma * t * t * t * t * (2.0 * q + 1.0)

    @ti.func
    def dwdr(self, r):
        q = r * self.inv_h
        t = ti.max(0.0, 1.0 - 0.5 * q)
        return -5.0 * self.sigma * self.inv_h * q * t * t * t

    @ti.func
    def grad_factor(self, r):
        """(dW/dr)/r = −5σ t³/h², t = max(0, 1 − q/2): no division, exact at r = 0."""
        t = ti.max(0.0, 1.0 - 0.5 * r * self.inv_h)
        return (-5.0 * self.sigma * self.inv_h * self.inv_h) * t * t * t

    def w_numpy(self, r):
        import numpy as np

        q = np.asarray(r, dtype=float) / self.h
        if self.dim == 1:
            t = np.maximum(0.0, 1.0 - 0.5 * q)
            return self.sigma * t ** 3 * (1.5 * q + 1.0)
        t = np.maximum(0.0, 1.0 - 0.5 * q)
        return self.sigma * t ** 4 * (2.0 * q + 1.0)

    def dwdr_numpy(self, r):
        import numpy as np

        q = np.asarray(r, dtype=float) / self.h
        t = np.maximum(0.0, 1.0 - 0.5 * q)
        if self.dim == 1:
            return -3.0 * self.sigma * q * t ** 2 / self.h
        return -5.0 * self.sigma * q * t ** 3 / self.h


@ti.data_oriented
class CubicSpline(SmoothingKernel):
    """The C² cubic B-spline of Monaghan & Lattanzio (1985), the paper's kernel (section 2):
    W = σ [ (2 − q)³/4 − (1 − q)³ ] with negative parts dropped, q = r/h, support 2h;
    σ = 2/3h (1D), 10/(7π h²) (2D), 1/(π h³) (3D)."""

    name = "cubic"

    def normalisation(self, dim: int) -> float:
        return {1: 2.0 / 3.0, 2: 10.0 / (7.0 * math.pi), 3: 1.0 / math.pi}[dim]

    @ti.func
    def w(self, r):
        q = r * self.inv_h
        a = ti.max(0.0, 2.0 - q)
        b = ti.max(0.0, 1.0 - q)
        return self.sigma * (0.25 * a * a * a - b * b * b)

    @ti.func
    def dwdr(self, r):
        q = r * self.inv_h
        a = ti.max(0.0, 2.0 - q)
        b = ti.max(0.0, 1.0 - q)
        return self.sigma * self.inv_h * (-0.75 * a * a + 3.0 * b * b)

    def w_numpy(self, r):
        import numpy as np

        q = np.asarray(r, dtype=float) / self.h
        a = np.maximum(0.0, 2.0 - q)
        b = np.maximum(0.0, 1.0 - q)
        return self.sigma * (0.25 * a ** 3 - b ** 3)

    def dwdr_numpy(self, r):
        import numpy as np

        q = np.asarray(r, dtype=float) / self.h
        a = np.maximum(0.0, 2.0 - q)
        b = np.maximum(0.0, 1.0 - q)
        return self.sigma * (-0.75 * a * a + 3.0 * b * b) / self.h


KERNELS = {"wendland": WendlandC2, "cubic": CubicSpline}


def make_kernel(name: str, dim: int, h: float) -> SmoothingKernel:
    return KERNELS[name](dim, h)
