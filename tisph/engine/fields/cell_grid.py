"""The uniform cell grid of the neighbour search: cell geometry (minimum image, periodic
wrap, cell of a position) and the counting sort that bins particles by cell (serial on the
CPU, blocked-parallel with an in-cell insertion sort elsewhere; ``engine/fields/neighbours.py``
describes both). A mixin of :class:`~tisph.engine.fields.neighbours.NeighbourSearch`, whose
``__init__`` allocates the fields used here."""

import taichi as ti

from tisph.engine.fields.state import SPARE


@ti.data_oriented
class CellGrid:
    # whether the parallel scatter also sorts the last bin (spare particles): the neighbour
    # search reorders the state by it, so its order matters there (exact resume); a grid
    # that never reads that bin (the renderer's, which parks there every particle out of
    # view, possibly most of them) sets this False and skips an O(k^2) one-thread sort
    sort_last_bin = True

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
        for c in range(self.total_cells + ti.static(1 if self.sort_last_bin else 0)):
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
