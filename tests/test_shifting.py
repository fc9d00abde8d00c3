"""Particle shifting (``tisph/engine/physics/shifting.py``): the Taylor correction moves the fields
with the particle, and the shift follows the concentration gradient."""

import numpy as np

from tisph.engine.fields.state import FLUID
from tisph.engine.model import Domain, Model, ModelSpec
from tisph.engine.physics.continuity import ContinuityEquation
from tisph.engine.physics.eos import TaitEOS
from tisph.engine.physics.shifting import ParticleShifting
from tisph.services.geometry.arrays import lattice

N = 32


def velocity(x):
    return np.stack([np.sin(2 * np.pi * x[:, 1]), np.cos(2 * np.pi * x[:, 0])], axis=1)


def density(x):
    return 1.0 + 0.01 * np.sin(2 * np.pi * x[:, 0])


def shifted_model(correct: bool):
    """A periodic unit box, the lattice displaced at random by up to 0.2 dx (seeded), with
    the smooth fields above; one shifting pass at Δt = 2e-3."""
    dx = 1.0 / N
    rng = np.random.default_rng(7)
    x = (lattice([0, 0], [1, 1], dx) + rng.uniform(-0.2, 0.2, (N * N, 2)) * dx) % 1.0
    n = len(x)
    parts = {"x": x, "v": velocity(x), "rho": density(x), "m": np.full(n, dx * dx),
             "kind": np.full(n, FLUID, dtype=np.int32), "p": np.zeros(n)}
    shifting = ParticleShifting(2.0, 1.0, correct=correct)
    spec = ModelSpec(dim=2, dx=dx, h=1.6 * dx, domain=Domain([0, 0], [1, 1], [True, True]),
                     particles=parts, eos=TaitEOS(1.0, 10.0),
                     effects=[ContinuityEquation(), shifting])
    m = Model(spec)
    m.prime()
    x0 = m.state.x.to_numpy().astype(float)
    shifting._shift(2e-3)
    return m, x0


def field_errors(m):
    x = m.state.x.to_numpy().astype(float)
    ev = np.abs(m.state.v.to_numpy() - velocity(x)).max()
    er = np.abs(m.state.rho.to_numpy() - density(x)).max()
    return ev, er


def test_taylor_correction_carries_the_fields_with_the_particle():
    """Uncorrected, a particle shifted by δr keeps v(x) at x + δr: an error |δr · ∇v| of
    first order (up to 2π max|δr| for these unit-amplitude fields). Corrected with the
    difference gradients, what is left is the gradient's own error on the disordered set
    times |δr|, plus |δr|² |∇²v|/2 (smaller by 2π |δr| ≈ 0.02). On a lattice displaced by up
    to 0.2 dx the difference gradient's first moment Σ_b V_b x_ba ⊗ ∇W_ab is off the identity
    by about 10 % at h = 1.6 dx, so the corrected error is about a tenth of the uncorrected
    one (measured 0.094 for v, 0.114 for ρ); the bound 0.2 leaves room for the seed and
    still fails an uncorrected or half-corrected shift."""
    m_off, x0 = shifted_model(correct=False)
    m_on, _ = shifted_model(correct=True)
    shift = np.abs(m_on.state.x.to_numpy() - x0)
    shift = np.minimum(shift, 1.0 - shift).max()
    assert 0.01 / N < shift < 0.5 / N  # a real, sub-spacing shift
    ev_off, er_off = field_errors(m_off)
    ev_on, er_on = field_errors(m_on)
    assert ev_off > 0.5 * 2 * np.pi * shift  # the first-order error is there without it
    assert ev_on < 0.2 * ev_off
    assert er_on < 0.2 * er_off


def test_shift_goes_down_the_concentration_gradient():
    """The summed shift of a displaced particle points away from the neighbours it came
    closer to: on the lattice with one particle moved by +0.3 dx in x, its shift has a
    negative x component and vanishing y component (by the mirror symmetry y → −y of the
    lattice around it, to round-off)."""
    dx = 1.0 / N
    x = lattice([0, 0], [1, 1], dx)
    k = (N // 2) * N + N // 2
    x[k, 0] += 0.3 * dx
    n = len(x)
    parts = {"x": x, "v": np.zeros((n, 2)), "rho": np.ones(n), "m": np.full(n, dx * dx),
             "kind": np.full(n, FLUID, dtype=np.int32), "p": np.zeros(n)}
    shifting = ParticleShifting(2.0, 1.0)
    spec = ModelSpec(dim=2, dx=dx, h=1.6 * dx, domain=Domain([0, 0], [1, 1], [True, True]),
                     particles=parts, eos=TaitEOS(1.0, 10.0),
                     effects=[ContinuityEquation(), shifting], reorder=False)
    m = Model(spec)
    m.prime()
    shifting._shift(1e-3)
    d = shifting.shift.to_numpy()[k]
    assert d[0] < 0
    assert abs(d[1]) < 1e-4 * abs(d[0]) + 1e-9
