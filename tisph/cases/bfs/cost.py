"""What a backward-facing-step run will cost before it runs: the time step it will mostly take,
the criterion that sets it, and the wall time that follows from the measured throughput.

The acoustic CFL limit is Δt = CFL h/(c_s + 1.3 U) (|v| ≈ 1.3 U in the jet behind the lip).
The viscous limit is ``momentum.viscous_dt`` with ν + ν_T, the eddy viscosity estimated where
it is largest:
- Smagorinsky SPS: ν_T ≈ (C_S Δ)² · 0.9 U/dx at the step lip, whose resolved strain rate is
  resolution-limited (measured at 160k with Δ = 0.3 h_step, t = 6–8). With Δ = h the CFL
  limit always wins; with a fixed Δ (``filter_length``) the viscous one takes over at fine
  resolution, and Δt falls like dx³.
- Mixing length and k–ε (taken as the mixing length's): ℓ ≤ 0.09 δ (δ = H2/2) and the shear
  layer's strain |S| ≈ 5 U/H2, which does not grow as dx falls (the largest ν_T measured
  0.0096 and 0.0099 U H2 at 13.9k and 44.7k, ``benchmarks/results/viscous_dt_share.md``):
  the viscous limit falls like dx² and stays above the acoustic one to 360k.
"""


from tisph.engine.physics.kernel import make_kernel
from tisph.engine.physics.momentum import cleary_stiffness, lattice_viscosity_factor, viscous_dt
from tisph.engine.physics.turbulence import ESCUDIER_LAMBDA

# particle-steps per second of a whole default BFS run on a 2-core CPU (f32): 13,153
# particles, steady 3.51 M (``python -m tisph bfs --arch cpu --no-render``, 390 s on a 2-core
# AMD EPYC). The banner holds it at every N; ``python -m tisph estimate bfs`` times the
# machine it runs on instead.
MEASURED_THROUGHPUT = (13153, 3.51e6)


def acoustic_dt(params: dict, dx: float, u: float) -> float:
    """The acoustic CFL limit CFL h/(c_s + 1.3 u) at spacing ``dx`` (c_s = ``cs_factor`` u)."""
    return params["cfl"] * (params["h_ratio"] * dx) / (params["cs_factor"] * u + 1.3 * u)


def viscous_stiffness(params: dict, dx: float) -> float:
    """The lattice stiffness s of the scene's viscous term (Morris, or Cleary with its ξ) that
    ``momentum.viscous_dt`` divides by."""
    kernel = make_kernel(params["kernel"], 2, params["h_ratio"] * dx)
    if params["viscosity"] == "morris":
        return 1.0 / lattice_viscosity_factor(kernel, dx, "morris")
    xi = params["xi"] if params["xi"] > 0 else 4.0 / lattice_viscosity_factor(kernel, dx,
                                                                                "cleary")
    return cleary_stiffness(xi, 2)


def step_time_step(params: dict, dx: float, u: float, nu: float,
                   filter_delta: float) -> tuple[float, str]:
    """(Δt, "cfl" or "viscous") for the scene's ``params`` at spacing ``dx``, velocity scale
    ``u``, molecular viscosity ``nu`` and SPS filter width ``filter_delta``."""
    p = params
    dt_cfl = acoustic_dt(p, dx, u)
    nu_t = 0.0
    if p["closure"] == "sps":
        nu_t = (p["cs"] * filter_delta) ** 2 * 0.9 * u / dx
    elif p["closure"] in ("mixing_length", "k_epsilon"):
        nu_t = (ESCUDIER_LAMBDA * 0.5) ** 2 * 5.0 * u
    dt_visc = viscous_dt(p["dt_viscous"], p["h_ratio"] * dx, nu + nu_t,
                         viscous_stiffness(p, dx))
    return (dt_cfl, "cfl") if dt_cfl <= dt_visc else (dt_visc, "viscous")


def run_estimate(particles: int, dt: float, limit: str, t_end: float, scene: str) -> str:
    """Steps and wall minutes to ``t_end`` at the default run's measured throughput
    (:data:`MEASURED_THROUGHPUT`, held at every ``particles``); ``scene`` names the scene in
    the command that times this machine instead."""
    steps = t_end / dt
    rate = MEASURED_THROUGHPUT[1]
    sec = particles * steps / rate
    return (f"about {steps:,.0f} steps ({limit}-limited dt ~ {dt:.3g}); estimated "
            f"{sec / 60:.1f} min on a 2-core CPU (at the default bfs run's "
            f"{rate / 1e6:.1f} M particle-steps/s; `python -m tisph estimate {scene}` times "
            "this machine)")
