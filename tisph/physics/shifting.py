"""Particle shifting: small displacements down the particle-concentration gradient keep the
distribution isotropic (Lind et al. 2012; anti-clumping term of Sun et al. 2017 eq. 22).

    δr_a = −C · 2h · U_ref Δt · Σ_b [1 + 0.2 (W_ab / W(Δx))^4] ∇_a W_ab m_b/ρ_b

The displacement is proportional to U_ref Δt (Lind's A h |u| Δt with the reference speed), so
it vanishes as Δt → 0 and does not depend on the sound speed. Valid for flows without a free
surface (the concentration gradient there would pull the surface apart)."""


import taichi as ti

from ..fields.state import FLUID
from .effect import Effect, Pass


@ti.data_oriented
class ParticleShifting(Effect):
    name = "shifting"
    doc = "particle shifting (Lind 2012 / Sun 2017)"

    def __init__(self, coefficient: float, u_ref: float):
        self.coefficient = float(coefficient)
        self.u_ref = float(u_ref)

    def allocate(self, model) -> None:
        self.shift = model.state.add("shift", (model.dim,), self.name,
                                     "particle shifting displacement of the last step")

    def setup(self, model) -> None:
        self.state = model.state
        self.nbrs = model.nbrs
        self.kernel = model.kernel
        self.w_dx = float(model.kernel.w_numpy(model.dx))
        self.scale = 2.0 * model.h * self.coefficient * self.u_ref

    @ti.kernel
    def _shift(self, dt: float):
        s = self.state
        for i in range(s.n):
            d = ti.Vector.zero(float, s.dim)
            if s.kind[i] == FLUID:
                g = ti.Vector.zero(float, s.dim)
                for n in range(self.nbrs.nbr_count[i]):
                    j = self.nbrs.nbr[i, n]
                    xij = self.nbrs.delta(s.x[i], s.x[j])
                    r = xij.norm()
                    ratio = self.kernel.w(r) / self.w_dx
                    g += (1.0 + 0.2 * ratio ** 4) * self.kernel.grad(xij, r) * s.mass(j) / s.rho[j]
                d = -self.scale * dt * g
            self.shift[i] = d
        for i in range(s.n):
            if s.kind[i] == FLUID:
                x = s.x[i] + self.shift[i]
                x = self.nbrs.wrap(x)
                s.x[i] = x

    def passes(self):
        return [Pass("particle_shifting", "post_drift", lambda model, dt: self._shift(dt),
                     self.doc)]

    def describe(self):
        return {"name": self.name, "doc": self.doc, "coefficient": self.coefficient}
