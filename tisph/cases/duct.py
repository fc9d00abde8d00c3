"""Start-up and developed laminar flow in a square duct: the 3D counterpart of
``poiseuille``. Fluid in 0 < y, z < L (L = 1), periodic along x, generalised walls on all
four sides (a square frame of wall lattice, corners included, extruded along x), driven
from rest by a body force F along x.

Reference (``docs/references.md``, "Analytic flows in 3D"). The flow stays parallel,
u = u(y, z, t) e_x, so the momentum equation reduces to the forced heat equation

    ∂u/∂t = F + ν ∇²u,   u = 0 on y ∈ {0, L} and z ∈ {0, L},   u(y, z, 0) = 0.

Separation of variables: the Dirichlet eigenfunctions of the square are
φ_mn = sin(mπy/L) sin(nπz/L), −∇²φ_mn = λ_mn φ_mn with λ_mn = π²(m² + n²)/L². The constant
F projects onto them as F = Σ F_mn φ_mn, F_mn = (4/L²) ∬ F φ_mn dy dz = 16F/(π² m n) for m, n
both odd (0 otherwise). Writing u = Σ a_mn(t) φ_mn, each amplitude obeys
a_mn' = F_mn − ν λ_mn a_mn, a_mn(0) = 0, so

    u(y, z, t) = Σ_{m,n odd} 16 F L² / (ν π⁴ m n (m² + n²)) φ_mn (1 − e^{−ν π² (m²+n²) t / L²}),

whose t → ∞ limit is the developed solution of ν∇²u = −F (the Poisson problem's
eigenfunction expansion). The slowest mode (m = n = 1) decays as e^{−2π²νt/L²}. At the centre
φ_mn(L/2, L/2) = (−1)^{(m+n)/2−1}, and the section mean of φ_mn is 4/(π² m n), so

    u_c = Σ 16 F L² (−1)^{(m+n)/2−1} / (ν π⁴ m n (m²+n²)) = 0.073671 F L²/ν,
    U_mean = Σ 64 F L² / (ν π⁶ m² n² (m²+n²)) = 0.035144 F L²/ν        (developed).

The body force is chosen so that the developed centre-line speed u_c is U = 1:
F = ν U / (0.073671 L²) (from the series at ``terms`` terms). The centre is the peak at every
t: u(t) = ∫₀ᵗ e^{ν s ∇²} F ds, and each Dirichlet heat flow of the constant F on the convex
square is log-concave (Brascamp & Lieb 1976) and symmetric, hence largest at the centre.

Friction. The Darcy friction factor f = (−dp/dx) D_h / (½ ρ U_mean²), with the body force in
place of −(1/ρ) dp/dx, is f = 2 F D_h / U_mean²; with Re = U_mean D_h/ν and D_h = 4A/P = L,
f·Re = 2 F L² / (ν U_mean). Developed: f·Re = π⁶ / (32 Σ 1/(m² n² (m²+n²))) = 56.91, and
u_max/u_mean = 2.0963 — the classical rectangular-duct series at aspect ratio 1 (White,
*Viscous Fluid Flow*, 3rd ed., McGraw-Hill 2006, section 3-3); ``tests/test_duct.py`` checks
both against an independent finite-difference Poisson solve.

Metrics (at t_end; the ``_exact`` values are the start-up series at t_end, which equal
2.0963 and 56.91 once developed):
- ``l2_error``: RMS over fluid particles of u − u_exact(y, z, t_end), over the analytic
  peak (centre) speed at t_end (the channel's definition);
- ``u_max_over_u_mean``: u_max from a least-squares fit of the square's symmetric quartic
  a + b r² + c (η⁴ + ζ⁴) + d η²ζ² (η = y − L/2, ζ = z − L/2) to the particles with
  |η|, |ζ| < max(0.2 L, 3 Δx), u_max = a (its truncation error is O(r⁶): on the exact field
  sampled at the particles it is within 2.7e-4 of u_c from 8 to 40 across, 4e-6 from 16,
  whereas the mean of the four particles nearest the centre line is 0.4 % low at 20 across
  and 1.7 % at 10);
  u_mean the mean u of the fluid particles (the midpoint rule of the section integral, O(Δx²)
  high: +0.30 % at 20 across, +1.2 % at 10, on the exact field);
- ``friction_factor_re``: 2 F L² / (ν U_mean) with the measured U_mean;
- ``v_rms``: RMS of the cross-stream velocity (v, w), ~0 for the exact flow.

Default (what is used and why). Re = U L/ν = 5 (ν = 0.2, F = 2.715) as ``poiseuille``:
the acoustic step (c_s = 10 U) and the viscous step limit are close there, so the run to
development takes fewest steps (the steps to a given νt grow as Re once the acoustic limit
holds). t_end = 1.5: the slowest mode's share of u_c is then 1.115 e^{−2π²·0.3} = 0.30 %.
30 particles across (3 wall layers, 14 Δx = 0.47 L long: 18,144 particles): the coarsest
of the ladder below with f·Re within 2 % (20 across misses it). Measured on a 2-core AMD
EPYC, f32, Morris viscosity, h = 1.3 Δx; relative errors against the series at t_end
(u_max/u_mean 2.0953, f·Re 57.05; against the developed 2.0963 and 56.91 the f·Re errors are
0.24 points smaller, the ratio's 0.05 larger):

    across  particles  steps  l2_error  u_max/u_mean     f·Re            wall
    10       3,584      500   2.67 %    2.0235 −3.43 %   53.45 −6.31 %    3.2 s *
    15       6,174      750   1.46 %    2.0610 −1.64 %   55.11 −3.41 %    6.6 s *
    20       9,464      999   1.02 %    2.0750 −0.97 %   55.72 −2.33 %    9.5 s *
    25      13,454    1,249   0.82 %    2.0816 −0.65 %   56.02 −1.81 %   20.3 s *
    30      18,144    1,499   0.71 %    2.0855 −0.47 %   56.19 −1.51 %   31.6 s
    40      29,624    2,322   0.59 %    2.0894 −0.28 %   56.36 −1.21 %  100.1 s

(* ``tisph.run`` without rendering; the others ``python -m tisph duct --arch cpu
[--resolution 40]`` with rendering; the default took 54.5 s with the cores shared.) The SPH
flow is slightly fast (its mean 1.4 % high at 30 across beyond the mean's own +0.13 %
midpoint bias); the observed order of the f·Re error is 1.07 from 20 to 30 across and 0.77
from 30 to 40, of l2_error 0.89 and 0.64.
``v_rms`` ≤ 3e-4 U throughout. At 20 across: viscosity=cleary 2.48 % / f·Re +4.2 %
(v_rms 1.1e-3); h_ratio=1.6 1.31 % / −2.9 %.
"""

from __future__ import annotations

import math

import numpy as np

from tisph.base.params import Param
from tisph.cases.base import AccuracyLadder, Scene, as_domain
from tisph.engine.fields.state import FLUID
from tisph.services.geometry import Box, Layout, fill, lattice, walls_around


def duct_modes(terms: int) -> tuple[np.ndarray, np.ndarray]:
    """The odd wavenumbers k = 1, 3, …, 2 terms − 1 and the developed amplitudes
    16 / (π⁴ m n (m² + n²)) of φ_mn per unit F L²/ν (matrix over m, n)."""
    k = np.arange(1, 2 * terms, 2, dtype=np.float64)
    m, n = k[:, None], k[None, :]
    return k, 16.0 / (math.pi ** 4 * m * n * (m * m + n * n))


def duct_velocity(y: np.ndarray, z: np.ndarray, t: float, nu: float, force: float,
                  terms: int, side: float = 1.0) -> np.ndarray:
    """u(y, z, t) of the start-up square-duct series (the module docstring), ``terms`` odd
    modes along each axis; t = inf gives the developed profile."""
    k, c = duct_modes(terms)
    growth = 1.0 - np.exp(-nu * math.pi ** 2 * (k[:, None] ** 2 + k[None, :] ** 2) * t
                          / side ** 2)
    a = c * growth * force * side ** 2 / nu
    sy = np.sin(np.pi * np.outer(np.asarray(y, float), k) / side)
    sz = np.sin(np.pi * np.outer(np.asarray(z, float), k) / side)
    return np.sum((sy @ a) * sz, axis=1)


def duct_mean_velocity(t: float, nu: float, force: float, terms: int,
                       side: float = 1.0) -> float:
    """The section mean of :func:`duct_velocity`: each φ_mn averages to 4/(π² m n)."""
    k, c = duct_modes(terms)
    lam = k[:, None] ** 2 + k[None, :] ** 2
    mean = c * 4.0 / (math.pi ** 2 * k[:, None] * k[None, :])
    growth = 1.0 - np.exp(-nu * math.pi ** 2 * lam * t / side ** 2)
    return float(np.sum(mean * growth) * force * side ** 2 / nu)


def centre_speed_factor(terms: int) -> float:
    """u_c ν / (F L²) of the developed flow: Σ 16 (−1)^{(m+n)/2−1} / (π⁴ m n (m²+n²))."""
    k, c = duct_modes(terms)
    sign = np.where(((k - 1) // 2) % 2 == 0, 1.0, -1.0)
    return float(sign @ c @ sign)


def centre_line_speed(x: np.ndarray, u: np.ndarray, dx: float, side: float = 1.0) -> float:
    """u at y = z = L/2 from the particles at ``x`` carrying ``u``: the least-squares fit
    of a + b r² + c (η⁴ + ζ⁴) + d η²ζ² over |η|, |ζ| < max(0.2 L, 3 dx) (the module
    docstring), a."""
    eta, zeta = x[:, 1] - 0.5 * side, x[:, 2] - 0.5 * side
    r = max(0.2 * side, 3.0 * dx)
    s = (np.abs(eta) < r) & (np.abs(zeta) < r)
    e, f = eta[s], zeta[s]
    basis = np.stack([np.ones(len(e)), e * e + f * f, e ** 4 + f ** 4, (e * f) ** 2], axis=1)
    return float(np.linalg.lstsq(basis, u[s], rcond=None)[0][0])


class Duct(Scene):
    name = "duct"
    dim = 3
    summary = "3D start-up laminar flow in a square duct (body force); vs analytic series"
    reference = "double sine series; White, Viscous Fluid Flow sec. 3-3 (analytic)"
    parameters = {
        "re": Param(5.0, "Reynolds number U L / nu on the developed centre-line speed U",
                    min=0.0, min_exclusive=True),
        "resolution": Param(30, "particles across the duct side L", "int", min=4, max=400),
        "length": Param(0.3, "periodic duct length / L (raised to 12 list cells)", min=0.05),
        "terms": Param(60, "odd terms of the analytic series along each axis", "int", min=1,
                       max=2000),
    }
    # Morris's viscous form, the more accurate on lattice-like shear flows (as poiseuille)
    defaults_override = {"viscosity": "morris"}
    t_end_default = 1.5
    reference_velocity = 1.0
    reference_length = 1.0
    energy_source = True
    metrics_doc = {
        "l2_error": "RMS error of u(y, z) at t_end / analytic centre speed at t_end",
        "u_max_over_u_mean": "centre-line u (symmetric quartic fit near the axis) / mean u "
                             "of the fluid particles",
        "u_max_over_u_mean_exact": "the series' u_max/u_mean at t_end (2.0963 developed)",
        "friction_factor_re": "Darcy f Re = 2 F L^2 / (nu U_mean), measured U_mean",
        "friction_factor_re_exact": "the series' f Re at t_end (56.91 developed)",
        "v_rms": "RMS of the cross-stream velocity (v, w)",
        "u_max_exact": "the analytic centre speed at t_end (the error's scale)",
    }

    @classmethod
    def accuracy_ladder(cls, quick: bool) -> AccuracyLadder:
        """L2 error of the start-up profile against the double sine series."""
        return AccuracyLadder("l2_error", (8, 10, 12, 16) if quick else (10, 15, 20, 25),
                              0.3 if quick else 1.5,
                              ({"kernel": "cubic", "h_ratio": 1.2}, {"viscosity": "cleary"},
                               {"wall": "repulsive"}, {"precision": "f64"}))

    def nu(self) -> float:
        return self.reference_velocity * self.reference_length / self.params["re"]

    def force(self) -> float:
        """F = ν U / (u_c ν/(F L²) · L²): the developed centre-line speed is U."""
        L = self.reference_length
        return self.nu() * self.reference_velocity / (centre_speed_factor(self.params["terms"])
                                                      * L * L)

    def duct_length(self) -> float:
        """The periodic length: ``length``, or enough for 12 list cells at the default h/dx
        (as ``poiseuille``'s ``channel_length``), in whole spacings."""
        p = self.params
        dx = self.reference_length / p["resolution"]
        lx = max(p["length"], 12.0 * dx * (1 + p["skin"]) * p["h_ratio"] / 1.3)
        return round(lx / dx) * dx

    def build(self):
        p = self.params
        L = self.reference_length
        dx, h = self.spacing_and_h(L, p["resolution"])
        nl = self.wall_layer_count(dx, h)
        lx = self.duct_length()
        lo, hi = [0.0, -nl * dx, -nl * dx], [lx, L + nl * dx, L + nl * dx]
        duct = Box([0.0, 0.0, 0.0], [lx, L, L])
        # one lattice for the fluid and its square wall frame (corners included), the frame
        # spanning the periodic length; the particles in the lattice's order
        grid = lattice(lo, hi, dx)
        lay = Layout(dx, order="lattice")
        lay.add_fluid(fill(duct, dx, grid=grid))
        lay.add_walls(walls_around(duct, dx, nl, open=["-x", "+x"], corners="square",
                                   grid=grid))
        eos = self.make_eos(self.reference_velocity)
        parts = lay.particles(eos.rho0)
        g = [self.force(), 0.0, 0.0]
        wall = self.make_wall(dx, self.reference_velocity, g)
        effects = self.fluid_effects(self.nu(), wall, g)
        dom = as_domain(lo, hi, [True, False, False])
        return self.spec(dx, h, dom, parts, eos, effects, wall=wall)

    @property
    def render_slice(self) -> str:
        """The pictures show a cross-section at mid-length: the profile u(y, z)."""
        return f"x={0.5 * self.duct_length():.6g}"

    def exact_u(self, y: np.ndarray, z: np.ndarray, t: float) -> np.ndarray:
        """The start-up series at the points (y, z) and time t."""
        return duct_velocity(y, z, t, self.nu(), self.force(), self.params["terms"],
                             self.reference_length)

    def metrics(self, sim) -> dict:
        st = sim.model.state
        return self.metrics_from_arrays(st.to_numpy(["x", "v", "kind"]), sim.time)

    def metrics_from_arrays(self, arrays: dict, t: float) -> dict:
        """The metrics (``metrics_doc``) of the fluid particles' state at time t."""
        L = self.reference_length
        fl = arrays["kind"] == FLUID
        x, v = arrays["x"][fl], arrays["v"][fl]
        u = v[:, 0]
        ue = self.exact_u(x[:, 1], x[:, 2], t)
        nu, force, terms = self.nu(), self.force(), self.params["terms"]
        peak = max(float(self.exact_u(np.array([0.5 * L]), np.array([0.5 * L]), t)[0]),
                   1e-12)
        mean_exact = max(duct_mean_velocity(t, nu, force, terms, L), 1e-12)
        u_mean = float(np.mean(u))
        u_max = centre_line_speed(x, u, L / self.params["resolution"], L)
        fre = 2.0 * force * L * L / nu
        out = {"l2_error": float(np.sqrt(np.mean((u - ue) ** 2)) / peak),
               "u_max_over_u_mean": u_max / u_mean if u_mean > 0 else None,
               "u_max_over_u_mean_exact": peak / mean_exact,
               "friction_factor_re": fre / u_mean if u_mean > 0 else None,
               "friction_factor_re_exact": fre / mean_exact,
               "v_rms": float(np.sqrt(np.mean(np.sum(v[:, 1:] ** 2, axis=1)))),
               "u_max_exact": peak}
        if u_mean <= 0:
            why = "the mean u of the fluid is not positive (the flow has not started)"
            out["metrics_null"] = {"u_max_over_u_mean": why, "friction_factor_re": why}
        return out

    def solids(self):
        L, far = self.reference_length, 1e9
        return [([-far, -far, -far], [far, 0.0, far]), ([-far, L, -far], [far, far, far]),
                ([-far, -far, -far], [far, far, 0.0]), ([-far, -far, L], [far, far, far])]

    def fluid_region(self):
        L = self.reference_length
        return ([-1e9, 0.0, 0.0], [1e9, L, L])
