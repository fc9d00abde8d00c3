"""SPH interpolation of particle quantities onto a pixel grid, in Taichi kernels.

For every pixel centre x the picture shows the Shepard-normalised SPH interpolant

    q(x) = sum_b V_b q_b W(|x - x_b|, h) / sum_b V_b W(|x - x_b|, h),   V_b = m_b / rho_b,

with the 2D Wendland C2 kernel W = 7/(4 pi h^2) (1 - s/2)^4 (2 s + 1), s = r/h, support 2h,
summed over fluid, inlet and outlet particles. Wall particles add only to a separate weight
sum, which marks pixels where walls dominate; spare (parked) particles are ignored.

The particles are binned into a uniform grid of cells half a kernel support wide by a counting
sort (atomic counts, a serial prefix sum - Taichi's parallel prefix sum is CUDA/Vulkan only -
and a scatter that also gathers the data in cell order), so that each pixel visits only the
particles of the 5 x 5 cells around it: the cost is O(pixels x neighbours), not O(pixels x N).

The kernels are module-level functions of ``ti.ndarray`` arguments, so they compile once per
process whatever the image size or particle count (a new ``Rasteriser`` does not recompile).
"""

import math
from dataclasses import dataclass

import cv2
import numpy as np
import taichi as ti

from tisph.engine.fields.state import SPARE, WALL

_F = ti.f32
_NDF1 = ti.types.ndarray(dtype=ti.f32, ndim=1)
_NDF2 = ti.types.ndarray(dtype=ti.f32, ndim=2)
_NDF3 = ti.types.ndarray(dtype=ti.f32, ndim=3)
_NDI1 = ti.types.ndarray(dtype=ti.i32, ndim=1)


@ti.func
def _wrap(c, n):
    """c modulo n for c in [-n, 2n)."""
    return (c + n) % n


@ti.kernel
def _bin_particles(x: _NDF2, q: _NDF2, vol: _NDF1, kind: _NDI1, n: ti.i32,
                   cell_of: _NDI1, slot: _NDI1, count: _NDI1, start: _NDI1,
                   xs: _NDF2, qs: _NDF2, vs: _NDF1, fluid: _NDF1,
                   gx0: ti.f32, gy0: ti.f32, cwx: ti.f32, cwy: ti.f32, ncx: ti.i32,
                   ncy: ti.i32, perx: ti.i32, pery: ti.i32):
    """Counting sort of the particles into cells: count, serial prefix sum, scatter.

    Cell of particle b: (floor((x - gx0)/cwx), floor((y - gy0)/cwy)), wrapped on periodic
    axes (and their positions wrapped into the period); particles outside the grid and spare
    particles get no cell. The scatter writes positions, quantities, volumes and a fluid flag
    (1 fluid/inlet/outlet, 0 wall) in cell order, so that the pixel pass reads each cell's
    particles contiguously.
    """
    ncell = ncx * ncy
    for c in range(ncell + 1):
        count[c] = 0
    for b in range(n):
        cell = -1
        if kind[b] != SPARE:
            cx = ti.cast(ti.floor((x[b, 0] - gx0) / cwx), ti.i32)
            cy = ti.cast(ti.floor((x[b, 1] - gy0) / cwy), ti.i32)
            if perx != 0:
                cx = ((cx % ncx) + ncx) % ncx
            if pery != 0:
                cy = ((cy % ncy) + ncy) % ncy
            if 0 <= cx < ncx and 0 <= cy < ncy:
                cell = cy * ncx + cx
                slot[b] = ti.atomic_add(count[cell], 1)
        cell_of[b] = cell
    ti.loop_config(serialize=True)
    for c in range(ncell + 1):
        if c == 0:
            start[0] = 0
        else:
            start[c] = start[c - 1] + count[c - 1]
    for b in range(n):
        cell = cell_of[b]
        if cell >= 0:
            k = start[cell] + slot[b]
            px = x[b, 0]
            py = x[b, 1]
            if perx != 0:
                lx = cwx * ncx
                px -= lx * ti.floor((px - gx0) / lx)
            if pery != 0:
                ly = cwy * ncy
                py -= ly * ti.floor((py - gy0) / ly)
            xs[k, 0] = px
            xs[k, 1] = py
            is_wall = kind[b] == WALL
            f = 0.0 if is_wall else 1.0
            qs[k, 0] = q[b, 0] * f
            qs[k, 1] = q[b, 1] * f
            vs[k] = vol[b]
            fluid[k] = f


@ti.kernel
def _interpolate(start: _NDI1, xs: _NDF2, qs: _NDF2, vs: _NDF1, fluid: _NDF1, out: _NDF3,
                 width: ti.i32, height: ti.i32, x0: ti.f32, y1: ti.f32, pw: ti.f32,
                 ph: ti.f32, gx0: ti.f32, gy0: ti.f32, cwx: ti.f32, cwy: ti.f32, ncx: ti.i32,
                 ncy: ti.i32, perx: ti.i32, pery: ti.i32, lx: ti.f32, ly: ti.f32, h: ti.f32,
                 reach: ti.i32):
    """Per pixel (row r from the top, column c): the fluid weight sum_f V W, the weighted
    sums sum_f V W q (two channels) and the wall weight sum_w V W, into out[r, c, 0..3].

    Pixel centre: (x0 + (c + 1/2) pw, y1 - (r + 1/2) ph). Cells are at least support/reach
    wide, so the (2 reach + 1)^2 cells around the pixel's hold every particle within 2h. On
    periodic axes the cell index wraps and the particles of a wrapped cell are shifted by one
    period (the minimum image). Cells on one row are contiguous in ``start``, so a
    non-periodic row of cells is one range of particles.
    """
    sigma = ti.cast(7.0 / (4.0 * math.pi), ti.f32) / (h * h)
    inv_h = 1.0 / h
    for r, c in ti.ndrange(height, width):
        px = x0 + (ti.cast(c, ti.f32) + 0.5) * pw
        py = y1 - (ti.cast(r, ti.f32) + 0.5) * ph
        pcx = ti.min(ti.max(ti.cast(ti.floor((px - gx0) / cwx), ti.i32), 0), ncx - 1)
        pcy = ti.min(ti.max(ti.cast(ti.floor((py - gy0) / cwy), ti.i32), 0), ncy - 1)
        wf = ti.cast(0.0, ti.f32)
        wq0 = ti.cast(0.0, ti.f32)
        wq1 = ti.cast(0.0, ti.f32)
        wa = ti.cast(0.0, ti.f32)
        nseg = 1 if perx == 0 else 2 * reach + 1
        for dy in range(-reach, reach + 1):
            cy = pcy + dy
            sy = ti.cast(0.0, ti.f32)
            if pery != 0:
                if cy < 0:
                    cy += ncy
                    sy = -ly
                elif cy >= ncy:
                    cy -= ncy
                    sy = ly
            if 0 <= cy < ncy:
                row = cy * ncx
                for seg in range(nseg):
                    a = 0
                    e = 0
                    sx = ti.cast(0.0, ti.f32)
                    if perx == 0:
                        a = start[row + ti.max(pcx - reach, 0)]
                        e = start[row + ti.min(pcx + reach, ncx - 1) + 1]
                    else:
                        cx = pcx + seg - reach
                        if cx < 0:
                            cx += ncx
                            sx = -lx
                        elif cx >= ncx:
                            cx -= ncx
                            sx = lx
                        a = start[row + cx]
                        e = start[row + cx + 1]
                    qx = px - sx
                    qy = py - sy
                    for k in range(a, e):
                        ddx = qx - xs[k, 0]
                        ddy = qy - xs[k, 1]
                        sq = ti.sqrt(ddx * ddx + ddy * ddy) * inv_h
                        t = ti.max(1.0 - 0.5 * sq, 0.0)
                        t2 = t * t
                        w = sigma * t2 * t2 * (2.0 * sq + 1.0) * vs[k]
                        f = fluid[k]
                        wf += w * f
                        wq0 += w * qs[k, 0]
                        wq1 += w * qs[k, 1]
                        wa += w * (1.0 - f)
        out[r, c, 0] = wf
        out[r, c, 1] = wq0
        out[r, c, 2] = wq1
        out[r, c, 3] = wa


@dataclass
class Raster:
    """One interpolated picture. Arrays are (height, width), row 0 at the top (y = hi).

    ``sums`` (height, width, 4): sum_f V W, sum_f V W q0, sum_f V W q1, sum_w V W;
    ``fluid``, ``wall`` (wall-dominated or inside a solid box), ``empty``: boolean masks;
    ``channels``: 2 interpolated channels, or 1 derived channel. :meth:`channel` gives the
    Shepard-normalised values, NaN where not fluid.
    """

    sums: np.ndarray
    fluid: np.ndarray
    wall: np.ndarray
    empty: np.ndarray
    lo: tuple
    hi: tuple
    channels: int = 2

    @property
    def shape(self) -> tuple[int, int]:
        return self.fluid.shape

    @property
    def fluid_weight(self) -> np.ndarray:
        """sum V W over fluid, inlet and outlet particles."""
        return self.sums[..., 0]

    @property
    def wall_weight(self) -> np.ndarray:
        """sum V W over wall particles."""
        return self.sums[..., 3]

    @property
    def pixel_size(self) -> tuple[float, float]:
        """(dx, dy) of one pixel in world units."""
        h, w = self.shape
        return ((self.hi[0] - self.lo[0]) / w, (self.hi[1] - self.lo[1]) / h)

    def channel(self, k: int = 0) -> np.ndarray:
        """Channel ``k``: sum_f V W q_k / sum_f V W (float32), NaN outside the fluid."""
        if not 0 <= k < self.channels:
            raise IndexError(f"channel {k} of a {self.channels}-channel raster")
        wf = self.sums[..., 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            v = self.sums[..., 1 + k] / wf
        return np.where(self.fluid, v, np.float32(np.nan))

    @property
    def value(self) -> np.ndarray:
        """All channels, (height, width, channels)."""
        return np.stack([self.channel(k) for k in range(self.channels)], axis=-1)


def solid_mask(solids, lo, hi, width: int, height: int) -> np.ndarray:
    """Boolean (height, width) mask of the pixel centres inside any axis-aligned box
    ``(lo, hi)`` of ``solids`` (boxes may reach far outside the view; they are clipped)."""
    mask = np.zeros((height, width), dtype=bool)
    if not solids:
        return mask
    xc = lo[0] + (np.arange(width) + 0.5) * (hi[0] - lo[0]) / width
    yc = hi[1] - (np.arange(height) + 0.5) * (hi[1] - lo[1]) / height
    for blo, bhi in solids:
        inx = (xc >= blo[0]) & (xc <= bhi[0])
        iny = (yc >= blo[1]) & (yc <= bhi[1])
        mask |= iny[:, None] & inx[None, :]
    return mask


@ti.data_oriented
class Rasteriser:
    """Renders particle quantities onto a ``width`` x ``height`` image of the world rectangle
    ``lo``..``hi`` with smoothing length ``h``.

    Buffers are sized once for ``max_particles`` (fewer particles are padded as spare) and for
    the cell grid; render calls reuse them. ``periodic[a]`` wraps axis a with period
    ``hi[a] - lo[a]`` (the view must then be the periodic domain on that axis). Pixels whose
    total weight sum V W is below ``threshold`` are empty; pixels where the wall weight exceeds
    the fluid weight, or whose centre lies in one of the ``solids`` boxes, are walls.

    The interpolant has no detail finer than h, so the sums are evaluated on a grid of at most
    ``pixels_per_h`` pixels per smoothing length and resized bilinearly (sums first, ratios
    after) to the requested size; ``pixels_per_h=None`` evaluates every output pixel.
    """

    def __init__(self, max_particles: int, lo, hi, width: int, height: int, h: float,
                 periodic=(False, False), solids=(), threshold: float = 0.3,
                 pixels_per_h: float | None = 3.0, reach: int = 2):
        if max_particles < 1:
            raise ValueError("max_particles must be positive")
        if width < 1 or height < 1:
            raise ValueError(f"image size must be positive, got {width}x{height}")
        if not h > 0:
            raise ValueError("smoothing length h must be positive")
        lo = [float(v) for v in lo]
        hi = [float(v) for v in hi]
        if len(lo) != 2 or len(hi) != 2 or not (hi[0] > lo[0] and hi[1] > lo[1]):
            raise ValueError(f"the view needs 2D lo < hi, got {lo}, {hi}")
        self.max_particles = int(max_particles)
        self.lo, self.hi = tuple(lo), tuple(hi)
        self.width, self.height = int(width), int(height)
        self.h = float(h)
        self.threshold = float(threshold)
        self.solids = [(list(a), list(b)) for a, b in (solids or [])]
        iw, ih = self.width, self.height
        if pixels_per_h is not None:
            iw = min(iw, max(8, int(math.ceil((hi[0] - lo[0]) / self.h * pixels_per_h))))
            ih = min(ih, max(8, int(math.ceil((hi[1] - lo[1]) / self.h * pixels_per_h))))
        self.eval_size = (iw, ih)
        support = 2.0 * self.h
        self.reach = int(reach)
        if self.reach < 1:
            raise ValueError("reach must be >= 1")
        cell = support / self.reach
        self.periodic = []
        self.grid = []  # per axis: (origin, cell width, cells)
        for a in range(2):
            length = hi[a] - lo[a]
            k = int(math.floor(length / cell))
            if periodic[a] and k >= 2 * self.reach + 1:
                self.periodic.append(True)
                self.grid.append((lo[a], length / k, k))
            else:
                self.periodic.append(False)
                k = int(math.ceil((length + 2.0 * support) / cell))
                self.grid.append((lo[a] - support, cell, max(k, 1)))
        ncell = self.grid[0][2] * self.grid[1][2]
        n = self.max_particles
        self._x = ti.ndarray(_F, shape=(n, 2))
        self._q = ti.ndarray(_F, shape=(n, 2))
        self._vol = ti.ndarray(_F, shape=n)
        self._kind = ti.ndarray(ti.i32, shape=n)
        self._cell_of = ti.ndarray(ti.i32, shape=n)
        self._slot = ti.ndarray(ti.i32, shape=n)
        self._xs = ti.ndarray(_F, shape=(n, 2))
        self._qs = ti.ndarray(_F, shape=(n, 2))
        self._vs = ti.ndarray(_F, shape=n)
        self._fl = ti.ndarray(_F, shape=n)
        self._count = ti.ndarray(ti.i32, shape=ncell + 1)
        self._start = ti.ndarray(ti.i32, shape=ncell + 1)
        self._out = ti.ndarray(_F, shape=(ih, iw, 4))
        self._solid = solid_mask(self.solids, self.lo, self.hi, self.width, self.height)
        self._solid_eval = solid_mask(self.solids, self.lo, self.hi, iw, ih)
        self._pad_x = np.zeros((n, 2), np.float32)
        self._pad_q = np.zeros((n, 2), np.float32)
        self._pad_v = np.zeros(n, np.float32)
        self._pad_k = np.full(n, SPARE, np.int32)

    def _upload(self, x, values, volumes, kind) -> int:
        x = np.asarray(x)
        n = len(x)
        if n > self.max_particles:
            raise ValueError(f"{n} particles exceed the rasteriser's max_particles "
                             f"{self.max_particles}")
        if x.ndim != 2 or x.shape[1] < 2:
            raise ValueError(f"positions must be (N, 2), got {x.shape}")
        q = np.asarray(values, dtype=np.float32)
        if q.ndim == 1:
            q = q[:, None]
        if len(q) != n or q.shape[1] > 2:
            raise ValueError(f"values must be (N,) or (N, 1|2), got {q.shape}")
        vol = np.asarray(volumes, dtype=np.float32).reshape(-1)
        kd = np.asarray(kind).reshape(-1)
        if len(vol) != n or len(kd) != n:
            raise ValueError("x, values, volumes and kind need the same particle count")
        px, pq, pv, pk = self._pad_x, self._pad_q, self._pad_v, self._pad_k
        px[:n] = x[:, :2]
        pq[:n] = 0.0
        pq[:n, :q.shape[1]] = np.nan_to_num(q, nan=0.0, posinf=0.0, neginf=0.0)
        pv[:n] = np.nan_to_num(vol, nan=0.0, posinf=0.0, neginf=0.0)
        pk[:n] = kd
        pk[n:] = SPARE
        self._x.from_numpy(px)
        self._q.from_numpy(pq)
        self._vol.from_numpy(pv)
        self._kind.from_numpy(pk)
        return n

    def evaluate(self, x, values, volumes, kind) -> np.ndarray:
        """The raw sums on the evaluation grid (``eval_size``), shape (rows, cols, 4):
        sum_f V W, sum_f V W q0, sum_f V W q1, sum_w V W."""
        n = self._upload(x, values, volumes, kind)
        (gx0, cwx, ncx), (gy0, cwy, ncy) = self.grid
        perx, pery = int(self.periodic[0]), int(self.periodic[1])
        _bin_particles(self._x, self._q, self._vol, self._kind, n, self._cell_of, self._slot,
                       self._count, self._start, self._xs, self._qs, self._vs, self._fl,
                       gx0, gy0, cwx, cwy, ncx, ncy, perx, pery)
        iw, ih = self.eval_size
        pw = (self.hi[0] - self.lo[0]) / iw
        ph = (self.hi[1] - self.lo[1]) / ih
        _interpolate(self._start, self._xs, self._qs, self._vs, self._fl, self._out,
                     iw, ih, self.lo[0], self.hi[1], pw, ph, gx0, gy0, cwx,
                     cwy, ncx, ncy, perx, pery, self.hi[0] - self.lo[0],
                     self.hi[1] - self.lo[1], self.h, self.reach)
        return self._out.to_numpy()

    def _masks(self, wf, wa, solid):
        empty = (wf + wa) < self.threshold
        wall = (~empty & (wa > wf)) | solid
        fluid = ~empty & ~wall
        return fluid, wall, empty & ~wall

    def render(self, x, values, volumes, kind, derive=None) -> Raster:
        """Interpolate ``values`` ((N,) or (N, 2)) carried by particles at ``x`` (N, 2) with
        volumes m/rho and kinds ``kind``; returns a :class:`Raster` of the requested size.

        ``derive(value, (dx, dy)) -> field``, when given, turns the normalised channels on the
        evaluation grid (NaN outside the fluid; row 0 at the top) into one derived channel
        (e.g. vorticity by finite differences) before the resize to the output size.
        """
        s = self.evaluate(x, values, volumes, kind)
        iw, ih = self.eval_size
        if derive is not None:
            wf = s[..., 0]
            fluid, _, _ = self._masks(wf, s[..., 3], self._solid_eval)
            with np.errstate(divide="ignore", invalid="ignore"):
                val = s[..., 1:3] / wf[..., None]
            val = np.where(fluid[..., None], val, np.float32(np.nan))
            px = ((self.hi[0] - self.lo[0]) / iw, (self.hi[1] - self.lo[1]) / ih)
            d = np.asarray(derive(val, px), dtype=np.float32)
            d = np.where(np.isfinite(d), d, np.float32(0.0))
            s = np.stack([wf, d * wf, np.zeros_like(wf), s[..., 3]], axis=-1)
        if (iw, ih) != (self.width, self.height):
            s = cv2.resize(s, (self.width, self.height), interpolation=cv2.INTER_LINEAR)
        fluid, wall, empty = self._masks(s[..., 0], s[..., 3], self._solid)
        return Raster(sums=s, fluid=fluid, wall=wall, empty=empty, lo=self.lo, hi=self.hi,
                      channels=1 if derive is not None else 2)
