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
    """Nearly inviscid TG (Re = 10^5, physical ν = 1e-5), 32 across, to t = 0.5. The mode
    u = (−cos 2πx sin 2πy, sin 2πx cos 2πy) has k² = 2(2π)², so its kinetic energy decays
    as e^{−2 ν_eff k² t} = e^{−16π² ν_eff t}, ν_eff = ν + ν_num.

    ν_num, the scheme's own viscosity (the ``taylor-green`` default, ``docs/results.md`` §1):
    ν_eff = 5.81e-5 / 1.95e-5 at 25 / 50 across, ν_num = 4.81e-5 / 0.95e-5. At 32 across,
    linear in dx between them: ν_num = 0.95e-5 + (1/32 − 1/50)/(1/25 − 1/50) × 3.86e-5
    = 3.1e-5 (2.7e-5 by a power law in dx through both, 3.7e-5 linear in N), so
    ν_eff = 4.1e-5 (3.7–4.7e-5). Predicted loss 1 − e^{−16π² × 4.1e-5 × 0.5} = 0.32 %
    (0.29–0.37 %); measured 0.355 % (ν_eff = 4.5e-5).

    Bounds on the loss 1 − KE(0.5)/KE(0):
    - upper: 1.5 × the prediction, 0.485 %. Doubling ν_num fails it: 2 × 3.1e-5 gives
      ν_eff = 7.2e-5 and a 0.57 % loss (2 × 2.7e-5, the low interpolation: 0.50 %; twice
      the measured ν_num 3.5e-5: 0.63 %); the bound itself is ν_num = 5.2e-5, 1.5 × the
      measured. Checked: δ = 0.2 loses 1.37 % (fails; it passed the former 2 % bound), the
      shift without its Taylor correction 0.478 % (ν_num × 1.45: passes, just). The BFS
      scheme's ν_eff = 2.35e-3 (25 across) would take 17 %.
    - lower: the physical viscosity's own 1 − e^{−16π² × 1e-5 × 0.5} = 0.079 %, less the
      f32 round-off of the energy sums (1e-4): 0.069 %. A loss below it is a ν_eff below ν,
      the particle noise feeding the vortex (``docs/results.md`` §1; δ = 0.05 here: the
      energy grows by 0.15 %), which a bound of no growth alone would let through."""
    sc = TaylorGreen({"re": 1e5, "resolution": 32})
    sim, m = run_scene_inline(sc, 0.5)
    check_state(sim, 0.03)
    hist = np.asarray(m["kinetic_energy_history"])
    loss = 1.0 - kinetic_energy(sim) / hist[0, 1]
    assert 0.00069 < loss < 0.00485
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
