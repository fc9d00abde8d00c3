"""Continuity equation, paper eq. 2."""

from __future__ import annotations

import taichi as ti

from tisph.engine.physics.effect import Effect


@ti.data_oriented
class ContinuityEquation(Effect):
    """dρ_a/dt = Σ_b m_b (v_a − v_b) · ∇_a W_ab (paper eq. 2; Monaghan 1992).

    Wall particles enter with their own (prescribed) velocity."""

    name = "continuity"
    doc = "density rate from the continuity equation (paper eq. 2)"

    def setup(self, model) -> None:
        self.state = model.state

    def density_terms(self):
        return [self]

    @ti.func
    def density_rate(self, i, j, xij, r, gw):
        return self.state.mass(j) * (self.state.v[i] - self.state.v[j]).dot(gw)
