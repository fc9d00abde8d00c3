"""Log-law wall functions, paper eq. 8–9 (Houghton & Carpenter 2003):

    U⁺ = y⁺                     for y⁺ < 11.6        (eq. 8)
    U⁺ = 2.54 ln y⁺ + 5.56      for 11.6 < y⁺ < 100  (eq. 9)
with U⁺ = ū/V_*, y⁺ = y V_*/ν, V_* = √(τ_w/ρ).

Procedure (paper section 4): each wall particle takes the tangential velocity and distance of
the fluid particles nearest the wall (a kernel-weighted average over its fluid neighbours),
solves eq. 8–9 for V_* and stores the wall shear stress τ_w = ρ0 V_*². The fluid particles
near the wall then feel τ_w instead of the laminar viscous wall term: a particle a receives

    a_a = − (τ_w,b / ρ_a) (W_ab V_b / ℓ_K) t̂_a   from every wall particle b,

where t̂_a is the direction of a's velocity relative to the wall, tangential to it, and
ℓ_K = ∫_0^∞ Σ_{b∈wall} W_ab V_b dy (computed on the wall lattice at set-up) makes the force
per unit wall area exactly τ_w. Beyond y⁺ = 100 the log law is still used (reported as
``wall_y_plus_max``).

Variants (paper section 7): ``mode="instantaneous"`` (τ_w from this step's velocities, the
paper's), ``mode="previous"`` (τ_w from the previous step's end); ``iterations`` Newton
iterations on eq. 9 per step, warm-started from the previous V_* (1 = the paper's single
iteration; more converge it fully each step).
"""

import math

import numpy as np
import taichi as ti

from tisph.engine.fields.state import FLUID, WALL
from tisph.engine.physics.effect import Effect, Pass, WallUpdate

Y_PLUS_LAMINAR = 11.6
KAPPA_INV = 2.54
B_LOG = 5.56


def friction_velocity(u: float, y: float, nu: float, iterations: int = 50,
                      start: float | None = None) -> float:
    """Host reference solution of eq. 8–9 for V_* (used by tests and set-up)."""
    if u <= 0 or y <= 0:
        return 0.0
    s_lam = math.sqrt(nu * u / y)
    if y * s_lam / nu <= Y_PLUS_LAMINAR:
        return s_lam
    s = start if start else u / 25.0
    for _ in range(iterations):
        lg = math.log(max(y * s / nu, 1e-30))
        f = s * (KAPPA_INV * lg + B_LOG) - u
        fp = KAPPA_INV * lg + B_LOG + KAPPA_INV
        s = max(s - f / fp, 1e-6 * s_lam)
    if y * s / nu < Y_PLUS_LAMINAR:
        return s_lam
    return s


def wall_kernel_moment(kernel, dx: float, layers: int) -> float:
    """ℓ_K = Σ_k dx Σ_{b∈wall} W(|x_k − x_b|) V_b for fluid rows y_k = (k + ½) dx above a flat
    wall of ``layers`` rows at y = −(l + ½) dx (2D lattice, or 3D)."""
    d = kernel.dim
    n = int(math.ceil(kernel.support / dx)) + 2
    xs = (np.arange(-n, n + 1)) * dx
    total = 0.0
    for k in range(n):
        yk = (k + 0.5) * dx
        w = 0.0
        for layer in range(layers):
            yb = -(layer + 0.5) * dx
            if d == 2:
                r = np.hypot(xs, yk - yb)
            else:
                gx, gz = np.meshgrid(xs, xs, indexing="ij")
                r = np.sqrt(gx ** 2 + gz ** 2 + (yk - yb) ** 2)
            w += np.sum(kernel.w_numpy(r)) * dx ** d
        total += w * dx
    return float(total)


@ti.data_oriented
class WallFunction(Effect):
    name = "wall_function"
    doc = "log-law wall functions (paper eq. 8-9), wall shear stress from near-wall particles"

    def __init__(self, nu: float, rho0: float, layers: int, mode: str = "instantaneous",
                 iterations: int = 1):
        if mode not in ("instantaneous", "previous"):
            raise ValueError("wall_function_mode must be instantaneous or previous")
        if iterations < 1:
            raise ValueError("wall_function_iterations must be >= 1")
        self.nu = float(nu)
        self.rho0 = float(rho0)
        self.layers = int(layers)
        self.mode = mode
        self.iterations = int(iterations)

    def allocate(self, model) -> None:
        st = model.state
        self.normal = st.add("wall_normal", (model.dim,), self.name,
                             "unit normal of wall particles, into the fluid")
        self.depth = st.add("wall_depth", (), self.name,
                            "distance of a wall particle below the wall surface")
        self.tau = st.add("wall_shear_stress", (), self.name,
                          "wall shear stress tau_w on wall particles (eq. 8-9)")
        self.ustar = st.add("friction_velocity", (), self.name,
                            "friction velocity V_* on wall particles")
        self.yplus = st.add("wall_y_plus", (), self.name,
                            "y+ of the near-wall fluid seen by each wall particle")

    def setup(self, model) -> None:
        self.state = model.state
        self.nbrs = model.nbrs
        self.kernel = model.kernel
        self.ell = wall_kernel_moment(model.kernel, model.dx, self.layers)
        self.y_max = 1.5 * model.dx  # "particles nearest to the wall": first rows only
        self.dx = model.dx
        # this step's τ_w inside the wall treatment's own loop over the wall particles
        self.hosted = self.mode == "instantaneous" and model.wall.hosts_wall_updates

    @ti.func
    def solve(self, u, y, start):
        s_lam = ti.sqrt(self.nu * u / y)
        s = s_lam
        if y * s_lam / self.nu > Y_PLUS_LAMINAR:
            s = start
            if s <= 0.0:
                s = u / 25.0
            for _ in range(self.iterations):
                lg = ti.log(ti.max(y * s / self.nu, 1e-30))
                f = s * (KAPPA_INV * lg + B_LOG) - u
                fp = KAPPA_INV * lg + B_LOG + KAPPA_INV
                s = ti.max(s - f / fp, 1e-6 * s_lam)
            if y * s / self.nu < Y_PLUS_LAMINAR:
                s = s_lam
        return s

    @ti.func
    def _shear_at(self, w, dt):
        """τ_w, V_* and y+ of wall particle w from the fluid of its first rows (eq. 8-9)."""
        s = self.state
        sw = 0.0
        su = 0.0
        sy = 0.0
        n = self.normal[w]
        for k in range(self.nbrs.nbr_count[w]):
            f = self.nbrs.nbr[w, k]
            if s.kind[f] == FLUID:
                xfw = self.nbrs.delta(s.x[f], s.x[w])
                y = xfw.dot(n) - self.depth[w]
                if y > 0.0 and y < self.y_max:
                    rel = s.v[f] - s.v[w]
                    ut = rel - rel.dot(n) * n
                    wgt = self.kernel.w(xfw.norm())
                    sw += wgt
                    su += ut.norm() * wgt
                    sy += y * wgt
        tau = 0.0
        us = 0.0
        yp = 0.0
        if sw > 0.0:
            u = su / sw
            y = sy / sw
            if u > 0.0:
                us = self.solve(u, y, self.ustar[w])
                tau = self.rho0 * us * us
                yp = y * us / self.nu
        self.tau[w] = tau
        self.ustar[w] = us
        self.yplus[w] = yp

    @ti.func
    def _wall_shear_stress_body(self, dt):
        s = self.state
        for w in range(s.n):
            if s.kind[w] == WALL:
                self._shear_at(w, dt)

    def force_terms(self):
        return [self]

    @ti.func
    def acceleration(self, i, j, xij, r, gw):
        """Branch-free: every pair loads the wall fields (allocated for all particles) and
        the term is selected, so the neighbour loop stays vectorised; only a fluid–wall pair
        with a tangential slip (|u_t| > 1e-12) gets a non-zero term."""
        s = self.state
        n = self.normal[j]
        rel = s.v[i] - s.v[j]
        ut = rel - rel.dot(n) * n
        mag = ut.norm()
        on = (s.kind[j] == WALL) & (s.kind[i] == FLUID) & (mag > 1e-12)
        coef = -(self.tau[j] / s.rho[i]) * (self.kernel.w(r) * s.mass(j) / s.rho[j]
                                            / self.ell)
        return ti.select(on, coef, 0.0) * ut / ti.select(on, mag, 1.0)

    def _doc(self) -> str:
        return (f"tau_w from the log law at each wall particle ({self.mode}, "
                f"{self.iterations} Newton iteration(s))")

    def passes(self):
        if self.hosted:
            return []
        stage = "pre_rates" if self.mode == "instantaneous" else "post_step"
        return [Pass("wall_shear_stress", stage, None, self._doc(), writes_motion=False,
                     body=self._wall_shear_stress_body)]

    def wall_updates(self):
        """τ_w taken inside the wall treatment's loop when it has one and τ_w is this step's:
        it reads the fluid's v, which the extrapolation before it does not write."""
        return [WallUpdate("wall_shear_stress", self._shear_at, self._doc())] \
            if self.hosted else []

    def diagnostics(self) -> dict:
        """The largest y+ and τ_w over the wall particles, as the last step left them."""
        kind = self.state.kind.to_numpy()
        walls = kind == WALL
        yp, tau = self.yplus.to_numpy()[walls], self.tau.to_numpy()[walls]
        return {"wall_y_plus_max": float(yp.max()) if yp.size else 0.0,
                "wall_shear_stress_max": float(tau.max()) if tau.size else 0.0}

    def describe(self):
        return {"name": self.name, "doc": self.doc, "mode": self.mode,
                "iterations": self.iterations, "ell_K": self.ell, "layers": self.layers}
