"""δ-SPH density diffusion (Molteni & Colagrossi 2009)."""

from __future__ import annotations

import taichi as ti

from tisph.engine.fields.state import WALL
from tisph.engine.physics.effect import Effect


@ti.data_oriented
class DensityDiffusion(Effect):
    """D_a = 2 δ h c_0 Σ_b (ρ_a − ρ_b) (r_ab · ∇_a W_ab)/(r_ab² + η²) · m_b/ρ_b
    (Molteni & Colagrossi 2009, eq. 11), added to dρ_a/dt; δ = 0.1 by default. It damps the
    high-frequency pressure noise of weakly compressible SPH without changing the mean flow.
    Wall particles take part only when the wall treatment gives them a density."""

    name = "density_diffusion"
    doc = "delta-SPH density diffusion (Molteni & Colagrossi 2009)"

    def __init__(self, delta: float = 0.1, include_walls: bool = True):
        if delta < 0:
            raise ValueError("density_diffusion delta must be >= 0")
        self.delta = float(delta)
        self.include_walls = include_walls

    def setup(self, model) -> None:
        self.state = model.state
        self.coef = 2.0 * self.delta * model.h * model.eos.c0
        self.eta2 = 0.01 * model.h ** 2
        self.dens = model.dissipation_density  # rho^n, or rho^{n-1} under physics/verlet.py

    def density_terms(self):
        return [self]

    @ti.func
    def density_rate(self, i, j, xij, r, gw):
        s = self.state
        # one division a pair (divisions dominate the cost of a pair term)
        d = (self.coef * (self.dens[i] - self.dens[j]) * xij.dot(gw) * s.mass(j)
             / ((r * r + self.eta2) * s.rho[j]))
        if ti.static(not self.include_walls):
            d = ti.select(s.kind[j] == WALL, 0.0, d)
        return d

    def describe(self):
        return {"name": self.name, "doc": self.doc, "delta": self.delta}
