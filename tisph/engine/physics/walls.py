"""Solid walls made of boundary particles.

Two treatments:
- ``RepulsiveWall``: the paper's (section 4) — boundary particles exert a Lennard-Jones type
  force normal to the wall (Monaghan 1994, eq. 4.3 with p1 = 12, p2 = 4); they take part in
  the continuity and viscous terms with their own velocity but exert no pressure.
- ``GeneralisedWall``: Adami, Hu & Adams (2012): several layers of wall particles receive a
  pressure extrapolated from the fluid (their eq. 27, with the hydrostatic correction for body
  forces), a density from the inverse equation of state, and a ghost velocity
  2 v_wall − ṽ_f (their eq. 22–23) for the no-slip viscous term. The wall then takes part in
  every pair term exactly as fluid does.
"""


import abc

import taichi as ti

from tisph.engine.fields.state import FLUID, INLET, OUTLET, WALL
from tisph.engine.physics.effect import Effect, Pass


class WallTreatment(Effect, abc.ABC):
    """What the engine asks of a wall treatment: whether wall particles carry a pressure
    (``pressure_from_walls``: then they take part in the pressure gradient and δ-SPH like
    fluid), and the velocity a neighbour lends to a viscous or velocity-gradient sum
    (``neighbour_velocity``, a ``ti.func``: a wall particle's ghost velocity for the
    generalised wall, its own velocity otherwise)."""

    pressure_from_walls: bool = True
    #: whether the treatment loops over the wall particles at ``pre_rates`` and runs the
    #: effects' ``WallUpdate``s inside that loop (``host_wall_updates``)
    hosts_wall_updates: bool = False

    def host_wall_updates(self, updates: list) -> None:
        """Run ``updates`` (``WallUpdate``s) inside this treatment's wall loop; called by the
        model before the first step, only on a treatment that ``hosts_wall_updates``."""
        raise ValueError(f"wall treatment {self.name} has no loop over the wall particles to "
                         f"run {', '.join(u.name for u in updates)} in")

    @abc.abstractmethod
    def neighbour_velocity(self, j, v):
        """``ti.func``: the velocity neighbour j lends to a sum over the velocity field v."""


@ti.data_oriented
class NoWall(WallTreatment):
    """What a model uses when the scene declares no wall treatment: walls (if any) lend
    their own velocity and carry the pressure the equation of state gives them."""

    name = "none"

    def __init__(self):
        self.state = None

    def setup(self, model) -> None:
        self.state = model.state

    @ti.func
    def neighbour_velocity(self, j, v):
        return v[j]


@ti.data_oriented
class GeneralisedWall(WallTreatment):
    name = "generalised_wall"
    doc = "Adami et al. (2012) generalised wall: extrapolated pressure, no-slip ghost velocity"
    pressure_from_walls = True
    hosts_wall_updates = True

    def __init__(self, body_force=None):
        self.g = None if body_force is None else [float(c) for c in body_force]
        self._wall_updates: list = []
        self._hosted_names: list[str] = []

    def host_wall_updates(self, updates: list) -> None:
        self._wall_updates = [u.func for u in updates]
        self._hosted_names = [u.name for u in updates]

    def allocate(self, model) -> None:
        self.v_ghost = model.state.add("wall_ghost_velocity", (model.dim,), self.name,
                                       "no-slip ghost velocity of wall particles (Adami eq. 22)")

    def setup(self, model) -> None:
        self.state = model.state
        self.nbrs = model.nbrs
        self.kernel = model.kernel
        self.eos = model.eos
        # the ghost velocity feeds the viscous term, so it is extrapolated from the level that
        # term reads (the previous one under the one-sweep leapfrog, physics/verlet.py)
        self.vel = model.dissipation_velocity
        if self.g is None:
            self.g = [0.0] * model.dim

    @ti.func
    def neighbour_velocity(self, j, v):
        """The velocity neighbour j lends to a viscous or gradient sum over the velocity field
        ``v``: its own, or for a wall particle the no-slip ghost velocity (Adami eq. 22).

        Both are loaded and one is selected: a load inside a branch keeps the compiler from
        vectorising the neighbour loop, and that doubled the cost of the density pass that
        sums the Smagorinsky velocity gradient (``docs/design.md``, branch-free pair terms)."""
        return ti.select(self.state.kind[j] == WALL, self.v_ghost[j], v[j])

    @ti.func
    def _extrapolate_body(self, dt):
        s = self.state
        for w in range(s.n):
            if s.kind[w] == WALL:
                sw = 0.0
                sp = 0.0
                srx = ti.Vector.zero(float, s.dim)
                sv = ti.Vector.zero(float, s.dim)
                xw = s.x[w]
                for k in range(self.nbrs.nbr_count[w]):
                    f = self.nbrs.nbr[w, k]
                    kf = s.kind[f]
                    if kf == FLUID or kf == INLET or kf == OUTLET:
                        xwf = self.nbrs.delta(xw, s.x[f])
                        wgt = self.kernel.w(xwf.norm())
                        sw += wgt
                        sp += s.p[f] * wgt
                        srx += s.rho[f] * xwf * wgt
                        sv += self.vel[f] * wgt
                g = ti.Vector(self.g, dt=float)
                if sw > 0.0:
                    pw = (sp + g.dot(srx)) / sw
                    s.p[w] = pw
                    s.rho[w] = self.eos.density(pw)
                    self.v_ghost[w] = 2.0 * s.v[w] - sv / sw
                else:
                    s.p[w] = self.eos.p_background
                    s.rho[w] = self.eos.rho0
                    self.v_ghost[w] = s.v[w]
                for update in ti.static(self._wall_updates):
                    update(w, dt)

    def passes(self):
        return [Pass("wall_pressure_extrapolation", "pre_rates", None,
                     "wall p, rho and ghost velocity from nearby fluid (Adami 2012 eq. 22-27)",
                     body=self._extrapolate_body, hosts=tuple(self._hosted_names))]


@ti.data_oriented
class RepulsiveWall(WallTreatment):
    """f_ab = D [(r0/r)^p1 − (r0/r)^p2] r_ab / r² for r < r0 (Monaghan 1994 eq. 4.3), per unit
    mass, exerted by wall particle b on fluid particle a; r0 = the initial particle spacing."""

    name = "repulsive_wall"
    doc = "Lennard-Jones type repulsive boundary force (paper section 4; Monaghan 1994)"
    pressure_from_walls = False

    def __init__(self, strength: float, r0: float, p1: int = 12, p2: int = 4):
        if strength <= 0 or r0 <= 0:
            raise ValueError("repulsive wall strength and r0 must be positive")
        self.strength = float(strength)
        self.r0 = float(r0)
        self.p1 = int(p1)
        self.p2 = int(p2)

    def setup(self, model) -> None:
        self.state = model.state

    @ti.func
    def neighbour_velocity(self, j, v):
        return v[j]

    def force_terms(self):
        return [self]

    @ti.func
    def acceleration(self, i, j, xij, r, gw):
        a = ti.Vector.zero(float, self.state.dim)
        if self.state.kind[j] == WALL and r < self.r0:
            q = self.r0 / ti.max(r, 1e-6 * self.r0)
            a = self.strength * (q ** self.p1 - q ** self.p2) * xij / (r * r + 1e-12 * self.r0)
        return a

    def describe(self):
        return {"name": self.name, "doc": self.doc, "D": self.strength, "r0": self.r0,
                "p1": self.p1, "p2": self.p2}
