"""The force of the fluid on solid bodies made of wall particles, per body and per term
(pressure, viscous, repulsive, wall function), for drag and lift metrics.

In SPH a wall particle b acts on a fluid particle a only through the pair terms of the
momentum equation (paper eq. 3; ``engine/physics/momentum.py``, ``engine/physics/walls.py``,
``engine/physics/wall_function.py``): m_a a_ab is the force of b on a. The fluid then pushes
the body B with the opposite force (Newton's third law, which the symmetric pair forms obey):

    F_B = − Σ_{a fluid} Σ_{b ∈ B} m_a a_ab(t),

summed here over the model's own force terms (the very ``acceleration(i, j, …)`` functions
the force pass sums, so whatever wall treatment and viscous form a scene chose is what is
integrated) and over the same neighbour list. Because every fluid–fluid pair force cancels
in the sum over the fluid, Σ_B F_B = −Σ_a m_a (dv_a/dt − g) whenever every wall particle
belongs to some body: the bodies carry the fluid's weight and momentum change — the
conservation law ``tests/test_body_force.py`` checks. A body is a set of wall particles with
one integer id (:class:`tisph.services.geometry.Layout` numbers its wall groups); the ids are given
in the order of the scene's particle arrays and followed through the reordering by the stable
particle id ``pid``. Coefficients: C = F / (½ ρ U² A) with A the reference length (2D, per
unit depth) or area (3D) (e.g. Schäfer & Turek 1996, Notes Numer. Fluid Mech. 52:547, eq. 2
for a cylinder in a channel).
"""

from __future__ import annotations

import numpy as np
import taichi as ti

from tisph.engine.fields.state import FLUID, INLET, OUTLET, WALL


def term_label(term) -> str:
    """The name a force term is reported under: its effect's name ("pressure_gradient",
    "viscosity", "repulsive_wall", "wall_function", …)."""
    return str(term.term_name)


@ti.data_oriented
class BodyForces:
    """Force of the fluid on each body: ``BodyForces(model, body)`` once, then
    :meth:`compute` (or :meth:`total`) whenever the state is that of a completed step.

    ``body``: an integer per particle in the order of the ModelSpec's particle arrays (−1:
    no body; fluid entries are ignored). The neighbour list must be current, as it is after
    ``Model.prime`` and after every step."""

    def __init__(self, model, body: np.ndarray):
        body = np.asarray(body)
        st = model.state
        if body.shape != (st.n,) or not np.issubdtype(body.dtype, np.integer):
            raise ValueError(f"body: one integer id per particle ({st.n}), got "
                             f"{body.dtype} {body.shape}")
        self.model = model
        self.state = st
        self.nbrs = model.nbrs
        self.kernel = model.kernel
        self.terms = list(model.interaction.force_terms)
        if not self.terms:
            raise ValueError("the model has no force terms: no force acts on a body")
        self.labels = [term_label(t) for t in self.terms]
        self.n_bodies = max(int(body.max()) + 1, 1)
        self.body_of = ti.field(ti.i32, shape=st.n)  # by stable particle id
        self.body_of.from_numpy(np.where(body >= 0, body, -1).astype(np.int32))
        self.out = ti.Vector.field(st.dim, st.dtype, shape=(len(self.terms), self.n_bodies))

    @ti.kernel
    def _sum(self):
        s = self.state
        for t, b in self.out:
            self.out[t, b] = ti.Vector.zero(s.dtype, s.dim)
        for i in range(s.n):
            k = s.kind[i]
            if k == FLUID or k == INLET or k == OUTLET:
                xi = s.x[i]
                mi = s.mass(i)
                for n in range(self.nbrs.nbr_count[i]):
                    j = self.nbrs.nbr[i, n]
                    if s.kind[j] == WALL:
                        b = self.body_of[s.pid[j]]
                        if b >= 0:
                            xij = self.nbrs.delta(xi, s.x[j])
                            r = xij.norm()
                            gw = self.kernel.grad(xij, r)
                            for q, term in ti.static(enumerate(self.terms)):
                                self.out[q, b] += -mi * term.acceleration(i, j, xij, r, gw)

    def compute(self) -> dict[str, np.ndarray]:
        """{term label: forces (n_bodies, dim)} and "total", the sum of the terms. Terms of
        the same label (none in the built-in effects) are added together."""
        self._sum()
        per = self.out.to_numpy().astype(np.float64)  # (terms, bodies, dim)
        out: dict[str, np.ndarray] = {}
        for q, label in enumerate(self.labels):
            out[label] = out.get(label, 0.0) + per[q]
        out["total"] = per.sum(axis=0)
        return out

    def total(self) -> np.ndarray:
        """The total force (n_bodies, dim) on each body."""
        return self.compute()["total"]


def force_coefficients(force, rho: float, speed: float, reference: float) -> np.ndarray:
    """C = F / (½ ρ U² A): drag (flow direction) and lift (across) coefficients of a force,
    A a reference length in 2D (per unit depth) or area in 3D."""
    if rho <= 0 or speed <= 0 or reference <= 0:
        raise ValueError("force_coefficients: rho, speed and reference must be positive")
    return np.asarray(force, dtype=np.float64) / (0.5 * rho * speed * speed * reference)
