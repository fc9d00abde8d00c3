"""Hard cases that must stay stable (short forms; long forms are benchmarks)."""


import numpy as np

from tests.conftest import run_scene_inline
from tisph.cases.bfs.scene import BackwardFacingStep
from tisph.cases.channel import Poiseuille
from tisph.cases.taylor_green import TaylorGreen
from tisph.engine.fields.state import FLUID


def check_state(sim, band):
    st = sim.model.state.to_numpy(["x", "v", "rho", "kind"])
    f = st["kind"] == FLUID
    assert np.all(np.isfinite(st["x"])) and np.all(np.isfinite(st["v"]))
    assert np.max(np.abs(st["rho"][f] - 1.0)) < band
    return st


def kinetic_energy(sim):
    st = sim.model.state.to_numpy(["v", "m", "kind"])
    f = st["kind"] == FLUID
    return 0.5 * float(np.sum(st["m"][f] * np.sum(st["v"][f] ** 2, axis=1)))


def test_taylor_green_re_1e5_stays_bounded():
    """Nearly inviscid TG (Re = 10^5), 32 across, to t = 0.5: the kinetic energy decays as
    e^{−16π² ν_eff t}. The physical ν = 1e-5 takes 0.08 %; the scheme's ν_eff at 25 / 50
    across is 5.8e-5 / 2.0e-5 (``docs/results.md`` §1), so about 4.3e-5 here: 0.34 %
    (measured 0.36 %). Bounds: the energy does not grow (the start's KE, to f32 round-off,
    1e-4) and loses less than 2 % (six times the expected loss; the BFS scheme's
    ν_eff = 2.35e-3 would take 19 %)."""
    sc = TaylorGreen({"re": 1e5, "resolution": 32})
    sim, m = run_scene_inline(sc, 0.5)
    check_state(sim, 0.03)
    hist = np.asarray(m["kinetic_energy_history"])
    ratio = kinetic_energy(sim) / hist[0, 1]
    assert 0.98 < ratio <= 1.0 + 1e-4
    assert sim.model.state.n == 32 * 32


def test_taylor_green_perturbed_lattice():
    """A start perturbed by 40 % of dx (twice the scene's default), Re = 100, 32 across, to
    t = 0.3: stable, no clumping, and the kinetic energy decays at the analytic rate 16π²/Re
    within 3 %: the viscous vortex's 2 % target (met at 50 across with 0.60 %,
    ``docs/results.md`` §1) plus 1 % for the coarser lattice and the disorder (measured
    0.99 %). The naive lattice start, for scale, is 17 % off (``test_taylor_green.py``)."""
    sc = TaylorGreen({"resolution": 32, "perturbation": 0.4})
    sim, m = run_scene_inline(sc, 0.3)
    check_state(sim, 0.03)
    assert m["decay_rate_error"] < 0.03


def test_very_coarse_channel():
    """About ten particles across the channel: still stable and within 5 % of analytic."""
    sim, m = run_scene_inline(Poiseuille({"resolution": 10}), 1.0)
    check_state(sim, 0.02)
    assert m["l2_error"] < 0.05


def test_very_coarse_bfs_re132000():
    """The BFS at ~10 particles across H2 (3 across the step) for 6 time units."""
    sc = BackwardFacingStep({"resolution": 10})
    sim, _ = run_scene_inline(sc, 6.0)
    st = check_state(sim, 0.05)
    assert np.sum(st["kind"] == FLUID) > 0.9 * np.sum(sc.build().particles["kind"] == FLUID)


def test_requested_cfl_above_limit_is_capped_loudly(capfd):
    """cfl = 5 is past the scheme's stability limit: the limiter caps it at 1.0, says so on
    stderr, records it, and the run stays stable."""
    sc = Poiseuille({"resolution": 12, "cfl": 5.0})
    sim, m = run_scene_inline(sc, 0.5)
    assert sim.model.limiter.cfl_capped and sim.model.limiter.c["cfl"] == 1.0
    assert "above the stable limit" in capfd.readouterr().err
    check_state(sim, 0.02)
    assert m["l2_error"] < 0.05
