"""The neighbour passes: a density pass that sums every enabled density-rate pair term
(continuity, δ-SPH) and a force pass that sums every force pair term (pressure, viscosity,
wall forces, ...) and per-particle term (body force). The term lists are fixed per run and
unrolled with ``ti.static``, so a disabled effect is not compiled at all.

Two passes, not one, because the density must be advanced with the half-step velocity
*before* the pressure of the new positions is evaluated (see ``integrator.py``)."""


import taichi as ti

from ..fields.state import FLUID, INLET, OUTLET


@ti.data_oriented
class FusedInteraction:
    def __init__(self, model, density_terms: list, force_terms: list, particle_terms: list):
        self.state = model.state
        self.nbrs = model.nbrs
        self.kernel = model.kernel
        self.density_terms = list(density_terms)
        self.force_terms = list(force_terms)
        self.particle_terms = list(particle_terms)

    @ti.kernel
    def density_pass(self):
        s = self.state
        for i in range(s.n):
            k = s.kind[i]
            drho = 0.0
            if k == FLUID or k == INLET or k == OUTLET:
                xi = s.x[i]
                for n in range(self.nbrs.nbr_count[i]):
                    j = self.nbrs.nbr[i, n]
                    xij = self.nbrs.delta(xi, s.x[j])
                    r = xij.norm()
                    gw = self.kernel.grad(xij, r)
                    for t in ti.static(self.density_terms):
                        drho += t.density_rate(i, j, xij, r, gw)
            s.drho[i] = drho

    @ti.kernel
    def force_pass(self):
        s = self.state
        for i in range(s.n):
            k = s.kind[i]
            acc = ti.Vector.zero(float, s.dim)
            if k == FLUID or k == INLET or k == OUTLET:
                xi = s.x[i]
                for n in range(self.nbrs.nbr_count[i]):
                    j = self.nbrs.nbr[i, n]
                    xij = self.nbrs.delta(xi, s.x[j])
                    r = xij.norm()
                    gw = self.kernel.grad(xij, r)
                    for t in ti.static(self.force_terms):
                        acc += t.acceleration(i, j, xij, r, gw)
                for t in ti.static(self.particle_terms):
                    acc += t.particle_acceleration(i)
            s.acc[i] = acc

    def describe(self) -> dict:
        return {"density_terms": [t.name for t in self.density_terms],
                "force_terms": [t.name for t in self.force_terms],
                "particle_terms": [t.name for t in self.particle_terms]}
