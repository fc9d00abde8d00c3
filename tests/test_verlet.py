"""The one-sweep leapfrog (``integrator=verlet``, ``tisph/engine/physics/verlet.py``): it meets the
same analytic targets as the two-sweep default, reads the previous level in its dissipative
terms and refuses an unstable viscous dt. Momentum conservation (2D and 3D) and the exact
resume are the engine's tests, run with both integrators (``test_physics.py``,
``test_reliability.py``)."""


import numpy as np
import pytest

from tests.conftest import run_scene_inline
from tests.test_physics import lattice_model
from tests.test_reliability import tisph
from tisph.base.errors import UserError
from tisph.cases.channel import Poiseuille
from tisph.cases.taylor_green import TaylorGreen
from tisph.engine.model import Model
from tisph.engine.physics.momentum import ClearyViscosity


def test_verlet_taylor_green_meets_the_default_targets():
    """32 x 32, t = 0.3, the scene's accurate default with the one-sweep scheme: decay-rate
    error < 2 % (the scene's accuracy target), L2 < 3 % (the two-sweep test's bound)."""
    sim, m = run_scene_inline(TaylorGreen({"resolution": 32, "integrator": "verlet"}), 0.3)
    assert sim.completed
    assert m["decay_rate_error"] < 0.02
    assert m["l2_error"] < 0.03


def test_verlet_poiseuille_meets_one_percent():
    """Default Poiseuille (Re = 5, viscous-dominated, so the lag of the viscous term is what
    keeps the leapfrog stable): L2 error against Morris 1997 eq. 21 below 1 %."""
    sim, m = run_scene_inline(Poiseuille({"integrator": "verlet"}), 1.0)
    assert sim.completed
    assert m["l2_error"] < 0.01
    assert m["v_rms"] < 1e-3


def test_verlet_viscous_term_reads_the_previous_level():
    """With v^n = A and v^{n-1} = B, the one-sweep viscous acceleration equals the two-sweep
    one of a model whose velocity is B (to f32 round-off), and differs from that of A."""
    rng = np.random.default_rng(5)

    def field_a(x):
        return np.stack([np.sin(2 * np.pi * x[:, 1]), np.zeros(len(x))], 1)

    b = None

    def field_b(x):
        nonlocal b
        b = rng.normal(0, 0.5, x.shape)
        return b

    kdk_b = lattice_model(24, [ClearyViscosity(0.05)], periodic=(True, True), v=field_b)
    kdk_a = lattice_model(24, [ClearyViscosity(0.05)], periodic=(True, True), v=field_a)
    m = lattice_model(24, [ClearyViscosity(0.05)], periodic=(True, True), v=field_a,
                      integrator="verlet")
    n = m.state.n
    # the state is reordered by cell: index the start-order field by the stable id
    m.state.v_prev.from_numpy(b[m.state.pid.to_numpy()].astype(np.float32))
    m.interaction.combined_pass()

    def by_id(model):
        out = np.empty((n, 2))
        out[model.state.pid.to_numpy()] = model.state.acc.to_numpy()
        return out

    got, want, other = by_id(m), by_id(kdk_b), by_id(kdk_a)
    scale = np.max(np.abs(want))
    assert np.max(np.abs(got - want)) < 1e-5 * scale
    assert np.max(np.abs(got - other)) > 0.1 * scale


def test_verlet_refuses_a_viscous_dt_above_its_bound():
    """Lagged dissipation is stable for λΔt < 1, half the two-sweep bound: dt_viscous 0.25
    is refused before anything runs, with the remedy in the message."""
    with pytest.raises(UserError, match="dt_viscous"):
        Model(Poiseuille({"integrator": "verlet", "dt_viscous": 0.25}).build())
    r = tisph("poiseuille", "--set", "integrator=verlet", "--set", "dt_viscous=0.25",
              "--quiet", "--no-render")
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "integrator=kdk" in r.stderr
