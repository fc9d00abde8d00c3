"""Uniform cell grid built by counting sort, and a Verlet neighbour list on top of it.

Binning: atomic counts per cell, a prefix sum, a scatter into ``order``. Two ways, with the
same result (inside a cell, particles in ascending index, so that every later summation
order is reproducible and a resumed run is exact):
- ``binning="serial"`` (the CPU default): a serial prefix sum and a serial scatter, 0.1 and
  0.3 ms at 160k particles, cheaper than three parallel loops at ~0.1 ms each on the CPU;
- ``binning="parallel"`` (the GPU default: a serial loop there runs on one GPU thread): a
  blocked prefix sum (block sums, a short serial scan over blocks, block scans), an atomic
  scatter, then an insertion sort inside each cell, which restores the serial order.

Cell size = the list radius = kernel support × (1 + skin), so
that the 3^d neighbouring cells hold every candidate. The list is rebuilt only when it may
miss a pair within the support (or a pass asks for it). ``criterion="absolute"``: when the
largest displacement since the last build exceeds half the skin. ``criterion="relative"``
(the default): past that, only when the displacements of particles in cells at most 2 apart
may differ by more than the skin (bounded by per-cell boxes of the displacements,
``_relative_stale``), or a particle moved farther than ``far_displacement``. Neighbours
that move together (a mean stream, an eddy wider than a few cells) keep their list: at
160k particles the Taylor–Green list lasts about 60 steps instead of 7. A mover that tracks
its per-step displacement (the one-sweep leapfrog) lets the test run only when the slack
it left is spent. A recycled particle (open boundaries) has moved far: it forces a rebuild.
At every rebuild the particle state is reordered by cell (``reorder=True``), which keeps
neighbours close in memory.

The list build (``build``): on the CPU ``"runs"``, which walks the 3^d cells as 3^(d−1) runs
of 3 cells contiguous in memory along axis 0, shifts by the periodic image once per run
instead of a minimum image per candidate, and tests 32 candidates at a time into a bit mask
(a fixed-length loop that LLVM vectorizes) before appending the set bits: 1.8× faster than
``"cells"`` at 160k particles (``benchmarks/sweep_experiments.py listbuild``). ``"cells"``
(one cell, one candidate at a time, branch-free) is the build off the CPU, where the masked
lanes would be serial work.

Padding (``pad``, 8 on the CPU): a row of the list is filled past its count up to a multiple
of ``pad`` with copies of its first neighbour. LLVM vectorizes the sweep's loop over a row
8 entries at a time (AVX2 gathers) and finishes the rest with scalar iterations, each about
3× dearer; a sweep that runs to ``padded(count)`` and treats the padding slots as lying beyond
the support (``beyond``: every term is exactly zero there) skips that scalar tail
(``benchmarks/sweep_experiments.py pad``). On a GPU a row is one thread's serial loop:
``pad`` = 1 there.

Dimension-generic: all loops over axes are ``ti.static``; periodicity is fixed per axis.
"""


import math

import numpy as np
import taichi as ti

from .state import SPARE, ParticleState

PREFIX_BLOCK = 256  # cells per block of the parallel prefix sum
CHUNK = 32  # candidates tested at once into a bit mask by the CPU list build


def _on_cpu() -> bool:
    """Whether Taichi runs on the CPU (where serial binning loops are the cheaper choice)."""
    from ..backend import CPU_ARCHES, current

    cur = current()
    return cur is None or cur.get("actual") in CPU_ARCHES


@ti.data_oriented
class NeighbourSearch:
    chunk = CHUNK  # candidates a bit mask of the CPU build takes (at most 32: a u32)

    def __init__(self, state: ParticleState, lo, hi, periodic, support: float, dx: float,
                 skin: float = 0.15, reorder: bool = True, max_neighbours: int | None = None,
                 binning: str | None = None, pad: int | None = None,
                 build: str | None = None, criterion: str = "relative"):
        dim = state.dim
        if build is None:
            build = "runs" if _on_cpu() else "cells"
        if build not in ("runs", "cells"):
            raise ValueError("build must be 'runs' or 'cells'")
        self.list_build = build
        if criterion not in ("relative", "absolute"):
            raise ValueError("criterion must be 'relative' or 'absolute'")
        self.criterion = criterion
        if pad is None:
            pad = 8 if _on_cpu() else 1
        if pad < 1:
            raise ValueError("pad must be a positive number of list slots")
        self.pad = int(pad)
        if binning is None:
            binning = "serial" if _on_cpu() else "parallel"
        if binning not in ("serial", "parallel"):
            raise ValueError("binning must be 'serial' or 'parallel'")
        self.binning = binning
        self.state = state
        self.dim = dim
        self.lo = [float(v) for v in lo]
        self.hi = [float(v) for v in hi]
        self.periodic = [bool(p) for p in periodic]
        if len(self.lo) != dim or len(self.hi) != dim or len(self.periodic) != dim:
            raise ValueError("lo, hi and periodic need one entry per dimension")
        self.support = float(support)
        self.radius = self.support * (1.0 + skin)
        self.skin = self.radius - self.support
        self.reorder = reorder
        self.length = [self.hi[a] - self.lo[a] for a in range(dim)]
        nc, cell = [], []
        for a in range(dim):
            if self.periodic[a]:
                k = int(math.floor(self.length[a] / self.radius))
                if k < 3:
                    raise ValueError(f"periodic axis {a} is shorter than 3 list radii "
                                     f"({self.length[a]:.4g} < 3×{self.radius:.4g})")
                nc.append(k)
                cell.append(self.length[a] / k)
            else:
                nc.append(max(1, int(math.ceil(self.length[a] / self.radius))))
                cell.append(self.radius)
        self.ncell = nc
        self.cell = cell
        self.total_cells = int(np.prod(nc))
        if max_neighbours is None:
            vol = math.pi * self.radius ** 2 if dim == 2 else 4.0 / 3.0 * math.pi * self.radius ** 3
            max_neighbours = int(1.5 * vol / dx ** dim) + 16
        self.max_neighbours = int(max_neighbours)
        n = state.n
        self.cell_count = ti.field(ti.i32, shape=self.total_cells + 1)
        self.cell_start = ti.field(ti.i32, shape=self.total_cells + 1)
        self.cell_cursor = ti.field(ti.i32, shape=self.total_cells + 1)
        self.particle_cell = ti.field(ti.i32, shape=n)
        self.order = ti.field(ti.i32, shape=n)
        self.x_ref = ti.Vector.field(dim, state.dtype, shape=n)
        self.nbr_count = ti.field(ti.i32, shape=n)
        # one scratch column past the end takes the branch-free writes of non-neighbours;
        # the row is a whole number of padding blocks
        self.width = -(-(self.max_neighbours + 1) // self.pad) * self.pad
        self.nbr = ti.field(ti.i32, shape=(n, self.width))
        # blocked prefix sum of the parallel binning
        self.scan_block = PREFIX_BLOCK
        self.scan_blocks = (self.total_cells + 1 + PREFIX_BLOCK - 1) // PREFIX_BLOCK
        self.block_sum = ti.field(ti.i32, shape=self.scan_blocks)
        self.block_start = ti.field(ti.i32, shape=self.scan_blocks)
        self.overflow = ti.field(ti.i32, shape=())
        self.outside = ti.field(ti.i32, shape=())  # 1 + a particle off the periodic box
        self.max_disp = ti.field(state.dtype, shape=())
        # the staleness test of ``criterion="relative"``: per cell of the last build, the
        # box of its particles' displacements since; the largest |displacement|
        self.disp_lo = ti.Vector.field(dim, state.dtype, shape=self.total_cells)
        self.disp_hi = ti.Vector.field(dim, state.dtype, shape=self.total_cells)
        self.rel_bound = ti.field(state.dtype, shape=())
        # a tracking mover's largest displacement of its last step (``update(tracked)``)
        self.step_disp = ti.field(state.dtype, shape=())
        self.slack = None  # skin − the relative bound, less what the steps since used up
        # pairs in cells three or more apart were 2 cells apart at the build: they cannot
        # come within the support while every particle moved less than half of what is left
        self.far_displacement = 0.5 * (2.0 * min(self.cell) - self.support)
        self.displaced = 0.0  # the largest displacement since binning, at the last update
        self.builds = 0
        self.force_rebuild = True

    # ---------------------------------------------------------------- geometry helpers
    @ti.func
    def delta(self, xi, xj):
        """x_i − x_j, with the minimum-image convention on periodic axes."""
        d = xi - xj
        for a in ti.static(range(self.dim)):
            if ti.static(self.periodic[a]):
                d[a] -= self.length[a] * ti.round(d[a] * (1.0 / self.length[a]))
        return d

    @ti.func
    def padded(self, count):
        """The row length a sweep runs to: ``count`` rounded up to a multiple of ``pad``
        (slots from ``count`` on hold a real neighbour's index; see ``beyond``)."""
        return ti.min((count + self.pad - 1) // self.pad * self.pad, self.width)

    @ti.func
    def beyond(self):
        """A separation vector of length ``radius``, beyond the kernel support: a sweep puts
        it in place of x_ij at a padding slot, where every pair term is then exactly zero."""
        e = ti.Vector.zero(float, self.dim)
        e[0] = self.radius
        return e

    @ti.func
    def wrap(self, x):
        """x brought back into [lo, hi) on the periodic axes (other axes unchanged)."""
        y = x
        for a in ti.static(range(self.dim)):
            if ti.static(self.periodic[a]):
                lo = self.lo[a]
                L = self.length[a]
                y[a] = lo + (x[a] - lo) - L * ti.floor((x[a] - lo) / L)
        return y

    @ti.func
    def cell_of(self, x):
        """The cell holding x, clamped into the grid on every axis: on a periodic axis the
        movers keep x in [lo, hi] (``wrap``; ``build`` refuses a particle outside), and
        clamping, unlike a modulo, keeps a particle's cell and its coordinate consistent
        (x = hi after rounding stays in the last cell), which the per-run image shift of
        the CPU list build relies on."""
        c = ti.Vector.zero(ti.i32, self.dim)
        for a in ti.static(range(self.dim)):
            k = ti.cast(ti.floor((x[a] - self.lo[a]) / self.cell[a]), ti.i32)
            c[a] = ti.min(ti.max(k, 0), self.ncell[a] - 1)
        return c

    @ti.func
    def cell_index(self, c):
        """The linear index of cell c, wrapped on periodic axes (c may be up to one grid
        length off there); −1 when c lies off the grid on a bounded axis."""
        idx = 0
        stride = 1
        inside = True
        for a in ti.static(range(self.dim)):
            k = c[a]
            if ti.static(self.periodic[a]):
                k = (k + self.ncell[a]) % self.ncell[a]
            else:
                if k < 0 or k >= self.ncell[a]:
                    inside = False
            idx += k * stride
            stride *= self.ncell[a]
        return ti.select(inside, idx, -1)

    @ti.func
    def linear(self, c):
        idx = 0
        stride = 1
        for a in ti.static(range(self.dim)):
            idx += c[a] * stride
            stride *= self.ncell[a]
        return idx

    # ---------------------------------------------------------------- counting sort
    @ti.kernel
    def _count(self):
        for c in self.cell_count:
            self.cell_count[c] = 0
            self.cell_cursor[c] = 0
        self.outside[None] = 0
        for i in range(self.state.n):
            c = self.total_cells
            if self.state.kind[i] != SPARE:
                x = self.state.x[i]
                for a in ti.static(range(self.dim)):
                    if ti.static(self.periodic[a]):
                        # round-off of ``wrap`` only: a particle further out would sit in
                        # an edge cell whose runs miss its neighbours across the edge
                        slack = 1e-3 * self.cell[a]
                        if x[a] < self.lo[a] - slack or x[a] > self.hi[a] + slack:
                            self.outside[None] = i + 1
                c = self.linear(self.cell_of(x))
            self.particle_cell[i] = c
            ti.atomic_add(self.cell_count[c], 1)

    @ti.kernel
    def _prefix(self):
        ti.loop_config(serialize=True)
        for c in range(self.total_cells + 1):
            if c == 0:
                self.cell_start[c] = 0
            else:
                self.cell_start[c] = self.cell_start[c - 1] + self.cell_count[c - 1]

    @ti.kernel
    def _scatter(self):
        # serial, so that the order inside a cell (and so every later summation order) is
        # the same on every run: bit-reproducible runs and exact resume
        ti.loop_config(serialize=True)
        for i in range(self.state.n):
            c = self.particle_cell[i]
            slot = ti.atomic_add(self.cell_cursor[c], 1)
            self.order[self.cell_start[c] + slot] = i

    @ti.kernel
    def _prefix_blocked(self):
        nc = self.total_cells + 1
        B = self.scan_block
        for b in range(self.scan_blocks):  # parallel over blocks, serial inside
            t = 0
            for c in range(b * B, ti.min((b + 1) * B, nc)):
                t += self.cell_count[c]
            self.block_sum[b] = t
        ti.loop_config(serialize=True)
        for b in range(self.scan_blocks):  # ~sqrt(cells) entries: short
            if b == 0:
                self.block_start[b] = 0
            else:
                self.block_start[b] = self.block_start[b - 1] + self.block_sum[b - 1]
        for b in range(self.scan_blocks):
            t = self.block_start[b]
            for c in range(b * B, ti.min((b + 1) * B, nc)):
                self.cell_start[c] = t
                t += self.cell_count[c]

    @ti.kernel
    def _scatter_parallel(self):
        for i in range(self.state.n):
            c = self.particle_cell[i]
            slot = ti.atomic_add(self.cell_cursor[c], 1)
            self.order[self.cell_start[c] + slot] = i
        # the atomic slots come in any order: sort each cell by particle index (a cell holds
        # ~10 particles in 2D, ~30 in 3D; insertion sort), which is the serial scatter's order.
        # The last bin holds the spare particles (1,000 in the default BFS): O(k^2) on one
        # thread, the price of keeping the order (and so an exact resume) arch-independent
        for c in range(self.total_cells + 1):
            a = self.cell_start[c]
            for k in range(a + 1, a + self.cell_count[c]):
                v = self.order[k]
                m = k
                while m > a and self.order[m - 1] > v:
                    self.order[m] = self.order[m - 1]
                    m -= 1
                self.order[m] = v

    @ti.kernel
    def _after_permute(self):
        # particle_cell was computed before the permutation: recompute (no atomics needed);
        # one loop, not two (each top-level loop costs a thread-pool start on the CPU)
        for i in range(self.state.n):
            self.order[i] = i
            c = self.total_cells
            if self.state.kind[i] != SPARE:
                c = self.linear(self.cell_of(self.state.x[i]))
            self.particle_cell[i] = c

    # ---------------------------------------------------------------- Verlet list
    @ti.kernel
    def _build_list(self):
        self.overflow[None] = 0
        for i in range(self.state.n):
            cnt = 0
            if self.state.kind[i] != SPARE:
                if ti.static(self.list_build == "runs"):
                    cnt = self._list_runs(i)
                else:
                    cnt = self._list_cells(i)
                if cnt > self.max_neighbours:
                    ti.atomic_max(self.overflow[None], cnt)
            cnt = ti.min(cnt, self.max_neighbours)
            if ti.static(self.pad > 1):
                for k in range(cnt, self.padded(cnt)):
                    self.nbr[i, k] = self.nbr[i, 0]
            self.nbr_count[i] = cnt
            self.x_ref[i] = self.state.x[i]

    @ti.func
    def _list_cells(self, i):
        """Particle i's list from its 3^d cells, one candidate at a time, branch-free: every
        candidate is written, the count advances only for a neighbour (the slot after the
        last one, or the scratch column, takes the rest). Returns the count."""
        r2 = self.radius * self.radius
        cnt = 0
        xi = self.state.x[i]
        ci = self.cell_of(xi)
        for off in ti.static(ti.grouped(ti.ndrange(*([(-1, 2)] * self.dim)))):
            lin = self.cell_index(ci + off)
            if lin >= 0:
                s0 = self.cell_start[lin]
                for s in range(s0, s0 + self.cell_count[lin]):
                    j = self.order[s]
                    d = self.delta(xi, self.state.x[j])
                    self.nbr[i, ti.min(cnt, self.max_neighbours)] = j
                    cnt += ti.select((j != i) & (d.dot(d) < r2), 1, 0)
        return cnt

    @ti.func
    def _list_runs(self, i):
        """Particle i's list (the CPU build): the 3^d cells are walked as 3^(d−1) runs of 3
        cells contiguous along axis 0 (plus the cell across a periodic axis-0 edge), with
        the periodic image shift fixed per run (no minimum image per candidate). A run is
        tested ``CHUNK`` candidates at a time into a bit mask, a loop of fixed length that
        LLVM vectorizes; the set bits, lowest first, are then appended. Returns the count."""
        r2 = self.radius * self.radius
        chunk = ti.static(self.chunk)
        n = self.state.n
        cnt = 0
        xi = self.state.x[i]
        ci = self.cell_of(xi)
        # one runtime loop over the runs (not unrolled: the 3D kernel compiles 9× smaller)
        parts = ti.static(2 if self.periodic[0] else 1)
        for q in range(parts * 3 ** (self.dim - 1)):
            part = q % parts
            o = q // parts
            shift = ti.Vector.zero(float, self.dim)
            row = 0  # the linear index of the run's row: (0, ci[1] + off[1], ...)
            stride = self.ncell[0]
            inside = True
            for a in ti.static(range(1, self.dim)):
                c = ci[a] + o % 3 - 1
                o //= 3
                if ti.static(self.periodic[a]):
                    if c < 0:
                        c += self.ncell[a]
                        shift[a] = -self.length[a]
                    if c >= self.ncell[a]:
                        c -= self.ncell[a]
                        shift[a] = self.length[a]
                else:
                    if c < 0 or c >= self.ncell[a]:
                        inside = False
                row += c * stride
                stride *= self.ncell[a]
            if inside:
                a0 = ti.max(ci[0] - 1, 0)
                a1 = ti.min(ci[0] + 1, self.ncell[0] - 1)
                sh = shift
                if part == 1:  # the cell across the periodic axis-0 edge
                    a1 = -1
                    if ci[0] == 0:
                        a0 = self.ncell[0] - 1
                        a1 = a0
                        sh[0] = -self.length[0]
                    if ci[0] == self.ncell[0] - 1:
                        a0 = 0
                        a1 = 0
                        sh[0] = self.length[0]
                if a1 >= a0:
                    s0 = self.cell_start[row + a0]
                    s1 = self.cell_start[row + a1] + self.cell_count[row + a1]
                    xs = xi - sh
                    base = s0
                    while base < s1:
                        mask = ti.u32(0)
                        if base + chunk <= n:
                            mask = self._near_mask(i, xs, base, s1, r2, False)
                        else:  # the last chunk of the array: reads clamped to it
                            mask = self._near_mask(i, xs, base, s1, r2, True)
                        while mask != 0:
                            low = mask & (~mask + ti.u32(1))
                            b = ti.cast(31 - ti.math.clz(low), ti.i32)  # the bit of the u32 mask
                            j = base + b
                            if ti.static(not self.reorder):
                                j = self.order[base + b]
                            self.nbr[i, ti.min(cnt, self.max_neighbours)] = j
                            cnt += 1
                            mask ^= low
                        base += chunk
        return cnt

    @ti.func
    def _near_mask(self, i, xs, base, s1, r2, clamp: ti.template()):
        """Bit t set when candidate slot base + t (< s1) is a neighbour of particle i at
        xs (its position less the run's periodic shift). Unclamped, the slots are read
        straight from memory (contiguous vector loads when reordered, 0.65–0.78× the time
        of the clamped gathers, ``benchmarks/results/sweep_experiments.md`` §10); the caller
        clamps only the chunk that would run past the last particle."""
        mask = ti.u32(0)
        for t in range(ti.static(self.chunk)):
            s = base + t
            if ti.static(clamp):
                s = ti.min(s, self.state.n - 1)
            j = s
            if ti.static(not self.reorder):
                j = self.order[s]
            d = xs - self.state.x[j]
            near = (base + t < s1) & (j != i) & (d.dot(d) < r2)
            mask |= ti.select(near, ti.u32(1) << ti.u32(t), ti.u32(0))
        return mask

    @ti.kernel
    def _max_displacement(self) -> float:
        m = 0.0
        for i in range(self.state.n):
            if self.state.kind[i] != SPARE:
                d = self.delta(self.state.x[i], self.x_ref[i])
                ti.atomic_max(m, d.norm())
        return m

    def bin(self) -> None:
        """Counting sort of the particles into cells (``order``, ``cell_start``, ``cell_count``)."""
        self._count()
        if self.binning == "serial":
            self._prefix()
            self._scatter()
        else:
            self._prefix_blocked()
            self._scatter_parallel()

    def build(self) -> None:
        """Bin, optionally reorder the particle state by cell, and rebuild the Verlet list."""
        self.bin()
        off = int(self.outside[None])
        if off:
            raise RuntimeError(
                f"particle {off - 1} lies outside the box on a periodic axis: whatever moves "
                "particles must bring them back into [lo, hi) with NeighbourSearch.wrap")
        if self.reorder:
            self.state.permute(self.order)
            self._after_permute()
        self._build_list()
        self.builds += 1
        self.force_rebuild = False
        self.displaced = 0.0
        self.slack = None
        over = int(self.overflow[None])
        if over:
            from ..errors import InstabilityError

            raise InstabilityError(
                f"neighbour list overflow: a particle has {over} neighbours within "
                f"{self.radius:.4g}, the list holds {self.max_neighbours}; particles are "
                "clumping (check the pressure and dt) or raise max_neighbours",
                {"check": "neighbour_overflow", "count": over})

    @ti.func
    def unlinear(self, c):
        """The cell of linear index c (inverse of ``linear``)."""
        v = ti.Vector.zero(ti.i32, self.dim)
        r = c
        for a in ti.static(range(self.dim)):
            v[a] = r % self.ncell[a]
            r //= self.ncell[a]
        return v

    @ti.kernel
    def _relative_stale(self) -> ti.i32:
        """Whether the list may miss a pair now within the support, judged by relative
        displacements (``criterion="relative"``); 1 if so.

        Particles keep the cells of the last build (``cell_start``, ``cell_count``). With
        d the displacement since the build and B_c the box of the d of cell c's particles,
        a pair (a, b) in cells c, c' has |d_a − d_b| ≤ |max(hi_c − lo_c', hi_c' − lo_c)|.
        A pair within the support now but not in the list (farther than the list radius at
        the build) has |d_a − d_b| > skin. So the list holds every pair within the support
        if that bound is ≤ skin for every two non-empty cells at most 2 cells apart (pairs
        farther apart were at least 2 cells, 2 list radii, apart) and every particle moved
        less than ``far_displacement``. A flow that carries neighbours along together
        (a mean stream, a smooth eddy) then keeps its list for many more steps than the
        absolute test 2 max|d| ≤ skin allows, which it never rebuilds more often than.
        A particle spare at the build that takes part now makes the list stale too."""
        s = self.state
        md = 0.0
        for c in range(self.total_cells):
            lo = ti.Vector([1e30] * self.dim, dt=float)  # an empty cell: an empty box
            hi = -lo
            cmd = 0.0
            a = self.cell_start[c]
            for k in range(a, a + self.cell_count[c]):
                i = k
                if ti.static(not self.reorder):
                    i = self.order[k]
                if s.kind[i] != SPARE:  # parked since the build: in no pass, any distance
                    d = self.delta(s.x[i], self.x_ref[i])
                    lo = ti.min(lo, d)
                    hi = ti.max(hi, d)
                    cmd = ti.max(cmd, d.dot(d))
            self.disp_lo[c] = lo
            self.disp_hi[c] = hi
            ti.atomic_max(md, cmd)
        stale = 0
        a = self.cell_start[self.total_cells]
        for k in range(a, a + self.cell_count[self.total_cells]):
            i = k
            if ti.static(not self.reorder):
                i = self.order[k]
            if s.kind[i] != SPARE:
                ti.atomic_max(stale, 1)
        bound = 0.0
        half = ti.static((5 ** self.dim) // 2)  # the offset 0; the rest pair up as ±o
        for c in range(self.total_cells):
            cc = self.unlinear(c)
            lo = self.disp_lo[c]
            hi = self.disp_hi[c]
            worst = 0.0
            for q in range(half, 5 ** self.dim):
                cj = cc
                o = q
                for ax in ti.static(range(self.dim)):
                    cj[ax] += o % 5 - 2
                    o //= 5
                lin = self.cell_index(cj)
                if lin >= 0:
                    # at most the largest |d_a − d_b| of the two cells; < 0 (→ 0) when
                    # either is empty, ≥ 0 otherwise (the two widths sum to ≥ 0)
                    gap = ti.max(ti.max(hi - self.disp_lo[lin], self.disp_hi[lin] - lo), 0.0)
                    worst = ti.max(worst, gap.dot(gap))
            ti.atomic_max(bound, worst)
        md = ti.sqrt(md)
        bound = ti.sqrt(bound)
        self.rel_bound[None] = bound
        if bound > self.skin:
            stale = 1
        if md > self.far_displacement:
            stale = 1
        return stale

    @ti.func
    def displacement(self, i, x):
        """|x − x_ref| of particle i, for a mover that tracks the largest displacement itself
        and stores it in ``max_disp``; see ``update(tracked=True)``."""
        return self.delta(x, self.x_ref[i]).norm()

    def update(self, tracked: bool = False) -> bool:
        """Rebuild when stale; returns True when it rebuilt. With ``tracked`` the largest
        displacement is the one the integrator folded into ``max_disp`` while moving the
        particles (valid only when nothing else moved them), which saves a kernel.

        While 2 max|d| ≤ skin the list is fresh under either criterion and nothing more
        runs; past that, ``criterion="relative"`` runs the cell test of
        ``_relative_stale`` (0.8 ms at 160k particles in a slow hour) before it rebuilds,
        unless a tracking mover's slack says the last test still holds."""
        disp = float(self.max_disp[None]) if tracked else self._max_displacement()
        if tracked and self.slack is not None:  # every step since the test spends slack
            self.slack -= 2.0 * float(self.step_disp[None])
        stale = self.force_rebuild or 2.0 * disp > self.skin
        if stale and not self.force_rebuild and self.criterion == "relative":
            stale = self._relative_stale_since(tracked, disp)
        if stale:
            self.build()
            return True
        self.displaced = disp
        return False

    def _relative_stale_since(self, tracked: bool, disp: float) -> bool:
        """The relative test, run only when the slack it left has been used up: a step
        that moves every particle by at most δ (``step_disp``, tracked) grows any
        |d_a − d_b| by at most 2δ, so a test that found the bound ``skin − slack`` holds
        until the steps since have spent the slack."""
        if (tracked and self.slack is not None and self.slack >= 0.0
                and disp <= self.far_displacement):
            return False
        stale = bool(self._relative_stale())
        self.slack = (self.skin - float(self.rel_bound[None])) if tracked else None
        return stale

    def cell_reach(self, radius: float) -> int:
        """How many cells on each side of a point's cell hold every particle within
        ``radius`` of it, the particles having moved up to ``displaced`` since binning."""
        return max(1, int(math.ceil((radius + self.displaced) / min(self.cell))))

    def state_dict(self) -> dict:
        """The list as it is, so that a resumed run sums in the same order."""
        return {"nbr": self.nbr.to_numpy(), "nbr_count": self.nbr_count.to_numpy(),
                "x_ref": self.x_ref.to_numpy(), "order": self.order.to_numpy(),
                "cell_start": self.cell_start.to_numpy(),
                "cell_count": self.cell_count.to_numpy(),
                "particle_cell": self.particle_cell.to_numpy(), "builds": self.builds}

    def load_state_dict(self, d: dict) -> None:
        """Load a saved list. A list saved with another row width (another ``pad`` or
        ``max_neighbours``, or an older tisph) is not loaded: the next step rebuilds it,
        which is correct but sums in another order than the run that saved it."""
        self.builds = int(d["builds"])
        if tuple(d["nbr"].shape) != tuple(self.nbr.shape):
            self.force_rebuild = True
            return
        for k in ("nbr", "nbr_count", "x_ref", "order", "cell_start", "cell_count",
                  "particle_cell"):
            f = getattr(self, k)
            f.from_numpy(d[k].astype(f.to_numpy().dtype))
        self.force_rebuild = False
        self.displaced = self.far_displacement  # not saved: the most the criteria allow
        self.slack = None

    def describe(self) -> dict:
        return {"cells": self.ncell, "cell_size": self.cell, "list_radius": self.radius,
                "skin": self.skin, "max_neighbours": self.max_neighbours,
                "periodic": self.periodic, "reorder": self.reorder, "binning": self.binning,
                "pad": self.pad, "list_build": self.list_build, "criterion": self.criterion}
