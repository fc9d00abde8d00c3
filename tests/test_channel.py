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
    errs = []
    for res in (10, 20):
        _, m = run_scene_inline(Poiseuille({"resolution": res}), 0.5)
        errs.append(m["l2_error"])
    assert errs[1] < 0.8 * errs[0]


def test_couette_against_series():
    _, m = run_scene_inline(Couette({"resolution": 16}), 0.5)
    assert m["l2_error"] < 0.02


@pytest.mark.parametrize("wall", ["repulsive"])
def test_poiseuille_repulsive_walls_run(wall):
    """The paper's Lennard-Jones walls hold the fluid (no particle through a wall) but are
    less accurate than the generalised wall: error under 10 %, recorded in the README."""
    sim, m = run_scene_inline(Poiseuille({"wall": wall, "resolution": 16}), 0.5)
    assert m["l2_error"] < 0.10
    y = sim.model.state.x.to_numpy()[:, 1][sim.model.state.kind.to_numpy() == 0]
    assert y.min() > 0.0 and y.max() < 1.0
