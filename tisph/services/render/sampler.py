"""The Taichi half of the rasteriser: particles binned by the engine's cell grid, and the
kernel sums of the engine's smoothing kernel at the pixel centres of an image plane.

The plane is the particles' own plane in 2D, or a slice ``x[axis] = at`` through a 3D set
(:class:`SlicePlane`). A pixel's point p is a point of the particles' space (in 3D its
normal coordinate is ``at``), and every sum is over the particles within one kernel support
of p in that space, so a slice sees the particles on both sides of it.

Binning is the neighbour search's own counting sort, run in the particles' dimension
(:class:`~tisph.engine.fields.cell_grid.CellGrid`: atomic counts, a serial prefix sum on the
CPU or the blocked scan elsewhere, a scatter that leaves each cell in ascending particle
order, so that the sums, and the pictures, are the same on every run and either binning).
Only the grid's extent and cell size are the renderer's, per axis of the particles' space:

- a bounded image axis: the view widened by one support each side (particles farther out
  cannot reach a pixel centre), in cells support/``reach`` wide;
- a periodic image axis: the period, in cells of at least support/``reach`` (the minimum
  image of the cell grid's ``delta`` then finds the particle across the edge);
- the normal axis of a slice: the slab of one support either side of the plane.

Cells of support/``reach`` make the (2 reach + 1)^dim cells around a pixel's cell hold every
particle within the support (reach 2, 5 cells per axis, hugs the support disc closer than 3
cells of one support). A particle outside the grid (out of view, off the slab) is uploaded as
spare: the binning parks it in its last bin, which no pixel reads.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import taichi as ti

from tisph.base import backend
from tisph.engine.fields.cell_grid import CellGrid
from tisph.engine.fields.neighbours import PREFIX_BLOCK
from tisph.engine.fields.state import SPARE, WALL
from tisph.engine.physics.kernel import SmoothingKernel

_F = ti.f32


@dataclass(frozen=True)
class SlicePlane:
    """The plane ``x[axis] = at`` through a 3D particle set, drawn as the image.

    The image's horizontal and vertical axes are the other two axes in increasing order
    (``axes``): x and y for a z-slice, x and z for a y-slice, y and z for an x-slice; the
    view's ``lo``/``hi`` are given in those two coordinates. ``period`` = (lo, hi) of the
    normal axis when it is periodic: a particle near one end then reaches a plane near the
    other (the minimum image along the normal).
    """

    axis: int = 2
    at: float = 0.0
    period: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        if self.axis not in (0, 1, 2):
            raise ValueError(f"slice axis must be 0, 1 or 2, got {self.axis}")
        if not math.isfinite(self.at):
            raise ValueError(f"slice coordinate must be finite, got {self.at}")
        if self.period is not None and not self.period[1] > self.period[0]:
            raise ValueError(f"slice period needs lo < hi, got {self.period}")

    @property
    def axes(self) -> tuple[int, int]:
        """The world axes of the image's columns and rows."""
        u, v = (a for a in range(3) if a != self.axis)
        return u, v


def default_binning() -> str:
    """The neighbour search's choice for the current arch: ``"serial"`` on the CPU (cheaper
    than three parallel loops there), ``"parallel"`` (the blocked scan) elsewhere."""
    cur = backend.current()
    return "serial" if cur is None or cur.get("actual") in backend.CPU_ARCHES else "parallel"


@ti.data_oriented
class _Particles:
    """What the cell grid's binning reads of a particle state: ``n``, ``x`` and ``kind``."""

    def __init__(self, n: int, dim: int):
        self.n = n
        self.dim = dim
        self.x = ti.Vector.field(dim, float, shape=n)
        self.kind = ti.field(ti.i32, shape=n)


@ti.data_oriented
class SliceSampler(CellGrid):
    """Kernel sums at the centres of a ``cols`` x ``rows`` pixel grid over the view
    ``lo``..``hi`` (image coordinates; row 0 at the top), for up to ``max_particles``.

    For each pixel centre p, :meth:`sums` gives (sum_f V W, sum_f V W q0, sum_f V W q1,
    sum_w V W) with W = ``kernel.w(|p - x_b|)``: f over fluid, inlet and outlet particles,
    w over walls. ``periodic`` (per image axis) is honoured on an axis whose length holds
    at least 2 reach + 1 cells, else the axis is drawn bounded (as the minimum image then
    could not tell a particle's images apart). Positions are held in Taichi's default
    float (the particle state's precision, so that the cell grid's functions run in it);
    the carried weights and the sums are float32, whatever the session's precision.
    """

    sort_last_bin = False  # the last bin holds the out-of-view particles, never read

    def __init__(self, max_particles: int, kernel: SmoothingKernel, lo: Sequence[float],
                 hi: Sequence[float], cols: int, rows: int,
                 periodic: Sequence[bool] = (False, False), plane: SlicePlane | None = None,
                 reach: int = 2, binning: str | None = None):
        self.dim = kernel.dim
        if (plane is None) != (self.dim == 2):
            raise ValueError("a 2D kernel draws the particles' plane; a 3D one needs a plane")
        if reach < 1:
            raise ValueError("reach must be >= 1")
        self.binning = binning or default_binning()
        if self.binning not in ("serial", "parallel"):
            raise ValueError("binning must be 'serial' or 'parallel'")
        self.kernel = kernel
        self.support = float(kernel.support)
        self.reach = int(reach)
        self.plane = plane
        self.image_axes = (0, 1) if plane is None else plane.axes
        self.normal = -1 if plane is None else plane.axis
        self.at = 0.0 if plane is None else float(plane.at)
        self.view_lo = [float(v) for v in lo]
        self.view_hi = [float(v) for v in hi]
        self.cols, self.rows = int(cols), int(rows)
        self.pixel = [(self.view_hi[i] - self.view_lo[i]) / n
                      for i, n in enumerate((self.cols, self.rows))]
        self._geometry(periodic)
        n = int(max_particles)
        self.state = _Particles(n, self.dim)
        # the binning's fields, as the neighbour search allocates them for CellGrid
        self.cell_count = ti.field(ti.i32, shape=self.total_cells + 1)
        self.cell_start = ti.field(ti.i32, shape=self.total_cells + 1)
        self.cell_cursor = ti.field(ti.i32, shape=self.total_cells + 1)
        self.particle_cell = ti.field(ti.i32, shape=n)
        self.order = ti.field(ti.i32, shape=n)
        self.outside = ti.field(ti.i32, shape=())
        self.scan_block = PREFIX_BLOCK
        self.scan_blocks = (self.total_cells + 1 + PREFIX_BLOCK - 1) // PREFIX_BLOCK
        self.block_sum = ti.field(ti.i32, shape=self.scan_blocks)
        self.block_start = ti.field(ti.i32, shape=self.scan_blocks)
        # per particle, V (f, f q0, f q1, 1 - f); and positions and those, gathered by cell
        self.carry = ti.Vector.field(4, _F, shape=n)
        self.xs = ti.Vector.field(self.dim, float, shape=n)
        self.cs = ti.Vector.field(4, _F, shape=n)
        self.out = ti.Vector.field(4, _F, shape=(self.rows, self.cols))
        self._x = np.zeros((n, self.dim), np.float64 if self.xs.dtype == ti.f64 else np.float32)
        self._c = np.zeros((n, 4), np.float32)
        self._k = np.full(n, SPARE, np.int32)

    def _geometry(self, periodic: Sequence[bool]) -> None:
        """The grid per axis of the particles' space (the module docstring's three cases):
        ``lo`` (origin), ``hi``, ``length``, ``cell``, ``ncell``, ``periodic``, as CellGrid
        reads them."""
        cell = self.support / self.reach
        self.lo, self.hi, self.length, self.cell, self.ncell, self.periodic = \
            [], [], [], [], [], []
        for a in range(self.dim):
            if a == self.normal:
                lo, length, per = self.at, 0.0, False
            else:
                i = self.image_axes.index(a)
                lo, length = self.view_lo[i], self.view_hi[i] - self.view_lo[i]
                per = bool(periodic[i]) and math.floor(length / cell) >= 2 * self.reach + 1
            if per:
                k = int(math.floor(length / cell))
                origin, width = lo, length / k
            else:
                k = max(1, int(math.ceil((length + 2.0 * self.support) / cell)))
                origin, width = lo - self.support, cell
            self.lo.append(origin)
            self.length.append(k * width if not per else length)
            self.hi.append(origin + self.length[-1])
            self.cell.append(width)
            self.ncell.append(k)
            self.periodic.append(per)
        self.total_cells = int(np.prod(self.ncell))

    def upload(self, x: np.ndarray, q: np.ndarray, vol: np.ndarray, kind: np.ndarray) -> None:
        """Copy n <= max_particles particles in: positions ``x`` (n, dim), values ``q``
        (n, 2), volumes ``vol`` (n,), kinds ``kind`` (n,), all finite but ``x``.

        Positions are brought into the period on periodic image axes and to the minimum
        image of the plane along a periodic normal; particles that cannot reach a pixel
        centre (outside the grid, non-finite, spare) and the unused slots become spare."""
        n = len(x)
        x = np.array(x[:, :self.dim], dtype=np.float64)
        keep = (np.asarray(kind) != SPARE) & np.all(np.isfinite(x), axis=1)
        x = np.where(keep[:, None], x, 0.0)
        for a in range(self.dim):
            if self.periodic[a]:
                x[:, a] = self.lo[a] + np.mod(x[:, a] - self.lo[a], self.length[a])
            elif a == self.normal:
                d = x[:, a] - self.at
                if self.plane.period is not None:
                    p = self.plane.period[1] - self.plane.period[0]
                    d -= p * np.round(d / p)
                x[:, a] = self.at + d
                keep &= np.abs(d) <= self.support
            else:
                i = self.image_axes.index(a)
                keep &= ((x[:, a] >= self.view_lo[i] - self.support)
                         & (x[:, a] <= self.view_hi[i] + self.support))
        f = (np.asarray(kind) != WALL).astype(np.float64)
        v = np.asarray(vol, dtype=np.float64)
        self._x[:n] = x
        self._c[:n] = np.stack([v * f, v * f * q[:, 0], v * f * q[:, 1], v * (1.0 - f)],
                               axis=1)
        self._k[:n] = np.where(keep, np.asarray(kind), SPARE)
        self._k[n:] = SPARE
        self.state.x.from_numpy(self._x)
        self.state.kind.from_numpy(self._k)
        self.carry.from_numpy(self._c)

    @ti.kernel
    def _gather(self):
        """Positions and carried weights in cell order: each pixel reads its cells'
        particles from contiguous memory."""
        for s in range(self.state.n):
            i = self.order[s]
            self.xs[s] = self.state.x[i]
            self.cs[s] = self.carry[i]

    @ti.func
    def _point(self, r, c):
        """The centre of pixel (row r from the top, column c) in the particles' space."""
        p = ti.Vector.zero(float, self.dim)
        p[ti.static(self.image_axes[0])] = self.view_lo[0] + (c + 0.5) * self.pixel[0]
        p[ti.static(self.image_axes[1])] = self.view_hi[1] - (r + 0.5) * self.pixel[1]
        if ti.static(self.normal >= 0):
            p[ti.static(self.normal)] = self.at
        return p

    @ti.kernel
    def _sample(self):
        """Per pixel, sum over the (2 reach + 1)^dim cells around its centre's cell of
        W(|p - x_b|) times the particle's carried weights. The cells are walked as rows
        along axis 0, whose cells are contiguous in ``cell_start``: a bounded row is one
        range of particles, a periodic one a range per (wrapped) cell."""
        span = ti.static(2 * self.reach + 1)
        nseg = ti.static(span if self.periodic[0] else 1)
        n0 = ti.static(self.ncell[0])
        for r, c in self.out:
            p = self._point(r, c)
            ci = self.cell_of(p)
            acc = ti.Vector.zero(_F, 4)
            for q in range(span ** (self.dim - 1)):
                o = q
                row = 0
                stride = n0
                inside = True
                for a in ti.static(range(1, self.dim)):
                    k = ci[a] + o % span - self.reach
                    o //= span
                    if ti.static(self.periodic[a]):
                        k = (k + self.ncell[a]) % self.ncell[a]
                    else:
                        if k < 0 or k >= self.ncell[a]:
                            inside = False
                    row += k * stride
                    stride *= self.ncell[a]
                if inside:
                    for seg in range(nseg):
                        a0 = ti.max(ci[0] - self.reach, 0)
                        a1 = ti.min(ci[0] + self.reach, n0 - 1)
                        if ti.static(self.periodic[0]):
                            a0 = (ci[0] + seg - self.reach + n0) % n0
                            a1 = a0
                        for s in range(self.cell_start[row + a0],
                                       self.cell_start[row + a1 + 1]):
                            d = self.delta(p, self.xs[s])
                            acc += ti.cast(self.kernel.w(d.norm()), _F) * self.cs[s]
            self.out[r, c] = acc

    def sums(self) -> np.ndarray:
        """Bin the uploaded particles and sum: (rows, cols, 4) float32, the channels of the
        class docstring."""
        self.bin()
        self._gather()
        self._sample()
        return self.out.to_numpy()
