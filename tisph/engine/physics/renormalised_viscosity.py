"""Morris viscosity with the Laplacian renormalised on the actual particle arrangement.

The Morris pair sum (``momentum.MorrisViscosity``) approximates ν ∇²v as

    2 ν Σ_b V_b G_ab (v_a − v_b),   G_ab = (r_ab · ∇_a W_ab)/(r_ab² + η²)

Its second moment, λ_a = −(1/d) Σ_b V_b G_ab r_ab², is 1 in the continuum (for η → 0), so
the sum is exact for quadratic fields only where λ_a = 1. On particles it is not: 0.974 on
the square lattice at h = 1.3 Δx (what ``MorrisViscosity`` calibrates for), and something
else on the disordered arrangement a transport velocity or shifting keeps (the lattice
calibration then over- or under-shoots by about 1 %, and that error does not fall with
resolution at fixed h/Δx: measured on Taylor–Green). Here λ_a is computed every step
(``pre_rates``, after the positions moved) and each pair is divided by ½(λ_a + λ_b),
which keeps the pair force antisymmetric (momentum conserved) and makes the viscous term
exact for quadratic velocity fields on any isotropic arrangement, leaving the kernel's
continuum smoothing error O((kh)²), which falls with resolution.

Fluid particles only: wall neighbours (if any) enter the sums like fluid ones.
"""


import taichi as ti

from tisph.engine.fields.state import FLUID
from tisph.engine.physics.effect import Pass
from tisph.engine.physics.momentum import MorrisViscosity


@ti.data_oriented
class RenormalisedMorrisViscosity(MorrisViscosity):
    name = "viscosity"
    doc = "Morris et al. (1997) viscous term, renormalised second moment, mu + mu_T"

    def __init__(self, nu: float, eta2_factor: float = 0.01):
        super().__init__(nu, eta2_factor, calibrate=False)

    def allocate(self, model) -> None:
        self.lam = model.state.add("viscosity_moment", (), self.name,
                                   "second moment lambda of the Morris Laplacian (1 = exact)")

    def setup(self, model) -> None:
        super().setup(model)
        self.nbrs = model.nbrs
        self.kernel = model.kernel
        self.dim = model.dim

    @ti.kernel
    def _moment(self):
        s = self.state
        for i in range(s.n):
            lam = 1.0
            if s.kind[i] == FLUID:
                acc = 0.0
                for n in range(self.nbrs.nbr_count[i]):
                    j = self.nbrs.nbr[i, n]
                    xij = self.nbrs.delta(s.x[i], s.x[j])
                    r = xij.norm()
                    g = xij.dot(self.kernel.grad(xij, r)) / (r * r + self.eta2)
                    acc += s.mass(j) / s.rho[j] * g * r * r
                lam = -acc / self.dim
            self.lam[i] = lam

    def passes(self):
        return [Pass("viscosity_moment", "pre_rates", lambda model, dt: self._moment(),
                     "lambda_a = -(1/d) sum V_b r^2 (r.gradW)/(r^2+eta^2)")]

    @ti.func
    def acceleration(self, i, j, xij, r, gw):
        s = self.state
        mu_a = self.dynamic_viscosity(i)
        mu_b = self.dynamic_viscosity(j)
        scale = 2.0 / (self.lam[i] + self.lam[j])
        return (scale * s.mass(j) * (mu_a + mu_b) / (s.rho[i] * s.rho[j]) * xij.dot(gw)
                / (r * r + self.eta2)) * (self.vel[i] - self.neighbour_velocity(j))

    def describe(self):
        out = super().describe()
        out.update({"doc": self.doc, "form": "morris, renormalised second moment"})
        return out
