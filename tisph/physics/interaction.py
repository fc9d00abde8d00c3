"""The fused neighbour pass: one loop over each particle's neighbour list that sums every
enabled pair term (continuity, δ-SPH, pressure, viscosity, wall forces, ...) and every
per-particle term (body force). The term lists are fixed per run and unrolled with
``ti.static``, so a disabled effect is not compiled at all."""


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
    def run(self):
        s = self.state
        for i in range(s.n):
            k = s.kind[i]
            drho = 0.0
            acc = ti.Vector.zero(float, s.dim)
            if k == FLUID or k == INLET or k == OUTLET:
                xi = s.x[i]
                for n in range(self.nbrs.nbr_count[i]):
                    j = self.nbrs.nbr[i, n]
                    xij = self.nbrs.delta(xi, s.x[j])
                    r = xij.norm()
                    gw = self.kernel.grad(xij, r)
                    for t in ti.static(self.density_terms):
                        drho += t.density_rate(i, j, xij, r, gw)
                    for t in ti.static(self.force_terms):
                        acc += t.acceleration(i, j, xij, r, gw)
                for t in ti.static(self.particle_terms):
                    acc += t.particle_acceleration(i)
            s.drho[i] = drho
            s.acc[i] = acc

    def describe(self) -> dict:
        return {"density_terms": [t.name for t in self.density_terms],
                "force_terms": [t.name for t in self.force_terms],
                "particle_terms": [t.name for t in self.particle_terms]}
