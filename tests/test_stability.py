"""Hard cases that must stay stable (short forms; long forms are benchmarks)."""

import math

import numpy as np

from tests.conftest import run_scene_inline
from tisph.cases.bfs import BackwardFacingStep
from tisph.cases.channel import Poiseuille
from tisph.cases.taylor_green import TaylorGreen
from tisph.fields.state import FLUID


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
    """Nearly inviscid TG (Re = 10^5): energy must not grow (it can only decay)."""
    sc = TaylorGreen({"re": 1e5, "resolution": 32})
    e0 = 0.25 * 1.0  # ½ ∫ |u|² over the unit box at t = 0 (ρ = 1)
    sim, m = run_scene_inline(sc, 0.5)
    check_state(sim, 0.03)
    e = kinetic_energy(sim)
    assert e <= e0 * 1.01 and e > 0.5 * e0
    assert sim.model.state.n == 32 * 32


def test_taylor_green_perturbed_lattice():
    """A randomly perturbed start (20 % of dx): stable, energy decays, no clumping."""
    sc = TaylorGreen({"resolution": 32, "perturbation": 0.2})
    sim, m = run_scene_inline(sc, 0.3)
    check_state(sim, 0.03)
    hist = np.asarray(m["kinetic_energy_history"])
    assert hist[-1, 1] < hist[0, 1]
    assert math.isfinite(m["decay_rate_error"])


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
