"""The Verlet list built on the cell grid: the CPU's run-wise, bit-masked build and the
one-candidate build used off the CPU, with the padded rows the sweeps vectorize over
(``engine/fields/neighbours.py`` describes both). A mixin of
:class:`~tisph.engine.fields.neighbours.NeighbourSearch`."""

import taichi as ti

from tisph.engine.fields.state import SPARE


@ti.data_oriented
class ListBuild:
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

    def build(self, check: bool = True) -> None:
        """Bin, optionally reorder the particle state by cell, and rebuild the Verlet list.
        ``check``: read the off-box and overflow flags now (else the step's end does, from
        the host scalars: ``check_build``)."""
        self.bin()
        if check:
            self._check_outside(int(self.outside[None]))
        if self.reorder:
            self.state.permute(self.order)
            self._after_permute()
        self._build_list()
        self.builds += 1
        self.force_rebuild = False
        self.joined_since_build = False
        self.displaced = 0.0
        self.slack = None
        self.built_this_step = True
        if check:
            self._check_overflow(int(self.overflow[None]))

    def check_build(self, outside: int, overflow: int) -> None:
        """The flags of the last build, read with the step's other scalars."""
        self._check_outside(outside)
        self._check_overflow(overflow)

    @staticmethod
    def _check_outside(off: int) -> None:
        if off:
            raise RuntimeError(
                f"particle {off - 1} lies outside the box on a periodic axis: whatever moves "
                "particles must bring them back into [lo, hi) with NeighbourSearch.wrap")

    def _check_overflow(self, over: int) -> None:
        if over:
            from tisph.base.errors import InstabilityError

            raise InstabilityError(
                f"neighbour list overflow: a particle has {over} neighbours within "
                f"{self.radius:.4g}, the list holds {self.max_neighbours}; particles are "
                "clumping (check the pressure and dt) or raise max_neighbours",
                {"check": "neighbour_overflow", "count": over})
