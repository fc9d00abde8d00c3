"""Per-particle updates (``ParticleUpdate``) folded into the integrator's own loops, and the
time-step maxima taken in the closing kick (``tisph/engine/physics/integrator.py``,
``tisph/engine/physics/pointwise.py``): each update runs once per step at its stage under both
integrators, and the folded maxima equal a fresh reduction of the same state."""

import numpy as np
import pytest
import taichi as ti

from tisph.cases.bfs.laminar import LaminarBackwardFacingStep
from tisph.cases.channel import Poiseuille
from tisph.engine.fields.state import FLUID
from tisph.engine.model import Model
from tisph.engine.physics.effect import Effect, ParticleUpdate


@ti.data_oriented
class StageProbe(Effect):
    """Records, for every particle, the time its ``after_kick`` update has summed (Σ Δt), and
    the density and velocity each update saw."""

    name = "stage_probe"

    def allocate(self, model) -> None:
        st = model.state
        self.clock = st.add("probe_clock", (), self.name, "sum of dt over after_kick calls")
        self.rho_seen = st.add("probe_rho", (), self.name, "rho at the after_density update")
        self.v_seen = st.add("probe_v", (model.dim,), self.name, "v at the after_kick update")

    def setup(self, model) -> None:
        self.state = model.state

    @ti.func
    def _after_density(self, i, dt):
        self.rho_seen[i] = self.state.rho[i]

    @ti.func
    def _after_kick(self, i, dt):
        self.clock[i] += dt
        self.v_seen[i] = self.state.v[i]

    def particle_updates(self):
        return [ParticleUpdate("probe_density", "after_density", self._after_density),
                ParticleUpdate("probe_kick", "after_kick", self._after_kick)]


@pytest.mark.parametrize("integrator", ["kdk", "verlet"])
def test_each_update_runs_once_a_step_at_its_stage(integrator):
    """Poiseuille (closed channel, no pass after the closing kick that touches rho or v), 40
    steps. Once a step: every particle's Σ Δt equals the simulated time; the sum of 40 f32
    terms carries at most 40 half-ulps of relative error, 40 × 6e-8 = 2.4e-6, so the bound is
    5e-6 (a missed or doubled call is off by 1/40 = 2.5 %). At its stage: the density the
    after_density update saw and the velocity the after_kick update saw are the end-of-step
    values, exactly (nothing changes them later in the step)."""
    spec = Poiseuille({"integrator": integrator}).build()
    probe = StageProbe()
    spec.effects = list(spec.effects) + [probe]
    m = Model(spec)
    m.prime()
    t = 0.0
    for _ in range(40):
        m.step(m.dt)
        t += m.dt
        m.next_dt()
    fluid = m.state.kind.to_numpy() == FLUID
    clock = probe.clock.to_numpy()
    np.testing.assert_allclose(clock, t, rtol=5e-6)
    assert np.array_equal(probe.rho_seen.to_numpy()[fluid], m.state.rho.to_numpy()[fluid])
    assert np.array_equal(probe.v_seen.to_numpy()[fluid], m.state.v.to_numpy()[fluid])


def test_folded_time_step_maxima_equal_a_fresh_reduction():
    """The laminar step at 10 across (open boundaries, outlet sponge, volume relaxation; no
    post_step pass writes v, a or nu_T, so the two-sweep integrator takes max |v|, max |a|
    and max nu_T in its closing kick). After each of 30 steps the folded maxima equal those
    of the separate reduction kernel over the same state exactly: a maximum does not depend
    on the order of its terms."""
    m = Model(LaminarBackwardFacingStep({"resolution": 10}).build())
    assert m.integrator.fused_reductions
    m.prime()
    for _ in range(30):
        m.step(m.dt)
        folded = m.integrator.reductions()
        fresh = m.integrator.reductions(fresh=True)
        assert folded == fresh
        m.next_dt()
    assert folded["v_max"] > 0.5  # the inflow's bulk speed is 1: the maxima are live


@pytest.mark.parametrize("integrator", ["kdk", "verlet"])
def test_shared_launches_equal_separate_kernels_bit_for_bit(integrator):
    """The laminar step at 10 across, 120 steps, twice from the same start: once as the step
    runs (consecutive passes that declare a body share one launch, ``engine/physics/launch.py``),
    once with every pass its own kernel (``step_passes``). The loops are the same loops in
    the same order, so positions, velocities and densities agree exactly, and the run did
    share launches (fewer launches than passes)."""
    models = [Model(LaminarBackwardFacingStep({"resolution": 10, "integrator": integrator})
                    .build()) for _ in range(2)]
    shared, separate = models
    for m in models:
        m.prime()
    it = separate.integrator
    passes = it.step_passes(separate)
    assert len(shared.integrator.launches(shared)) < len(passes)
    for _ in range(120):
        shared.step(shared.dt)
        shared.next_dt()
        dt = separate.dt
        for p in passes:
            p.run(separate, dt)
        it.finish_step(dt)
        separate.next_dt()
    for name in ("x", "v", "rho"):
        a = getattr(shared.state, name).to_numpy()
        b = getattr(separate.state, name).to_numpy()
        assert np.array_equal(a, b), name
