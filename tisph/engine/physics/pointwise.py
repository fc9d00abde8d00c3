"""The per-particle updates of one stage as one loop, for an integrator that does not fold
them into loops of its own (``engine/physics/effect.py``: ``ParticleUpdate``).

The two-sweep integrator runs the ``after_density`` updates inside its density update and
the ``after_kick`` ones inside its closing kick; the one-sweep leapfrog, whose density and
velocity change in one update before the neighbour list is refreshed, runs them here, as a
pass at the start of ``pre_rates`` and of ``post_step`` (where the same effects' passes ran
before they were updates)."""

import taichi as ti

from tisph.engine.physics.effect import ParticleUpdate, Pass


@ti.data_oriented
class PointwiseSweep:
    """Every update of one stage, in declaration order, in one loop over the particles."""

    def __init__(self, state, updates: list[ParticleUpdate]):
        if not updates:
            raise ValueError("a pointwise sweep needs at least one update")
        self.state = state
        self.updates = list(updates)
        self.funcs = [u.func for u in self.updates]

    @ti.func
    def body(self, dt):
        for i in range(self.state.n):
            for update in ti.static(self.funcs):
                update(i, dt)

    def as_pass(self, stage: str) -> Pass:
        names = [u.name for u in self.updates]
        return Pass("+".join(names), stage, None,
                    "; ".join(f"{u.name}: {u.doc}" for u in self.updates), body=self.body)


def describe_updates(updates: list[ParticleUpdate]) -> str:
    """What a loop that folds these updates in also does (for ``--explain``)."""
    return "".join(f"; then {u.name}: {u.doc}" for u in updates)
