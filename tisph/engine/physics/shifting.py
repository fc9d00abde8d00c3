"""Particle shifting: small displacements down the particle-concentration gradient keep the
distribution isotropic (Lind et al. 2012; the anti-clumping form of Sun et al. 2017, eq. 22):

    δr_a = −C · 2h · U_ref Δt · Σ_b [1 + 0.2 (W_ab / W(Δx))^4] ∇_a W_ab m_b/ρ_b

The displacement is proportional to U_ref Δt (Lind's A h |u| Δt with the reference speed), so
it vanishes as Δt → 0 and does not depend on the sound speed. With C = 2 it is Sun et al.'s
δr = −CFL · Ma · (2h)² · ∇C (CFL = c Δt/h, Ma = U/c): 2 · 2h · U Δt = CFL · Ma · 4h². Valid
for flows without a free surface (the concentration gradient there would pull the surface
apart).

Why shifting lowers the dissipation: the decay of a nearly inviscid vortex in weakly
compressible SPH comes from particle disorder (pressure-gradient noise), not from the
viscous term (``benchmarks/results/numerical_dissipation.md``); the stronger the shifting
keeps the particles ordered, the less energy the noise drains.

Taylor correction (``correct=True``, the default). A shifted particle carries the velocity
and density of the place it left; uncorrected, the shift advects the fields by −δr, an error
of first order in δr that acts as a diffusion where the fields have gradients (a wall's shear
layer). The fields are moved with the particle to first order (Xu, Stansby & Laurence 2009;
Lind et al. 2012, eq. 10):

    v_a ← v_a + (δr_a · ∇) v_a,   ρ_a ← ρ_a + δr_a · ∇ρ_a,

with the difference gradients ∇φ_a = Σ_b (φ_b − φ_a) ∇_a W_ab m_b/ρ_b; a wall neighbour lends
its no-slip ghost velocity (Adami et al. 2012) and its extrapolated density.

Boundaries (measured on the laminar step, Re_D = 100, 20 and 30 across):
- a particle with an inflow-buffer neighbour is not shifted. The buffer's particles keep
  their lattice rows and do not shift, so the concentration gradient next to it is
  one-sided; shifted there, particles next to the inlet walls clumped or went through the
  wall within t = 5-13.
- with ``along_walls`` a particle next to a wall is shifted along it only: the component
  along the walls' share of the kernel-gradient sum Σ_wall ∇W m/ρ (the wall normal) is
  removed, as Lind et al. 2012 do at free surfaces. On the laminar step, with the normal
  component (even only its part away from the wall) particles next to the inlet walls still
  went through them by t = 34; along the walls only, the run is steady (batch means of x_R
  within 0.5 %) and its bubble 8 % short of Erturk's instead of 17.5 % unshifted. In the
  lid-driven cavity at Re = 1000, 80², it is the other way round: along the walls only, a
  particle went through the wall at the lid's corner by t = 0.12; with the full shift the
  run is stable and meets Ghia et al. to 0.02 U. So it is the scene's choice."""


import taichi as ti

from tisph.engine.fields.state import FLUID, INLET, SPARE, WALL
from tisph.engine.physics.effect import Effect, Pass


@ti.data_oriented
class ParticleShifting(Effect):
    name = "shifting"
    doc = "particle shifting (Lind 2012 / Sun 2017), Taylor-corrected fields"

    def __init__(self, coefficient: float, u_ref: float, correct: bool = True,
                 along_walls: bool = False):
        self.coefficient = float(coefficient)
        self.u_ref = float(u_ref)
        self.correct = bool(correct)
        self.along_walls = bool(along_walls)

    def allocate(self, model) -> None:
        self.shift = model.state.add("shift", (model.dim,), self.name,
                                     "particle shifting displacement of the last step")
        if self.correct:
            d = model.dim
            self.dv = model.state.add("shift_dv", (d,), self.name,
                                      "velocity correction (δr · ∇) v of the last shift")
            self.drho = model.state.add("shift_drho", (), self.name,
                                        "density correction δr · ∇ρ of the last shift")

    def setup(self, model) -> None:
        self.state = model.state
        self.nbrs = model.nbrs
        self.kernel = model.kernel
        self.wall = model.wall
        self.w_dx = float(model.kernel.w_numpy(model.dx))
        self.scale = 2.0 * model.h * self.coefficient * self.u_ref

    @ti.kernel
    def _shift(self, dt: float):
        s = self.state
        for i in range(s.n):
            d = ti.Vector.zero(float, s.dim)
            if s.kind[i] == FLUID:
                g = ti.Vector.zero(float, s.dim)
                gv = ti.Matrix.zero(float, s.dim, s.dim)
                grho = ti.Vector.zero(float, s.dim)
                gwall = ti.Vector.zero(float, s.dim)
                at_inlet = 0
                xi = s.x[i]
                cnt = self.nbrs.nbr_count[i]
                # branch-free over the padded row, so that the loop vectorises (a load in a
                # branch stops it; ``walls.py``): a spare neighbour or a padding slot (beyond
                # the support) adds zero
                for n in range(self.nbrs.padded(cnt)):
                    j = self.nbrs.nbr[i, n]
                    kj = s.kind[j]
                    at_inlet = ti.max(at_inlet, ti.select(kj == INLET, 1, 0))
                    xij = self.nbrs.delta(xi, s.x[j])
                    if ti.static(self.nbrs.pad > 1):
                        xij = ti.select(n < cnt, xij, self.nbrs.beyond())
                    r = xij.norm()
                    ratio = self.kernel.w(r) / self.w_dx
                    live = ti.select(kj != SPARE, 1.0, 0.0)
                    gw = (live * s.mass(j) / s.rho[j]) * self.kernel.grad(xij, r)
                    g += (1.0 + 0.2 * ratio ** 4) * gw
                    if ti.static(self.along_walls):
                        gwall += ti.select(kj == WALL, 1.0, 0.0) * gw
                    if ti.static(self.correct):
                        vj = self.wall.neighbour_velocity(j, s.v)
                        gv += (vj - s.v[i]).outer_product(gw)
                        grho += (s.rho[j] - s.rho[i]) * gw
                d = -self.scale * dt * g
                if at_inlet > 0:
                    d = ti.Vector.zero(float, s.dim)
                # next to a wall, along it only: the walls' share of the kernel-gradient sum
                # points at them (the wall normal)
                if ti.static(self.along_walls):
                    nw = gwall.norm()
                    if nw > 0.0:
                        d -= d.dot(gwall) / (nw * nw) * gwall
                if ti.static(self.correct):
                    self.dv[i] = gv @ d
                    self.drho[i] = grho.dot(d)
            self.shift[i] = d
        # the shifts, folded into the list's displacement test after the drift's
        md = self.nbrs.max_disp[None]
        sd = 0.0
        for i in range(s.n):
            if s.kind[i] == FLUID:
                x = self.nbrs.wrap(s.x[i] + self.shift[i])
                s.x[i] = x
                ti.atomic_max(md, self.nbrs.displacement(i, x))
                ti.atomic_max(sd, self.shift[i].norm())
                if ti.static(self.correct):
                    s.v[i] += self.dv[i]
                    s.rho[i] += self.drho[i]
        self.nbrs.max_disp[None] = md
        self.nbrs.step_disp[None] += sd

    def passes(self):
        return [Pass("particle_shifting", "post_drift", lambda model, dt: self._shift(dt),
                     self.doc, tracks_displacement=True)]

    def describe(self):
        return {"name": self.name, "doc": self.doc, "coefficient": self.coefficient,
                "taylor_correction": self.correct, "along_walls": self.along_walls}
