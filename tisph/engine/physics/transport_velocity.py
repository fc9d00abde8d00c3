"""Transport-velocity formulation (Adami, Hu & Adams 2013, J. Comput. Phys. 241, 292-307)
and the summation density it is used with.

Particles are advected with a transport velocity ṽ instead of their momentum velocity v:

    ṽ_a = v_a + Δt/2 · ã_a,      ã_a = −(p_b/m_a) Σ_b (V_a² + V_b²) ∇_a W_ab

with V = m/ρ the particle volume and p_b a constant background pressure. ã is the
acceleration a uniform pressure p_b would exert; it vanishes on a uniform particle
distribution and otherwise pushes particles from crowded to sparse regions, so it keeps the
arrangement isotropic without the background pressure entering the momentum equation (a
background pressure in the equation of state does the same, but adds a spurious force
p_b Σ (1/ρ_a² + 1/ρ_b²) m ∇W to every particle of a disordered arrangement, which dissipates
the flow: measured on Taylor-Green, see ``cases/taylor_green.py``).

Moving with ṽ, the momentum equation gains the divergence of A = ρ v ⊗ (ṽ − v):

    dv_a/dt += (1/m_a) Σ_b (V_a² + V_b²) · ½ (A_a + A_b) · ∇_a W_ab

In this code's kick-drift-kick scheme (``integrator.py``) the drift moves particles by
Δt v^{n+½}; the transport correction adds Δt (ṽ − v) = ½ Δt² ã^n in a ``post_drift`` pass,
which is Adami's scheme (ṽ^{n+½} = v^{n+½} + ½ Δt ã^n, x^{n+1} = x^n + Δt ṽ^{n+½}). ã is
evaluated after every force pass (``post_rates``), at the new positions.

With continuity density (``density="continuity"``) the particles' density follows the
transport motion (ALE form, dρ/dt following ṽ = −ρ ∇·v + (ṽ − v)·∇ρ):

    dρ_a/dt += (ṽ_a − v_a) · Σ_b (ρ_b − ρ_a) ∇_a W_ab V_b

(the continuity equation then needs ``volume.VolumeConstraint`` in a closed domain: its mean
drifts, see there).

:class:`SummationDensityEOS` instead sets ρ_a = m_a Σ_b W_ab (self term included, up to the
lattice normalisation below) before the pressure is evaluated, which is
what Adami et al. use.
"""


import math

import numpy as np
import taichi as ti

from tisph.engine.fields.state import FLUID
from tisph.engine.physics.effect import Effect, Pass
from tisph.engine.physics.eos import TaitEOS


@ti.data_oriented
class TransportVelocity(Effect):
    name = "transport_velocity"
    doc = "transport-velocity formulation (Adami, Hu & Adams 2013)"

    def __init__(self, p_background: float, stress: bool = True, ale_density: bool = False,
                 dt_coefficient: float = 0.25):
        if p_background < 0:
            raise ValueError("transport background pressure must be >= 0")
        self.p_background = float(p_background)
        self.stress = bool(stress)
        self.ale_density = bool(ale_density)
        self.dt_coefficient = float(dt_coefficient)

    def allocate(self, model) -> None:
        d = model.dim
        self.a_bg = model.state.add("tv_acc", (d,), self.name,
                                    "background-pressure acceleration ã of the transport velocity")
        self.dv = model.state.add("tv_dv", (d,), self.name,
                                  "transport minus momentum velocity (ṽ − v) of the last drift")

    def setup(self, model) -> None:
        self.state = model.state
        self.nbrs = model.nbrs
        self.kernel = model.kernel
        self.h = model.h
        self.amax = ti.field(model.state.dtype, shape=())
        model.host.watch(f"{self.name}.amax", self.amax)
        self.host = model.host

    # ------------------------------------------------------------ passes
    @ti.kernel
    def _background(self):
        s = self.state
        self.amax[None] = 0.0
        for i in range(s.n):
            a = ti.Vector.zero(float, s.dim)
            if s.kind[i] == FLUID:
                vi = s.m[i] / s.rho[i]
                for n in range(self.nbrs.nbr_count[i]):
                    j = self.nbrs.nbr[i, n]
                    xij = self.nbrs.delta(s.x[i], s.x[j])
                    r = xij.norm()
                    vj = s.mass(j) / s.rho[j]
                    a += (vi * vi + vj * vj) * self.kernel.grad(xij, r)
                a *= -self.p_background / s.m[i]
                ti.atomic_max(self.amax[None], a.norm())
            self.a_bg[i] = a

    @ti.kernel
    def _drift(self, dt: float):
        s = self.state
        for i in range(s.n):
            dv = ti.Vector.zero(float, s.dim)
            if s.kind[i] == FLUID:
                dv = 0.5 * dt * self.a_bg[i]
                x = s.x[i] + dt * dv
                x = self.nbrs.wrap(x)
                s.x[i] = x
            self.dv[i] = dv

    def passes(self):
        return [
            Pass("transport_drift", "post_drift", lambda model, dt: self._drift(dt),
                 "x += dt (v~ - v) = dt^2/2 a~ (transport velocity, Adami 2013)"),
            Pass("transport_background", "post_rates", lambda model, dt: self._background(),
                 "a~ = -p_b/m_a sum (V_a^2 + V_b^2) grad W (Adami 2013)"),
        ]

    # ------------------------------------------------------------ pair terms
    def force_terms(self):
        return [self] if self.stress else []

    @ti.func
    def acceleration(self, i, j, xij, r, gw):
        s = self.state
        vi = s.m[i] / s.rho[i]
        vj = s.mass(j) / s.rho[j]
        # (A . gradW)_k = rho v_k ((v~ - v) . gradW)
        ai = s.rho[i] * s.v[i] * self.dv[i].dot(gw)
        aj = s.rho[j] * s.v[j] * self.dv[j].dot(gw)
        return (vi * vi + vj * vj) / s.m[i] * 0.5 * (ai + aj)

    def density_terms(self):
        return [_AleDensity(self)] if self.ale_density else []

    def dt_limits(self):
        return [("transport", self._dt)]

    def _dt(self, model, reductions):
        a = self.host[f"{self.name}.amax"]
        if a <= 0:
            return float("inf")
        return self.dt_coefficient * math.sqrt(self.h / a)

    def describe(self):
        return {"name": self.name, "doc": self.doc, "p_background": self.p_background,
                "stress": self.stress, "ale_density": self.ale_density}


@ti.data_oriented
class _AleDensity:
    name = "transport_velocity_ale_density"

    def __init__(self, tv):
        self.tv = tv

    @ti.func
    def density_rate(self, i, j, xij, r, gw):
        s = self.tv.state
        return (s.rho[j] - s.rho[i]) * s.mass(j) / s.rho[j] * self.tv.dv[i].dot(gw)


@ti.data_oriented
class SummationDensityEOS(TaitEOS):
    """Tait equation of state (``eos.py``) evaluated at the summation density

        ρ_a = m_a Σ_b W_ab / (Δx^d Σ_lattice W)

    (self term included). The normalisation by the kernel sum over the square lattice of
    spacing Δx makes a particle of mass ρ0 Δx^d on the start lattice have ρ = ρ0 exactly, so
    the start is pressure-free (no uniform pressure offset, which would act as a background
    pressure in the momentum equation). Use it without the continuity equation and without
    δ-SPH (both integrate ρ; here ρ is a function of the positions)."""

    name = "eos"
    doc = "Tait equation of state at the summation density"

    def setup(self, model) -> None:
        super().setup(model)
        self.nbrs = model.nbrs
        self.kernel = model.kernel
        d = model.dim
        dx = model.dx
        n = int(math.ceil(model.kernel.support / dx)) + 1
        axis = np.arange(-n, n + 1) * dx
        grids = np.meshgrid(*([axis] * d), indexing="ij")
        r = np.sqrt(sum(g.ravel() ** 2 for g in grids))
        self.lattice_sum = float(np.sum(model.kernel.w_numpy(r[r < model.kernel.support])))
        self.norm = 1.0 / (dx ** d * self.lattice_sum)

    @ti.kernel
    def _summation(self):
        s = self.state
        for i in range(s.n):
            if s.kind[i] == FLUID:
                wsum = self.kernel.w(0.0)
                for n in range(self.nbrs.nbr_count[i]):
                    j = self.nbrs.nbr[i, n]
                    xij = self.nbrs.delta(s.x[i], s.x[j])
                    wsum += self.kernel.w(xij.norm())
                s.rho[i] = s.m[i] * wsum * self.norm
                s.p[i] = self.pressure(s.rho[i])

    def passes(self):
        return [Pass("summation_density_eos", "pre_rates", lambda model, dt: self._summation(),
                     "rho = m sum W (lattice-normalised), p = P0[(rho/rho0)^7 - 1]")]

    def describe(self):
        out = super().describe()
        out.update({"doc": self.doc, "density": "summation", "lattice_sum": self.lattice_sum})
        return out
