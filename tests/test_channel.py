"""Validation scenes against analytic solutions: start-up Poiseuille and Couette."""

import pytest

from tests.conftest import run_scene_inline
from tisph.cases.channel import Couette, Poiseuille


def test_poiseuille_default_meets_one_percent():
    """Default resolution (20 across), Re = 5, t_end = 1: L2 error <= 1 % (Morris 1997 eq. 21)."""
    sim, m = run_scene_inline(Poiseuille({}), 1.0)
    assert m["l2_error"] < 0.01
    assert m["v_rms"] < 1e-3


def test_poiseuille_error_falls_with_resolution():
    """Halving dx (10 → 20 across, t = 0.5) at least halves the L2 error, as a first-order
    scheme does (ratio 2^−1 = 0.5), with a 10 % margin: ratio < 0.5 × 1.1 = 0.55, an
    observed order log2(1/0.55) = 0.86 or better. Measured: 1.618 % → 0.696 %, ratio 0.430
    (order 1.22); at t = 1 the same pair gives 1.826 % → 0.914 %, ratio 0.501
    (``benchmarks/results/accuracy_full_log.md``: 0.01826 → 0.009142), so the margin covers
    the ratio's dependence on the time of comparison. A scheme that fell to order 0.5
    (ratio 0.71) fails; the former bound of 0.8 let order 0.32 pass."""
    errs = []
    for res in (10, 20):
        _, m = run_scene_inline(Poiseuille({"resolution": res}), 0.5)
        errs.append(m["l2_error"])
    assert errs[1] < 0.55 * errs[0]


def test_couette_against_series():
    _, m = run_scene_inline(Couette({"resolution": 16}), 0.5)
    assert m["l2_error"] < 0.02


@pytest.mark.parametrize("wall", ["repulsive"])
def test_poiseuille_repulsive_walls_run(wall):
    """The paper's Lennard-Jones walls hold the fluid (no particle through a wall) but are
    less accurate than the generalised wall: L2 error 8.85 % measured here (16 across,
    t = 0.5), 9.07 % at 20 across and t = 1 against the generalised wall's 0.91 %
    (``docs/measurements.md``, ``benchmarks/results/accuracy_full_log.md``). Bound: 10 %,
    the measured 8.85 % plus 13 %."""
    sim, m = run_scene_inline(Poiseuille({"wall": wall, "resolution": 16}), 0.5)
    assert m["l2_error"] < 0.10
    y = sim.model.state.x.to_numpy()[:, 1][sim.model.state.kind.to_numpy() == 0]
    assert y.min() > 0.0 and y.max() < 1.0
