"""The neighbour passes: a density pass that sums every enabled density-rate pair term
(continuity, δ-SPH) and a force pass that sums every force pair term (pressure, viscosity,
wall forces, ...) and per-particle term (body force). The term lists are fixed per run and
unrolled with ``ti.static``, so a disabled effect is not compiled at all.

Two passes, not one, because the density must be advanced with the half-step velocity
*before* the pressure of the new positions is evaluated (see ``integrator.py``).

The density pass also sums the SPH velocity gradient when an effect asks for it
(``velocity_gradient_terms``, e.g. the Smagorinsky strain rate of paper eq. 7):

    (∇v)_a = Σ_b (m_b/ρ_b) (v_b − v_a) ⊗ ∇_a W_ab,

at the same (x^{n+1}, v^{n+½}) as dρ/dt, with wall particles lending their no-slip velocity
(``wall.neighbour_velocity``). It costs a few multiply-adds per pair instead of a sweep of
its own. What the wall lends (ghost velocity, density) is from the previous step's
extrapolation, the same lag the density pass has for δ-SPH."""


import taichi as ti

from tisph.engine.fields.state import FLUID, INLET, OUTLET
from tisph.engine.physics.body_launch import BodyLaunch


@ti.data_oriented
class FusedInteraction:
    def __init__(self, model, density_terms: list, force_terms: list, particle_terms: list,
                 gradient_terms: list | None = None):
        self.state = model.state
        self.wall = model.wall
        self.gradient_terms = list(gradient_terms or [])
        self.nbrs = model.nbrs
        self.kernel = model.kernel
        self.density_terms = list(density_terms)
        self.force_terms = list(force_terms)
        self.particle_terms = list(particle_terms)
        # the combined pass can fold the time-step maxima (|v|, |a| of fluid) into ``red``,
        # which saves the integrator a reduction kernel a step; set by the integrator
        self.reduce_into = None
        self.reducing = False
        self._combined_launch = None

    def fuse_reductions(self, red) -> None:
        """Before the first call of ``combined_pass``: also write max |v| and max |a| over
        fluid into red[0], red[1] (red[2], max ν_T, is left at 0)."""
        self.reduce_into = red
        self.reducing = True

    @ti.func
    def _sweep(self, i, density: ti.template(), force: ti.template()):
        """Sum particle i's pair terms over its list: the density-rate terms and the velocity
        gradient (``density``), the force and per-particle terms (``force``), and store them;
        returns the acceleration (zero without ``force``). Both flags are compile-time."""
        s = self.state
        k = s.kind[i]
        drho = 0.0
        acc = ti.Vector.zero(float, s.dim)
        grad = ti.Matrix.zero(float, s.dim, s.dim)
        if k == FLUID or k == INLET or k == OUTLET:
            xi = s.x[i]
            vi = s.v[i]
            cnt = self.nbrs.nbr_count[i]
            for n in range(self.nbrs.padded(cnt)):
                j = self.nbrs.nbr[i, n]
                xij = self.nbrs.delta(xi, s.x[j])
                if ti.static(self.nbrs.pad > 1):
                    # a padding slot (``neighbours.py``): beyond the support, zero terms
                    xij = ti.select(n < cnt, xij, self.nbrs.beyond())
                r = xij.norm()
                gw = self.kernel.grad(xij, r)
                if ti.static(density):
                    for t in ti.static(self.density_terms):
                        drho += t.density_rate(i, j, xij, r, gw)
                    if ti.static(len(self.gradient_terms) > 0):
                        vj = self.wall.neighbour_velocity(j, s.v)
                        grad += (s.mass(j) / s.rho[j]) * (vj - vi).outer_product(gw)
                if ti.static(force):
                    for t in ti.static(self.force_terms):
                        acc += t.acceleration(i, j, xij, r, gw)
            if ti.static(force):
                for t in ti.static(self.particle_terms):
                    acc += t.particle_acceleration(i)
        if ti.static(density):
            s.drho[i] = drho
            for t in ti.static(self.gradient_terms):
                t.use_velocity_gradient(i, grad)
        if ti.static(force):
            s.acc[i] = acc
        return acc

    @ti.func
    def density_body(self, dt):
        for i in range(self.state.n):
            self._sweep(i, True, False)

    @ti.func
    def force_body(self, dt):
        for i in range(self.state.n):
            self._sweep(i, False, True)

    def combined_pass(self) -> None:
        """The one-sweep pass alone, outside a step (tests, benchmarks): its body in a launch
        of its own (``effect.BodyLaunch``)."""
        if self._combined_launch is None:
            self._combined_launch = BodyLaunch(self.combined_body)
        self._combined_launch.run(0.0)

    @ti.func
    def combined_body(self, dt):
        """Every pair term in one sweep (the one-sweep leapfrog, ``engine/physics/verlet.py``): the
        density rate, the velocity gradient and the acceleration at the same state. The
        dissipative terms read the previous level themselves (``model.dissipation_*``)."""
        s = self.state
        # kernel-scope accumulators: Taichi reduces them per thread (an atomic on a field
        # element in the loop is a contended compare-and-swap per particle: measured slower)
        vmax = 0.0
        amax = 0.0
        for i in range(s.n):
            acc = self._sweep(i, True, True)
            if ti.static(self.reducing):
                if s.kind[i] == FLUID:
                    ti.atomic_max(vmax, s.v[i].norm())
                    ti.atomic_max(amax, acc.norm())
        if ti.static(self.reducing):
            self.reduce_into[0] = vmax
            self.reduce_into[1] = amax
            self.reduce_into[2] = 0.0

    def describe(self) -> dict:
        return {"density_terms": [t.name for t in self.density_terms],
                "velocity_gradient_terms": [t.term_name
                                            for t in self.gradient_terms],
                "force_terms": [t.name for t in self.force_terms],
                "particle_terms": [t.name for t in self.particle_terms]}
