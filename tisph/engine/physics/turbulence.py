"""Eddy-viscosity closures: the Smagorinsky sub-particle-scale model of the paper (eq. 6–7),
and Prandtl's mixing length with Escudier's limit, a resolution-independent (RANS) closure.

Both are ν_T = ℓ² √(2 S̄_ij S̄_ij), used as μ + ρν_T in the viscous term of eq. 3; they differ
only in the length ℓ: C_S Δ with Δ tied to the particle spacing (LES: ν_T → 0 as dx → 0), or
a length fixed by the geometry (RANS: the same ν_T field at every resolution).
"""

import taichi as ti

from tisph.engine.physics.effect import Effect

#: von Kármán's constant (the log law of the wall function, eq. 8)
KAPPA = 0.41
#: Escudier's (1966) outer limit of the mixing length, as a fraction of the layer thickness
ESCUDIER_LAMBDA = 0.09


@ti.data_oriented
class EddyViscosity(Effect):
    """ν_T = ℓ² √(2 S̄:S̄) from the SPH velocity gradient

        (∇v)_a = Σ_b (m_b/ρ_b) (v_b − v_a) ⊗ ∇_a W_ab,   S̄ = ½(∇v + ∇vᵀ),

    with wall particles entering through the wall treatment's no-slip velocity. The gradient is
    summed in the density pass (``velocity_gradient_terms``), so ν_T is that of
    (x^{n+1}, v^{n+½}) and costs no neighbour sweep of its own; the volumes m_b/ρ_b are those
    before the density update and the walls' ghost velocities those of the previous step's
    extrapolation (an O(Δt) lag). The field ``eddy_viscosity`` holds the kinematic ν_T.
    A closure supplies ``length_squared(i)``, ℓ² at particle i.
    """

    term_name = "eddy_viscosity"

    def allocate(self, model) -> None:
        self.nu_t = model.state.add("eddy_viscosity", (), self.name,
                                    "kinematic eddy viscosity nu_T")
        # one-sweep leapfrog (physics/verlet.py): the sweep that sums the strain rate also
        # reads nu_T of the neighbours, so the new values go to a second field and replace
        # the old after the sweep (the term is lagged a step there anyway)
        self.staged = model.single_sweep
        self.nu_t_new = (model.state.add("eddy_viscosity_next", (), self.name,
                                         "nu_T summed in this sweep, used from the next")
                         if self.staged else self.nu_t)

    def setup(self, model) -> None:
        self.state = model.state
        self.nbrs = model.nbrs
        self.kernel = model.kernel
        self.wall = model.wall

    @ti.func
    def eddy_viscosity(self, i):
        return self.nu_t[i]

    @ti.func
    def use_velocity_gradient(self, i, grad):
        """ν_T of particle i from the SPH velocity gradient the density pass summed (zero for
        wall and spare particles, whose gradient is not summed)."""
        sbar = 0.5 * (grad + grad.transpose())
        self.nu_t_new[i] = self.length_squared(i) * ti.sqrt(2.0 * (sbar * sbar).sum())

    @ti.kernel
    def _commit(self):
        for i in range(self.state.n):
            self.nu_t[i] = self.nu_t_new[i]

    def passes(self):
        from tisph.engine.physics.effect import Pass

        if not self.staged:
            return []
        return [Pass("eddy_viscosity_commit", "post_rates", lambda model, dt: self._commit(),
                     "nu_T of this sweep replaces the last (used by the next sweep)")]

    def velocity_gradient_terms(self):
        return [self]


@ti.data_oriented
class SmagorinskyViscosity(EddyViscosity):
    """μ_T = ρ (C_S Δ)² √(2 S̄_ij S̄_ij) (paper eq. 7; Lo & Shao 2002). C_S = 0.2 and Δ = h
    (the smoothing length) as in the paper; DualSPHysics and GPUSPH use C_S = 0.12 with Δ tied
    to dx."""

    name = "sps"
    term_name = "smagorinsky_viscosity"
    doc = "Smagorinsky sub-particle-scale eddy viscosity (paper eq. 6-7)"

    def __init__(self, cs: float = 0.2, filter_width: float | None = None):
        if cs < 0:
            raise ValueError("Smagorinsky constant must be >= 0")
        self.cs = float(cs)
        self.filter_width = filter_width

    def setup(self, model) -> None:
        super().setup(model)
        self.delta = model.h if self.filter_width is None else float(self.filter_width)
        self.coef = (self.cs * self.delta) ** 2

    @ti.func
    def length_squared(self, i):
        return self.coef

    def describe(self):
        return {"name": self.name, "doc": self.doc, "C_S": self.cs, "Delta": self.delta}


@ti.data_oriented
class MixingLengthViscosity(EddyViscosity):
    """Prandtl's mixing length with Escudier's outer limit,

        ν_T = ℓ_m² √(2 S̄:S̄),   ℓ_m = min(κ d, λ δ),   κ = 0.41, λ = 0.09,

    d the distance to the nearest wall and δ the local layer thickness (Escudier 1966; Wilcox,
    *Turbulence Modeling for CFD*, 3rd ed., §3.3). Near a wall ℓ_m = κ d is the log law's
    length, the one the wall function (eq. 8–9) assumes; away from it ℓ_m is capped at a fixed
    fraction of the layer. Both constants are published, neither is fitted to the flow at hand.

    Why a RANS length in a 2D run: the resolved motion of a 2D simulation cannot carry
    three-dimensional turbulent mixing (no vortex stretching, an inverse energy cascade), so a
    sub-filter model whose ν_T vanishes with the particle spacing (Smagorinsky with Δ ∝ h)
    leaves the mixing to numerical viscosity and to coherent 2D eddies, and the answer moves
    with resolution. A length fixed by the geometry models the whole Reynolds stress and gives
    the same ν_T field at every resolution, so the answer can converge.

    ``geometry`` is any object with two ``ti.func`` of a position: ``wall_distance(x)`` (d)
    and ``layer_thickness(x)`` (δ), supplied by the scene.
    """

    name = "mixing_length"
    doc = "Prandtl mixing length with Escudier's limit (RANS eddy viscosity)"

    def __init__(self, geometry, kappa: float = KAPPA, limit: float = ESCUDIER_LAMBDA):
        if kappa <= 0 or limit <= 0:
            raise ValueError("mixing-length constants must be > 0")
        self.geometry = geometry
        self.kappa = float(kappa)
        self.limit = float(limit)

    @ti.func
    def length_squared(self, i):
        x = self.state.x[i]
        ell = ti.min(self.kappa * self.geometry.wall_distance(x),
                     self.limit * self.geometry.layer_thickness(x))
        return ell * ell

    def describe(self):
        return {"name": self.name, "doc": self.doc, "kappa": self.kappa,
                "lambda": self.limit, "geometry": self.geometry.describe()}
