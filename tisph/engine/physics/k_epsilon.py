"""The standard k–ε model (Launder & Spalding 1974) as an SPH eddy viscosity, with the
log-law wall functions (paper eq. 8–9) as its wall boundary condition.

    Dk/Dt = P − ε + ∇·((ν + ν_T/σ_k) ∇k)
    Dε/Dt = (ε/k)(C_1 P − C_2 ε) + ∇·((ν + ν_T/σ_ε) ∇ε)
    ν_T = C_μ k²/ε,   P = ν_T 2 S̄:S̄,
    C_μ = 0.09, C_1 = 1.44, C_2 = 1.92, σ_k = 1.0, σ_ε = 1.3

(Launder & Spalding 1974, Comput. Methods Appl. Mech. Eng. 3:269; the SPH form of Violeau &
Issa 2007, Int. J. Numer. Meth. Fluids 53:277). Why a transport model: the mixing length
(``turbulence.py``) fixes ℓ by the channel, too long for the thin layer that separates at the
step (it gives a short bubble); here the length k^{3/2}/ε is carried by the flow itself, so
the separated layer sets its own scale. All constants are the published ones; none is fitted
to the step.

SPH operators:
- S̄ from the velocity gradient the density pass already sums (``EddyViscosity``).
- The diffusion of a scalar A with diffusivity D (Morris et al. 1997, in the form that
  conserves Σ m A exactly):
      (∇·(D∇A))_a ≈ Σ_b 2 m_b/(ρ_a + ρ_b) (D_a + D_b) (A_b − A_a) F_ab,
      F_ab = −x_ab·∇_a W_ab/(r_ab² + η²) ≥ 0,
  summed over fluid and buffer neighbours only: no flux through a wall (∂k/∂n = 0 and the
  same for ε, the usual companions of wall functions). On a square lattice at h = 1.3 dx
  it gives 0.963 of D∇²A for smooth fields (``tests/test_k_epsilon.py``); not corrected.
- Time integration, positive without clamping: the sources that are ≥ 0 explicit, the sinks
  implicit, with the diffusion split into its gain Σ c_ab A_b and loss A_a Σ c_ab,
      k' = (k + Δt (P + G_k)) / (1 + Δt (ε/k + L_k)),
      ε' = (ε + Δt (C_1 (ε/k) P + G_ε)) / (1 + Δt (C_2 ε/k + L_ε)),
  once a step after the closing kick (first order in Δt: the model is run for its steady or
  slowly varying mean).

Boundaries:
- Next to a wall, in the first row of particles (wall distance below dx), the log-law
  equilibrium of the wall function: k = V_*²/√C_μ and ε = V_*³/(κ d), with V_* the kernel
  average of the friction velocity of the wall particles in the support
  (``wall_function.py``); d is taken as at least dx/2, the first row's height on the
  lattice, so that a particle pushed nearer the wall does not make ε diverge. A run without
  wall functions is refused.
- Inflow buffer particles hold k_in = 1.5 (I U)² and ε_in = C_μ^{3/4} k_in^{3/2}/ℓ_in
  (turbulence intensity I, length ℓ_in); outflow buffer particles keep what they carried in.
- The initial field is the inflow's.
"""


import taichi as ti

from tisph.engine.fields.state import FLUID, INLET, OUTLET, WALL
from tisph.engine.physics.effect import ParticleUpdate, Pass
from tisph.engine.physics.turbulence import KAPPA, EddyViscosity

C_MU = 0.09
C_1 = 1.44
C_2 = 1.92
SIGMA_K = 1.0
SIGMA_EPS = 1.3


def inflow_turbulence(intensity: float, velocity: float, length: float) -> tuple[float, float]:
    """(k, ε) of a stream of turbulence intensity I and length scale ℓ:
    k = 1.5 (I U)², ε = C_μ^{3/4} k^{3/2}/ℓ."""
    if intensity <= 0 or velocity <= 0 or length <= 0:
        raise ValueError("k-epsilon inflow: intensity, velocity and length must be > 0")
    k = 1.5 * (intensity * velocity) ** 2
    return k, C_MU ** 0.75 * k ** 1.5 / length


@ti.data_oriented
class KEpsilonViscosity(EddyViscosity):
    """ν_T = C_μ k²/ε from transported k and ε (module docstring). ``geometry``: an object
    with a ``ti.func wall_distance(x)`` (as for the mixing length); ``k_in``, ``eps_in``: the
    inflow's (and the initial) k and ε (:func:`inflow_turbulence`); ``nu``: the molecular
    kinematic viscosity; ``wall_values``: the log-law values on the first row (the scene's
    walls must then carry the wall function); off, walls are only the no-flux boundary (a
    periodic test box has none)."""

    name = "k_epsilon"
    term_name = "k_epsilon_viscosity"
    doc = "standard k-epsilon eddy viscosity (Launder & Spalding 1974) with log-law walls"

    def __init__(self, geometry, k_in: float, eps_in: float, nu: float,
                 wall_values: bool = True):
        if not (k_in > 0 and eps_in > 0 and nu >= 0):
            raise ValueError("k-epsilon: the inflow k and epsilon must be > 0, nu >= 0")
        self.nu = float(nu)
        self.wall_values = bool(wall_values)
        self.geometry = geometry
        self.k_in = float(k_in)
        self.eps_in = float(eps_in)

    def allocate(self, model) -> None:
        st = model.state
        self.nu_t = st.add("eddy_viscosity", (), self.name, "kinematic eddy viscosity nu_T")
        self.k = st.add("turbulent_kinetic_energy", (), self.name, "k")
        self.eps = st.add("dissipation_rate", (), self.name, "epsilon, the dissipation of k")
        self.strain2 = st.add("strain_rate_squared", (), self.name,
                              "2 S:S of the SPH velocity gradient")
        # the diffusion's gain (x = k, y = epsilon) and loss rate coefficients, and the
        # friction velocity seen by the first row, summed by the diffusion pass
        self.gain = st.add("k_epsilon_gain", (2,), self.name, "sum c_ab A_b for k, epsilon")
        self.loss = st.add("k_epsilon_loss", (2,), self.name, "sum c_ab for k, epsilon")
        self.wall_ustar = st.add("near_wall_friction_velocity", (), self.name,
                                 "kernel average of the wall particles' V_* (first row)")

    def setup(self, model) -> None:
        super().setup(model)
        if self.wall_values and not model.state.has("friction_velocity"):
            raise ValueError("k_epsilon needs the log-law wall functions for its wall "
                             "values: set wall_function=on")
        self.ustar = (model.state.fields["friction_velocity"] if self.wall_values
                      else self.wall_ustar)
        self.dx = model.dx
        self.eta2 = 0.01 * model.h ** 2
        self._fill(self.k_in, self.eps_in)

    @ti.kernel
    def _fill(self, k: float, eps: float):
        for i in range(self.state.n):
            self.k[i] = k
            self.eps[i] = eps
            self.nu_t[i] = C_MU * k * k / eps

    # ---- the velocity gradient of the density pass: the production's strain rate
    @ti.func
    def use_velocity_gradient(self, i, grad):
        sbar = 0.5 * (grad + grad.transpose())
        self.strain2[i] = 2.0 * (sbar * sbar).sum()

    # ---- the diffusion pass (after the force pass, at x^{n+1})
    @ti.kernel
    def _diffusion(self):
        s = self.state
        for i in range(s.n):
            if s.kind[i] == FLUID:
                gain = ti.Vector.zero(float, 2)
                loss = ti.Vector.zero(float, 2)
                sw = 0.0
                su = 0.0
                di = ti.Vector([self.nu + self.nu_t[i] / SIGMA_K,
                                self.nu + self.nu_t[i] / SIGMA_EPS])
                xi = s.x[i]
                for n in range(self.nbrs.nbr_count[i]):
                    j = self.nbrs.nbr[i, n]
                    kj = s.kind[j]
                    xij = self.nbrs.delta(xi, s.x[j])
                    r = xij.norm()
                    if r < self.kernel.support and r > 0.0:
                        if kj == FLUID or kj == INLET or kj == OUTLET:
                            gw = self.kernel.grad(xij, r)
                            f = -xij.dot(gw) / (r * r + self.eta2)
                            dj = ti.Vector([self.nu + self.nu_t[j] / SIGMA_K,
                                            self.nu + self.nu_t[j] / SIGMA_EPS])
                            c = (2.0 * s.mass(j) / (s.rho[i] + s.rho[j]) * f) * (di + dj)
                            gain += c * ti.Vector([self.k[j], self.eps[j]])
                            loss += c
                        elif kj == WALL:
                            if ti.static(self.wall_values):
                                w = self.kernel.w(r)
                                sw += w
                                su += w * self.ustar[j]
                self.gain[i] = gain
                self.loss[i] = loss
                self.wall_ustar[i] = su / sw if sw > 0.0 else -1.0

    # ---- the update after the closing kick
    @ti.func
    def _advance(self, i, dt):
        s = self.state
        kind = s.kind[i]
        if kind == INLET:
            self.k[i] = self.k_in
            self.eps[i] = self.eps_in
        elif kind == FLUID:
            d = self.geometry.wall_distance(s.x[i])
            us = self.wall_ustar[i]
            k = self.k[i]
            eps = self.eps[i]
            if d < self.dx and us >= 0.0:  # us < 0: no wall particle in the support
                # the log-law equilibrium of the wall function (first row)
                k = us * us / ti.sqrt(C_MU)
                eps = us * us * us / (KAPPA * ti.max(d, 0.5 * self.dx))
            else:
                prod = self.nu_t[i] * self.strain2[i]
                g = self.gain[i]
                lo = self.loss[i]
                omega = eps / k if k > 0.0 else 0.0
                k = (k + dt * (prod + g[0])) / (1.0 + dt * (omega + lo[0]))
                eps = (eps + dt * (C_1 * omega * prod + g[1])) / (1.0 + dt * (C_2 * omega
                                                                            + lo[1]))
            self.k[i] = k
            self.eps[i] = eps
        if kind == FLUID or kind == INLET or kind == OUTLET:
            k = self.k[i]
            eps = self.eps[i]
            self.nu_t[i] = C_MU * k * k / eps if eps > 0.0 else 0.0
        else:
            self.nu_t[i] = 0.0

    def passes(self):
        return [Pass("k_epsilon_diffusion", "post_rates", lambda model, dt: self._diffusion(),
                     "diffusion of k and epsilon and the first row's friction velocity "
                     "(neighbour sweep)", writes_motion=False)]

    def particle_updates(self):
        return [ParticleUpdate("k_epsilon_update", "after_kick", self._advance,
                               "k, epsilon advanced (sources explicit, sinks implicit), "
                               "log-law values on the first row, nu_T = C_mu k^2/eps")]

    def describe(self):
        return {"name": self.name, "doc": self.doc, "C_mu": C_MU, "C_1": C_1, "C_2": C_2,
                "sigma_k": SIGMA_K, "sigma_eps": SIGMA_EPS, "k_in": self.k_in,
                "eps_in": self.eps_in, "mixing_length_in": C_MU ** 0.75 * self.k_in ** 1.5
                / self.eps_in, "geometry": self.geometry.describe()}


def hydraulic_diameter(area: float, wetted_perimeter: float | None) -> float:
    """D_h = 4 A / P of a duct's cross-section, in any dimension: A its area (in 2D the
    channel's height) and P the length of wall around it (in 3D its perimeter: H for a
    square duct of side H gives D_h = H; a circular pipe its diameter). ``wetted_perimeter``
    None is the 2D channel, a section infinitely wide with walls on its two sides per unit
    width: D_h = 4 H / 2 = 2 H."""
    if area <= 0 or (wetted_perimeter is not None and wetted_perimeter <= 0):
        raise ValueError("hydraulic diameter: area and perimeter must be > 0")
    if wetted_perimeter is None:
        return 2.0 * area
    return 4.0 * area / wetted_perimeter


def inflow_length(hydraulic_diameter: float) -> float:
    """The inflow's length scale, ℓ = 0.07 D_h (the usual estimate for a developed channel or
    pipe stream), with D_h from :func:`hydraulic_diameter`."""
    if hydraulic_diameter <= 0:
        raise ValueError("inflow length: the hydraulic diameter must be > 0")
    return 0.07 * hydraulic_diameter


__all__ = ["C_1", "C_2", "C_MU", "KEpsilonViscosity", "SIGMA_EPS", "SIGMA_K",
           "hydraulic_diameter", "inflow_length", "inflow_turbulence"]
