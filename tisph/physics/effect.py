"""The protocol every physical effect follows.

An effect is a small object named in the paper's language. It may
- allocate per-particle fields (``allocate``), only when the scene enables it;
- contribute pair terms to the fused neighbour pass: ``density_terms`` (each with a
  ``ti.func density_rate(i, j, xij, r, gw)``) and ``force_terms`` (each with a
  ``ti.func acceleration(i, j, xij, r, gw)``);
- use the SPH velocity gradient that the density pass sums alongside the continuity
  equation (``velocity_gradient_terms``: ``ti.func use_velocity_gradient(i, grad)``), which
  saves the effect a neighbour sweep of its own;
- contribute per-particle accelerations (``particle_terms``: ``ti.func particle_acceleration(i)``);
- add named passes at fixed points of the step (``passes``: a list of ``Pass``);
- bound the time step (``dt_limits``: callables returning ``(name, dt)``).
Nothing that is not enabled is allocated, compiled or run.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

# points of the step where passes run, in this order
STAGES = ("post_drift", "pre_rates", "post_rates", "post_step")


@dataclass
class Pass:
    name: str
    stage: str
    run: Callable[..., None]  # called as run(model, dt)
    doc: str = ""


class Effect:
    name = "effect"
    doc = ""

    def allocate(self, model) -> None:
        """Register per-particle fields on ``model.state``."""

    def setup(self, model) -> None:
        """Called once every effect has allocated; build Taichi objects here."""

    def density_terms(self) -> list:
        return []

    def force_terms(self) -> list:
        return []

    def velocity_gradient_terms(self) -> list:
        return []

    def particle_terms(self) -> list:
        return []

    def passes(self) -> list[Pass]:
        return []

    def dt_limits(self) -> list:
        return []

    def describe(self) -> dict:
        return {"name": self.name, "doc": self.doc}
