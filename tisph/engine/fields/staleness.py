"""When the Verlet list must be rebuilt: the absolute criterion (the largest displacement
against half the skin) and the relative one (per-cell boxes of the displacements since the
build, bounded for cells at most two apart; ``engine/fields/neighbours.py``). A mixin of
:class:`~tisph.engine.fields.neighbours.NeighbourSearch`."""

import math

import taichi as ti

from tisph.engine.fields.state import SPARE


@ti.data_oriented
class ListStaleness:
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
        unless a tracking mover's slack says the last test still holds. A particle that
        joined the flow since the build (``joined_since_build``) is in no list near where it
        is: past the absolute criterion the list is rebuilt without a test.

        When the last step's end found that this step cannot make the list stale
        (``plan``), nothing is read from the device: the step's end accounts for it."""
        self.built_this_step = False
        if self.fresh_next and not self.force_rebuild:
            return False
        if tracked:
            if self.host is not None:  # this step's moves and joins, in one read
                h = self.host.fetch()
                disp, step = h["nbrs.max_disp"], h["nbrs.step_disp"]
                if any(h[k] for k in self.join_slots):
                    self.joined_since_build = True
            else:
                disp, step = float(self.max_disp[None]), float(self.step_disp[None])
        else:
            disp, step = self._max_displacement(), 0.0
        if tracked and self.slack is not None:  # every step since the test spends slack
            self.slack -= 2.0 * step
        stale = self.force_rebuild or 2.0 * disp > self.skin
        if stale and not self.force_rebuild and self.criterion == "relative":
            stale = self.joined_since_build or self._relative_stale_since(tracked, disp)
        if stale:
            self.build(check=self.host is None)
            return True
        self.displaced = disp
        return False

    def after_step(self, host, tracked: bool) -> None:
        """The step's end, from the fetched scalars: the last build's flags, and for a step
        whose update read nothing, its joins, slack and displacement."""
        self.check_build(int(host["nbrs.outside"]), int(host["nbrs.overflow"]))
        if not self.fresh_next or self.force_rebuild:
            return  # the update read and accounted for this step
        if not self.built_this_step and any(host[k] for k in self.join_slots):
            self.joined_since_build = True
        if tracked and self.slack is not None:
            self.slack -= 2.0 * host["nbrs.step_disp"]
        self.displaced = host["nbrs.max_disp"]

    def plan(self, bound: float | None) -> None:
        """Whether the next step can skip its staleness test: its particles move at most
        ``bound`` (None: unknown), so the list stays fresh if 2 (max|d| + bound) ≤ skin, or
        under the relative criterion if the slack left covers 2 bound and the far limit
        holds, and no particle can join the flow (a join makes the test rebuild). The same
        decision the test would make after the step, made before it; the bound carries a
        1 % margin for the rounding of the positions."""
        self.fresh_next = False
        if bound is None or self.force_rebuild or self.host is None:
            return
        d = self.host["nbrs.max_disp"] if not self.built_this_step else 0.0
        b = 1.01 * bound + 1e-6 * self.skin
        if 2.0 * (d + b) <= self.skin:
            self.fresh_next = True
        elif (self.criterion == "relative" and not self.join_slots
              and self.slack is not None and self.slack - 2.0 * b >= 0.0
              and d + b <= self.far_displacement):
            self.fresh_next = True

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
