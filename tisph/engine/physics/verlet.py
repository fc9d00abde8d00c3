"""One neighbour sweep per step: the Verlet (leapfrog) scheme of DualSPHysics
(Crespo et al. 2015, eq. 17-19), with the dissipative terms lagged one step.

Scheme, with every rate from one sweep at (x^n, v^n, ρ^n) and Δt_s = Δt_{n-1} + Δt_n:
    v^{n+1} = v^{n-1} + Δt_s a^n,   ρ^{n+1} = ρ^{n-1} + Δt_s (dρ/dt)^n
    x^{n+1} = x^n + Δt_n v^n + ½ Δt_n² a^n
and every ``euler_interval`` steps (40, as DualSPHysics) an Euler step
    v^{n+1} = v^n + Δt_n a^n,       ρ^{n+1} = ρ^n + Δt_n (dρ/dt)^n
that couples the even and odd steps, whose difference (the leapfrog's computational mode)
is otherwise undamped.

Why the lag. Leapfrog is neutral for waves (sound: stable for ω Δt < 1, against < 2 for the
two-sweep scheme of ``integrator.py``) but unconditionally unstable for diffusion evaluated
at v^n: the computational mode grows by 1 + λΔt a step (λ the decay rate of a mode), which at
the default viscous Δt is 1.7 for the shortest modes, far too fast for an Euler step every
40 to hold. So the viscous term (ν + ν_T), the walls' no-slip ghost velocity and δ-SPH read
the previous level (v^{n-1}, ρ^{n-1}): then a mode obeys z² − 2iωΔt z − (1 − 2λΔt) = 0,
whose roots multiply to 1 − 2λΔt — both decay, for λΔt < 1, i.e. half the forward-Euler
viscous limit (lattice bound C_ν ≈ 0.35, ``benchmarks/results/viscous_dt_limit.md``; so
dt_viscous ≤ 0.17 here, and the default 0.125 is inside). The eddy viscosity ν_T summed in
the sweep is used from the next step on (a coefficient, lagged like the term it scales). The
wall-function friction is not lagged: its λΔt is ~1e-4 (u*²/(|u| dx) Δt).

Cost: one fused sweep (continuity, δ-SPH, pressure, viscosity, walls) instead of two, plus
two more particle fields (v^{n-1}, ρ^{n-1}). Accuracy: second order for the conservative
part, first order in time for the lagged dissipation (an O(λΔt) relative error in the decay
rate, ≤ 0.7 % at the default dt on Taylor–Green).
"""


import taichi as ti

from tisph.engine.fields.state import FLUID
from tisph.engine.physics.effect import Pass
from tisph.engine.physics.integrator import StepReductions

# leapfrog is stable for ω Δt < 1 (half the two-sweep scheme's bound); the cap keeps a margin
CFL_STABLE_MAX_VERLET = 0.5
# lagged dissipation is stable for λ Δt < 1: half of the measured forward-Euler lattice bound
VISCOUS_STABLE_MAX_VERLET = 0.17


def check_viscous_dt(dt_viscous: float, limiter: bool, where: str = "") -> None:
    """Refuse (UserError) a viscous dt coefficient above this scheme's stable bound, unless
    the limiter is off (the switch that drives a scheme past its limit on purpose)."""
    if limiter and dt_viscous > VISCOUS_STABLE_MAX_VERLET:
        from tisph.base.errors import UserError

        raise UserError(f"{where}dt_viscous={dt_viscous:g} is above the verlet integrator's "
                        f"stable {VISCOUS_STABLE_MAX_VERLET:g} (its dissipation is lagged a "
                        f"step): set dt_viscous <= {VISCOUS_STABLE_MAX_VERLET:g} or "
                        "integrator=kdk")


@ti.data_oriented
class LeapfrogVerlet(StepReductions):
    name = "verlet"
    single_sweep = True
    folds_particle_updates = False  # run as passes (physics/pointwise.py)
    cfl_stable_max = CFL_STABLE_MAX_VERLET

    @staticmethod
    def allocate(model) -> None:
        """The previous level, before any effect binds to it."""
        st = model.state
        st.add("v_prev", (model.dim,), "verlet", "velocity of the previous step v^{n-1}")
        st.add("rho_prev", (), "verlet", "density of the previous step rho^{n-1}")

    def __init__(self, model, euler_interval: int = 40):
        super().__init__(model)
        if euler_interval < 1:
            raise ValueError("verlet euler_interval must be >= 1")
        self.euler_interval = int(euler_interval)
        self.steps = 0
        self.dt_prev = 0.0

    @ti.kernel
    def _lag(self):
        s = self.state
        for i in range(s.n):
            s.v_prev[i] = s.v[i]
            s.rho_prev[i] = s.rho[i]

    @ti.kernel
    def _update(self, dt: float, dt_sum: float, euler: ti.i32):
        s = self.state
        md = 0.0  # kernel-scope: reduced per thread
        sd = 0.0
        for i in range(s.n):
            vn = s.v[i]
            rn = s.rho[i]
            if s.kind[i] == FLUID:
                a = s.acc[i]
                if euler:
                    s.v[i] = vn + dt * a
                    s.rho[i] = rn + dt * s.drho[i]
                else:
                    s.v[i] = s.v_prev[i] + dt_sum * a
                    s.rho[i] = s.rho_prev[i] + dt_sum * s.drho[i]
                step = dt * vn + (0.5 * dt * dt) * a
                xn = self.nbrs.wrap(s.x[i] + step)
                s.x[i] = xn
                ti.atomic_max(md, self.nbrs.displacement(i, xn))
                ti.atomic_max(sd, step.norm())
            # non-fluid particles (walls, buffers) are set by their passes: their previous
            # level is simply their present one, so that a buffer particle that turns fluid
            # starts its leapfrog from a consistent pair
            s.v_prev[i] = vn
            s.rho_prev[i] = rn
        self.nbrs.max_disp[None] = md
        self.nbrs.step_disp[None] = sd

    def rate_passes(self, model) -> list[Pass]:
        return [Pass("combined_pass", "step", None,
                     "one sweep: drho/dt and dv/dt at (x^n, v^n, rho^n), dissipative terms "
                     "at (v^{n-1}, rho^{n-1})",
                     body=model.interaction.combined_body)] + model.stage_passes["post_rates"]

    def _rates(self, model) -> None:
        for p in self.rate_passes_once(model):
            p.run(model, 0.0)

    def _fuse(self, model) -> None:
        """Let the sweep compute the time-step maxima when nothing after it changes v or a
        and there is no eddy viscosity to bound (else the separate reduction kernel runs)."""
        sp = model.stage_passes
        if (model.turbulence.name == "none" and not sp["post_rates"] and not sp["post_step"]
                and model.interaction.reduce_into is None):
            model.interaction.fuse_reductions(self.red)
            self.fused_reductions = True

    def prime(self, model) -> None:
        self._fuse(model)
        model.nbrs.build()
        self._lag()
        for p in model.stage_passes["pre_rates"]:
            p.run(model, 0.0)
        if model.interaction.gradient_terms:
            self._rates(model)  # ν_T of the initial flow before it is first used
        self._rates(model)

    def _verlet_update(self, dt: float) -> None:
        euler = self.steps % self.euler_interval == 0
        self._update(dt, dt + self.dt_prev, 1 if euler else 0)

    def step_passes(self, model) -> list[Pass]:
        sp = model.stage_passes
        # the update tracked the fluid's displacement; a pass that moves particles after it
        # (buffers, shifting) either folds in its own or makes the list check them all
        tracked = all(p.tracks_displacement for p in sp["post_drift"])
        return ([Pass("verlet_update", "step", lambda m, dt: self._verlet_update(dt),
                      "v, rho from the level before (Euler from this level every "
                      f"{self.euler_interval} steps); x += dt v + dt^2 a/2 (fluid)")]
                + sp["post_drift"]
                + [Pass("neighbour_update", "step", lambda m, dt: m.nbrs.update(tracked=tracked),
                        "rebuild Verlet list (and reorder by cell) when it may miss a pair "
                        "within the support (fields/neighbours.py)")]
                + sp["pre_rates"] + self.rate_passes_once(model) + sp["post_step"])

    def finish_step(self, dt: float) -> None:
        self.dt_prev = dt
        self.steps += 1

    def scheme(self) -> str:
        return (f"leapfrog Verlet (DualSPHysics), one sweep per step, dissipation lagged one "
                f"step, Euler step every {self.euler_interval}")

    def state_dict(self) -> dict:
        return {"steps": self.steps, "dt_prev": self.dt_prev}

    def load_state_dict(self, d: dict) -> None:
        self.steps = int(d["steps"])
        self.dt_prev = float(d["dt_prev"])
