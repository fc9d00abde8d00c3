"""Sub-particle-scale (SPS) turbulence: the Smagorinsky eddy viscosity, paper eq. 6–7."""

import taichi as ti

from ..fields.state import FLUID, INLET, OUTLET, WALL
from .effect import Effect, Pass


@ti.data_oriented
class SmagorinskyViscosity(Effect):
    """μ_T = ρ (C_S Δ)² √(2 S̄_ij S̄_ij) (paper eq. 7; Lo & Shao 2002), used as μ + μ_T in the
    viscous term of eq. 3. The strain rate comes from the SPH velocity gradient

        (∇v)_a = Σ_b (m_b/ρ_b) (v_b − v_a) ⊗ ∇_a W_ab,   S̄ = ½(∇v + ∇vᵀ),

    with wall particles entering through the wall treatment's no-slip velocity. The field
    ``eddy_viscosity`` holds the kinematic ν_T = μ_T/ρ. C_S = 0.2 and Δ = h (the smoothing
    length) as in the paper; DualSPHysics and GPUSPH use C_S = 0.12 with Δ tied to dx.
    """

    name = "sps"
    doc = "Smagorinsky sub-particle-scale eddy viscosity (paper eq. 6-7)"

    def __init__(self, cs: float = 0.2, filter_width: float | None = None):
        if cs < 0:
            raise ValueError("Smagorinsky constant must be >= 0")
        self.cs = float(cs)
        self.filter_width = filter_width

    def allocate(self, model) -> None:
        self.nu_t = model.state.add("eddy_viscosity", (), self.name,
                                    "kinematic eddy viscosity nu_T (paper eq. 7)")

    def setup(self, model) -> None:
        self.state = model.state
        self.nbrs = model.nbrs
        self.kernel = model.kernel
        self.wall = model.wall
        self.delta = model.h if self.filter_width is None else float(self.filter_width)
        self.coef = (self.cs * self.delta) ** 2

    @ti.func
    def eddy_viscosity(self, i):
        return self.nu_t[i]

    @ti.func
    def strain_rate_magnitude(self, i):
        """√(2 S̄:S̄) of particle i from the SPH velocity gradient."""
        s = self.state
        grad = ti.Matrix.zero(float, s.dim, s.dim)
        for n in range(self.nbrs.nbr_count[i]):
            j = self.nbrs.nbr[i, n]
            xij = self.nbrs.delta(s.x[i], s.x[j])
            r = xij.norm()
            vj = s.v[j]
            if s.kind[j] == WALL:
                vj = self.wall.viscous_velocity(j)
            grad += (s.m[j] / s.rho[j]) * (vj - s.v[i]).outer_product(self.kernel.grad(xij, r))
        sbar = 0.5 * (grad + grad.transpose())
        return ti.sqrt(2.0 * (sbar * sbar).sum())

    @ti.kernel
    def _update(self):
        s = self.state
        for i in range(s.n):
            k = s.kind[i]
            nu = 0.0
            if k == FLUID or k == INLET or k == OUTLET:
                nu = self.coef * self.strain_rate_magnitude(i)
            self.nu_t[i] = nu

    def passes(self):
        return [Pass("smagorinsky_viscosity", "pre_rates", lambda model, dt: self._update(),
                     "nu_T = (C_S Delta)^2 sqrt(2 S:S) (eq. 7)")]

    def describe(self):
        return {"name": self.name, "doc": self.doc, "C_S": self.cs, "Delta": self.delta}
