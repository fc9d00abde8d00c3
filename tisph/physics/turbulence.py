"""Sub-particle-scale (SPS) turbulence: the Smagorinsky eddy viscosity, paper eq. 6–7."""

import taichi as ti

from .effect import Effect


@ti.data_oriented
class SmagorinskyViscosity(Effect):
    """μ_T = ρ (C_S Δ)² √(2 S̄_ij S̄_ij) (paper eq. 7; Lo & Shao 2002), used as μ + μ_T in the
    viscous term of eq. 3. The strain rate comes from the SPH velocity gradient

        (∇v)_a = Σ_b (m_b/ρ_b) (v_b − v_a) ⊗ ∇_a W_ab,   S̄ = ½(∇v + ∇vᵀ),

    with wall particles entering through the wall treatment's no-slip velocity. The gradient is
    summed in the density pass (``velocity_gradient_terms``), so ν_T is that of
    (x^{n+1}, v^{n+½}) and costs no neighbour sweep of its own; the volumes m_b/ρ_b are those
    before the density update and the walls' ghost velocities those of the previous step's
    extrapolation (an O(Δt) lag). The field
    ``eddy_viscosity`` holds the kinematic ν_T = μ_T/ρ. C_S = 0.2 and Δ = h (the smoothing
    length) as in the paper; DualSPHysics and GPUSPH use C_S = 0.12 with Δ tied to dx.
    """

    name = "sps"
    term_name = "smagorinsky_viscosity"
    doc = "Smagorinsky sub-particle-scale eddy viscosity (paper eq. 6-7)"

    def __init__(self, cs: float = 0.2, filter_width: float | None = None):
        if cs < 0:
            raise ValueError("Smagorinsky constant must be >= 0")
        self.cs = float(cs)
        self.filter_width = filter_width

    def allocate(self, model) -> None:
        self.nu_t = model.state.add("eddy_viscosity", (), self.name,
                                    "kinematic eddy viscosity nu_T (paper eq. 7)")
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
        self.delta = model.h if self.filter_width is None else float(self.filter_width)
        self.coef = (self.cs * self.delta) ** 2

    @ti.func
    def eddy_viscosity(self, i):
        return self.nu_t[i]

    @ti.func
    def use_velocity_gradient(self, i, grad):
        """ν_T of particle i from the SPH velocity gradient the density pass summed (zero for
        wall and spare particles, whose gradient is not summed)."""
        sbar = 0.5 * (grad + grad.transpose())
        self.nu_t_new[i] = self.coef * ti.sqrt(2.0 * (sbar * sbar).sum())

    @ti.kernel
    def _commit(self):
        for i in range(self.state.n):
            self.nu_t[i] = self.nu_t_new[i]

    def passes(self):
        from .effect import Pass

        if not self.staged:
            return []
        return [Pass("eddy_viscosity_commit", "post_rates", lambda model, dt: self._commit(),
                     "nu_T of this sweep replaces the last (used by the next sweep)")]

    def velocity_gradient_terms(self):
        return [self]

    def describe(self):
        return {"name": self.name, "doc": self.doc, "C_S": self.cs, "Delta": self.delta}
