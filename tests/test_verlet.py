"""The one-sweep leapfrog (``integrator=verlet``, ``tisph/physics/verlet.py``): it meets the
same analytic targets as the two-sweep default, conserves momentum, reads the previous level
in its dissipative terms, refuses an unstable viscous dt, and resumes bit for bit."""

import json

import numpy as np
import pytest

from tests.conftest import run_scene_inline
from tests.test_physics import lattice_model
from tests.test_reliability import final_state, kill_mid_run, tisph
from tisph.cases.channel import Poiseuille
from tisph.cases.taylor_green import TaylorGreen
from tisph.errors import UserError
from tisph.fields.state import FLUID
from tisph.model import Domain, Model, ModelSpec
from tisph.physics.continuity import ContinuityEquation
from tisph.physics.density_diffusion import DensityDiffusion
from tisph.physics.eos import TaitEOS
from tisph.physics.momentum import ClearyViscosity, PressureGradient


def test_verlet_taylor_green_meets_the_default_targets():
    """32 x 32, t = 0.3, the scene's accurate default with the one-sweep scheme: decay-rate
    error < 2 % (the issue's target), L2 < 3 % (the two-sweep test's bound)."""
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


def test_verlet_conserves_momentum_in_a_periodic_box():
    """Every pair term is antisymmetric and each level is updated by a sum of them: total
    momentum is constant to f32 round-off over 200 steps (Euler steps included)."""
    rng = np.random.default_rng(11)
    eff = [ContinuityEquation(), DensityDiffusion(0.1), PressureGradient(),
           ClearyViscosity(0.01)]
    dx = 1.0 / 32
    from tisph.cases.base import lattice

    x = lattice([0, 0], [1, 1], dx)
    n = len(x)
    parts = {"x": x, "v": rng.normal(0, 0.3, x.shape),
             "rho": 1.0 + 0.005 * rng.standard_normal(n), "m": np.full(n, dx * dx),
             "kind": np.full(n, FLUID, dtype=np.int32), "p": np.zeros(n)}
    spec = ModelSpec(dim=2, dx=dx, h=1.3 * dx, domain=Domain([0, 0], [1, 1], [True, True]),
                     particles=parts, eos=TaitEOS(1.0, 10.0), effects=eff,
                     integrator="verlet")
    m = Model(spec)
    m.prime()
    mass = m.state.m.to_numpy()
    p0 = (mass[:, None] * m.state.v.to_numpy()).sum(0)
    scale = np.sum(mass * np.linalg.norm(m.state.v.to_numpy(), axis=1))
    for _ in range(200):
        m.step(m.dt)
        m.next_dt()
    assert m.integrator.steps == 200
    p1 = (mass[:, None] * m.state.v.to_numpy()).sum(0)
    assert np.max(np.abs(p1 - p0)) < 2e-5 * scale
    assert np.max(np.abs(m.state.v.to_numpy())) > 0.02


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
    dx = 1.0 / 24
    from tisph.cases.base import lattice

    x = lattice([0, 0], [1, 1], dx)
    n = len(x)
    parts = {"x": x, "v": field_a(x), "rho": np.ones(n), "m": np.full(n, dx * dx),
             "kind": np.full(n, FLUID, dtype=np.int32), "p": np.zeros(n)}
    spec = ModelSpec(dim=2, dx=dx, h=1.3 * dx, domain=Domain([0, 0], [1, 1], [True, True]),
                     particles=parts, eos=TaitEOS(1.0, 10.0),
                     effects=[ClearyViscosity(0.05)], integrator="verlet")
    m = Model(spec)
    m.prime()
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


def test_verlet_killed_and_resumed_matches_uninterrupted(tmp_path):
    """The two levels and the step counter (Euler steps every 40) are in the checkpoint: a
    resumed run ends where an uninterrupted one does (tolerance 1e-6, f32 round-off)."""
    base = ["poiseuille", "--quiet", "--no-render", "--t-end", "3", "--checkpoint-every",
            "100", "--set", "resolution=12", "--set", "integrator=verlet"]
    ref = tmp_path / "ref"
    assert tisph(*base, "--out", str(ref)).returncode == 0
    run = tmp_path / "run"
    kill_mid_run(base + ["--out", str(run)], run, 300)
    r = tisph("resume", str(run), "--quiet")
    assert r.returncode == 0, r.stderr
    a, ta = final_state(ref)
    b, tb = final_state(run)
    assert ta == tb
    for k in ("x", "v", "rho"):
        assert np.max(np.abs(a[k] - b[k])) <= 1e-6
    sa = json.loads((ref / "summary.json").read_text())
    sb = json.loads((run / "summary.json").read_text())
    assert sa["steps"] == sb["steps"] and abs(sa["l2_error"] - sb["l2_error"]) < 1e-9
