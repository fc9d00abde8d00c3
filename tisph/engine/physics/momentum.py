"""Momentum equation, paper eq. 3: pressure gradient, Cleary's viscosity, body force."""

from __future__ import annotations

import math

import numpy as np
import taichi as ti

from tisph.engine.fields.state import WALL
from tisph.engine.physics.effect import Effect


@ti.data_oriented
class PressureGradient(Effect):
    """−Σ_b m_b (P_a/ρ_a² + P_b/ρ_b²) ∇_a W_ab, the pressure part of paper eq. 3.

    (The paper prints eq. 3 without the overall minus sign of Cleary 1998; the sign here is
    the one that makes pressure push from high to low.) With ``include_walls=False`` wall
    particles exert no pressure (the paper's repulsive-force walls do that job)."""

    name = "pressure_gradient"
    doc = "symmetric pressure gradient (paper eq. 3, first bracket)"

    def __init__(self, include_walls: bool = True):
        self.include_walls = include_walls

    def setup(self, model) -> None:
        self.state = model.state

    def force_terms(self):
        return [self]

    @ti.func
    def acceleration(self, i, j, xij, r, gw):
        s = self.state
        a = -s.mass(j) * (s.p[i] / (s.rho[i] * s.rho[i]) + s.p[j] / (s.rho[j] * s.rho[j])) * gw
        if ti.static(not self.include_walls):
            a = ti.select(s.kind[j] == WALL, 0.0, 1.0) * a
        return a


def cleary_stiffness(xi: float, dim: int) -> float:
    """How much faster than ν∇²v the Cleary form diffuses its stiffest mode: a compressive
    mode diffuses at 3ν under ν∇²v + 2ν∇(∇·v), times ξ/(d + 2)."""
    return 3.0 * xi / (dim + 2)


def viscous_dt(coefficient: float, h: float, nu: float, stiffness: float) -> float:
    """The viscous time-step limit C h²/(ν · stiffness) (Morris et al. 1997, C = 0.125)."""
    if nu <= 0:
        return float("inf")
    return coefficient * h * h / (nu * stiffness)


def lattice_viscosity_factor(kernel, dx: float, form: str) -> float:
    """λ = (discrete pair sum) / (ν ∇²v) for the shear field v = (y², 0, ...) on the square
    lattice of spacing dx, for ``form`` = "cleary" (with ξ = d + 2) or "morris".

    In the continuum limit λ = 1. On a lattice with h = 1.3 dx (Wendland C2) λ is 0.808 for
    the Cleary form and 0.972 for Morris's, independent of dx: the error does not fall with
    resolution at fixed h/dx. Cleary's empirical ξ = 4.963 in 2D (Cleary & Monaghan 1999)
    is 4/λ with λ ≈ 0.806.
    """
    d = kernel.dim
    n = int(math.ceil(kernel.support / dx)) + 1
    axis = np.arange(-n, n + 1) * dx
    grids = np.meshgrid(*([axis] * d), indexing="ij")
    xb = np.stack([g.ravel() for g in grids], axis=1)
    r = np.linalg.norm(xb, axis=1)
    keep = (r > 0) & (r < kernel.support)
    xb, r = xb[keep], r[keep]
    F = kernel.dwdr_numpy(r) / r
    vol = dx ** d
    x, y = xb[:, 0], xb[:, 1]
    if form == "cleary":
        s = -2.0 * (d + 2) * vol * np.sum(F * x * x * y * y / (r * r))
    else:
        s = -2.0 * vol * np.sum(F * y * y)  # (r·∇W)/r² = F ; v_ab = −y_b²
    return float(s / 2.0)


@ti.data_oriented
class ClearyViscosity(Effect):
    """Cleary (1998) viscous term of paper eq. 3:

        Σ_b m_b ξ/(ρ_a ρ_b) · 4 μ_a μ_b/(μ_a + μ_b) · (v_ab · r_ab)/(r_ab² + η²) ∇_a W_ab

    with μ = ρ (ν + ν_T) (paper section 3: μ + μ_T replaces μ). For equal μ the bracket is
    2 μ ξ/(ρ_a ρ_b); Monaghan (2005, eq. 6.14) shows that this pair form approximates
    ν ∇²v for a divergence-free field when 2ξ = 2(d + 2), i.e. ξ = d + 2: ξ = 4 in 2D (the
    paper's "theoretical value of four") and ξ = 5 in 3D. η² = 0.01 h² regularises r → 0.

    On a particle lattice the discrete sum falls short of the continuum value by the factor
    λ of :func:`lattice_viscosity_factor` (0.81 for Wendland C2 at h = 1.3 dx, so ν would be
    19 % low at every resolution). With ``xi=None`` (default) ξ = (d + 2)/λ is computed for the
    run's kernel and h/dx — 4.95 in 2D at h = 1.3 dx, which reproduces Cleary's empirical
    4.963; pass ξ = 4 for the paper's "theoretical value".

    Wall particles contribute with ``wall.neighbour_velocity(j)`` (the no-slip ghost velocity of
    the generalised wall, or the wall's own velocity). With ``skip_walls`` (set when wall
    functions carry the wall shear stress) fluid–wall pairs are left to the wall function.
    """

    name = "viscosity"
    doc = "Cleary's viscous term (paper eq. 3, second bracket), mu + mu_T"

    def __init__(self, nu: float, xi: float | None = None, eta2_factor: float = 0.01,
                 skip_walls: bool = False):
        if nu < 0:
            raise ValueError("viscosity must be non-negative")
        self.nu = float(nu)
        self.xi = xi
        self.eta2_factor = float(eta2_factor)
        self.skip_walls = bool(skip_walls)

    def setup(self, model) -> None:
        self.state = model.state
        self.lattice_factor = lattice_viscosity_factor(model.kernel, model.dx, "cleary")
        if self.xi is None:
            self.xi = float(model.dim + 2) / self.lattice_factor
        self.stiffness = cleary_stiffness(self.xi, model.dim)
        self.eta2 = self.eta2_factor * model.h ** 2
        self.wall = model.wall
        self.turbulence = model.turbulence
        self.vel = model.dissipation_velocity  # v^n, or v^{n-1} under physics/verlet.py

    def force_terms(self):
        return [self]

    @ti.func
    def dynamic_viscosity(self, i):
        """μ = ρ (ν + ν_T) of particle i (paper section 3)."""
        return self.state.rho[i] * (self.nu + self.turbulence.eddy_viscosity(i))

    @ti.func
    def neighbour_velocity(self, j):
        """v_j, or the wall treatment's no-slip velocity for a wall particle."""
        return self.wall.neighbour_velocity(j, self.vel)

    @ti.func
    def acceleration(self, i, j, xij, r, gw):
        s = self.state
        is_wall = s.kind[j] == WALL
        vij = self.vel[i] - self.neighbour_velocity(j)
        # 4 μ_a μ_b / ((μ_a + μ_b) ρ_a ρ_b (r² + η²)) as one division (divisions dominate a
        # pair's cost); with a constant ν (no eddy viscosity) 4 μ_a μ_b/((μ_a + μ_b) ρ_a ρ_b)
        # is 4 ν/(ρ_a + ρ_b)
        num = 0.0
        den = 0.0
        if ti.static(self.turbulence.name == "none"):
            num = 4.0 * self.nu
            den = s.rho[i] + s.rho[j]
        else:
            mu_a = self.dynamic_viscosity(i)
            mu_b = self.dynamic_viscosity(j)
            num = 4.0 * mu_a * mu_b
            den = (mu_a + mu_b + 1e-30) * (s.rho[i] * s.rho[j])
        a = (s.mass(j) * self.xi * num * vij.dot(xij) / (den * (r * r + self.eta2))) * gw
        if ti.static(self.skip_walls):  # selected, not branched: see walls.py
            a = ti.select(is_wall, 0.0, 1.0) * a
        return a

    def dt_limits(self):
        return [("viscous", self._dt)]

    def _dt(self, model, reductions):
        nu_max = self.nu + reductions.get("nu_t_max", 0.0)
        if nu_max <= 0:
            return float("inf")
        return viscous_dt(model.limiter.c["viscous"], model.h, nu_max, self.stiffness)

    def describe(self):
        return {"name": self.name, "doc": self.doc, "form": "cleary", "nu": self.nu,
                "xi": self.xi, "lattice_factor": self.lattice_factor,
                "eta2": f"{self.eta2_factor} h^2", "skip_walls": self.skip_walls}


@ti.data_oriented
class MorrisViscosity(ClearyViscosity):
    """Morris, Fox & Zhu (1997, eq. 8) laminar viscous term:

        Σ_b m_b (μ_a + μ_b)/(ρ_a ρ_b) · (r_ab · ∇_a W_ab)/(r_ab² + η²) · v_ab

    It approximates ν ∇²v directly (no ξ), and on a particle lattice with h = 1.3 dx it is
    within 3 % of the continuum value where the Cleary/Monaghan form with ξ = d + 2 is 19 %
    low (measured: see ``tests/test_viscosity.py``). μ = ρ (ν + ν_T) as in eq. 3."""

    name = "viscosity"
    doc = "Morris et al. (1997) viscous term, mu + mu_T"

    def setup(self, model) -> None:
        super().setup(model)
        self.lattice_factor = lattice_viscosity_factor(model.kernel, model.dx, "morris")
        self.scale = 1.0 / self.lattice_factor if self.calibrate else 1.0
        self.stiffness = self.scale

    def __init__(self, nu: float, eta2_factor: float = 0.01, calibrate: bool = True,
                 skip_walls: bool = False):
        super().__init__(nu, None, eta2_factor, skip_walls)
        self.calibrate = calibrate

    @ti.func
    def acceleration(self, i, j, xij, r, gw):
        s = self.state
        mu_a = self.dynamic_viscosity(i)
        mu_b = self.dynamic_viscosity(j)
        is_wall = s.kind[j] == WALL
        a = (self.scale * s.mass(j) * (mu_a + mu_b) / (s.rho[i] * s.rho[j]) * xij.dot(gw)
             / (r * r + self.eta2)) * (self.vel[i] - self.neighbour_velocity(j))
        if ti.static(self.skip_walls):  # selected, not branched: see walls.py
            a = ti.select(is_wall, 0.0, 1.0) * a
        return a

    def describe(self):
        return {"name": self.name, "doc": self.doc, "form": "morris", "nu": self.nu,
                "lattice_factor": self.lattice_factor, "scale": self.scale,
                "eta2": f"{self.eta2_factor} h^2", "skip_walls": self.skip_walls}


@ti.data_oriented
class BodyForce(Effect):
    """A uniform body force per unit mass (gravity, or the pressure gradient that drives a
    periodic channel)."""

    name = "body_force"
    doc = "uniform body force per unit mass"

    def __init__(self, g):
        self.g = [float(c) for c in g]

    def setup(self, model) -> None:
        if len(self.g) != model.dim:
            raise ValueError(f"body force needs {model.dim} components, got {len(self.g)}")

    def particle_terms(self):
        return [self]

    @ti.func
    def particle_acceleration(self, i):
        return ti.Vector(self.g, dt=float)

    def describe(self):
        return {"name": self.name, "doc": self.doc, "g": self.g}
