"""Smoothing kernels: normalisation, derivative and gradient, partition of unity."""

import math

import numpy as np
import pytest
import taichi as ti

from tisph.engine.physics.kernel import CubicSpline, WendlandC2


@ti.kernel
def _eval(k: ti.template(), r: ti.types.ndarray(), w: ti.types.ndarray(),
          dw: ti.types.ndarray()):
    for i in range(r.shape[0]):
        w[i] = k.w(r[i])
        dw[i] = k.dwdr(r[i])


@ti.kernel
def _grad_only(k: ti.template(), xa: ti.types.ndarray(), xb: ti.types.ndarray(),
               g: ti.types.ndarray()):
    for i in range(xa.shape[0]):
        d = ti.Vector([xa[i, 0] - xb[i, 0], xa[i, 1] - xb[i, 1]])
        gab = k.grad(d, d.norm())
        g[i, 0] = gab[0]
        g[i, 1] = gab[1]


def evaluate(k, r):
    r = np.ascontiguousarray(r, dtype=np.float32)
    w = np.zeros_like(r)
    dw = np.zeros_like(r)
    _eval(k, r, w, dw)
    return w.astype(float), dw.astype(float)


@pytest.mark.parametrize("cls", [WendlandC2, CubicSpline])
@pytest.mark.parametrize("dim", [2, 3])
def test_integral_is_one(cls, dim):
    """∫ W dV = 1 by radial quadrature of the Taichi kernel (tolerance 1e-4)."""
    h = 0.7
    k = cls(dim, h)
    r = (np.arange(40000) + 0.5) * (2 * h / 40000)
    w, _ = evaluate(k, r)
    shell = 2 * math.pi * r if dim == 2 else 4 * math.pi * r ** 2
    assert abs(np.sum(w * shell) * (2 * h / 40000) - 1.0) < 1e-4


@pytest.mark.parametrize("cls", [WendlandC2, CubicSpline])
def test_derivative_matches_finite_difference(cls):
    k = cls(2, 1.0)
    r = np.linspace(0.05, 1.95, 200)
    w, dw = evaluate(k, r)
    eps = 1e-3
    wp, _ = evaluate(k, r + eps)
    wm, _ = evaluate(k, r - eps)
    fd = (wp - wm) / (2 * eps)
    assert np.max(np.abs(fd - dw)) < 2e-3 * np.max(np.abs(dw))
    assert np.max(np.abs(k.dwdr_numpy(r) - dw)) < 1e-5 * np.max(np.abs(dw))  # numpy twin
    w_out, dw_out = evaluate(k, np.array([2.0, 2.5, 10.0]))
    assert np.all(w_out == 0) and np.all(dw_out == 0)  # compact support, exactly zero


@pytest.mark.parametrize("cls", [WendlandC2, CubicSpline])
def test_gradient_is_the_cartesian_finite_difference_of_w(cls):
    """∇W(x_a − x_b) against central differences of W(|d ± ε e_k|) along x and y (brute
    force, ε = 1e-3 h): the vector, direction and magnitude, agrees to 2e-3 of the largest
    gradient (the O(ε²) truncation and f32 round-off) on 500 random pairs within the
    support."""
    h = 0.1
    k = cls(2, h)
    rng = np.random.default_rng(0)
    xa = rng.uniform(0, 0.3, (500, 2)).astype(np.float32)
    xb = (xa + rng.uniform(-0.14, 0.14, (500, 2))).astype(np.float32)
    g = np.zeros((500, 2), dtype=np.float32)
    _grad_only(k, xa, xb, g)
    d = (xa - xb).astype(float)
    eps = 1e-3 * h
    fd = np.zeros_like(d)
    for axis in range(2):
        e = np.zeros(2)
        e[axis] = eps
        wp, _ = evaluate(k, np.linalg.norm(d + e, axis=1))
        wm, _ = evaluate(k, np.linalg.norm(d - e, axis=1))
        fd[:, axis] = (wp - wm) / (2 * eps)
    scale = np.max(np.linalg.norm(fd, axis=1))
    assert scale > 1.0  # the gradients are not trivially zero
    assert np.max(np.abs(g - fd)) < 2e-3 * scale


@pytest.mark.parametrize("cls,ratio,tol", [(WendlandC2, 1.3, 1.5e-2), (CubicSpline, 1.2, 5e-3),
                                           (WendlandC2, 2.0, 2e-3)])
def test_partition_of_unity_on_lattice(cls, ratio, tol):
    """Σ_b V_b W(x − x_b) = 1 on an infinite square lattice, to the tolerance the kernel
    and h/dx allow (measured: Wendland 1.0 % at h = 1.3 dx, 0.12 % at 2 dx)."""
    dx = 0.1
    k = cls(2, ratio * dx)
    g = np.arange(-8, 9) * dx
    X, Y = np.meshgrid(g, g, indexing="ij")
    for px, py in [(0.0, 0.0), (0.03, 0.05), (0.05, 0.05)]:
        r = np.hypot(X - px, Y - py).ravel()
        w, _ = evaluate(k, r)
        assert abs(np.sum(w) * dx * dx - 1.0) < tol
