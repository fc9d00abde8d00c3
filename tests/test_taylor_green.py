"""Taylor-Green vortex: the default (shifting + volume constraint + renormalised Morris
viscosity, see ``tisph/cases/taylor_green.py``) against a naive lattice start, on a short
coarse run (32 x 32, t_end = 0.3).

Measured (f32, CPU): default decay_rate_error 0.0113, l2_error 0.0044; naive lattice
(shifting off, unperturbed lattice) 0.171 and 0.128: the lattice degrades from t ~ 0.15."""

import numpy as np
import pytest

from tests.conftest import run_scene_inline
from tisph.base.errors import UserError
from tisph.cases.taylor_green import TaylorGreen
from tisph.engine.model import Model
from tisph.engine.physics.momentum import lattice_viscosity_factor

SHORT = {"resolution": 32}
T_END = 0.3


def test_default_beats_naive_lattice():
    sim, good = run_scene_inline(TaylorGreen(dict(SHORT)), T_END)
    assert sim.completed
    assert good["decay_rate_error"] < 0.02  # measured 0.0113
    assert good["l2_error"] < 0.03  # measured 0.0044

    _, naive = run_scene_inline(TaylorGreen(dict(SHORT, shifting=False, perturbation=0.0)),
                                T_END)
    assert naive["decay_rate_error"] > 0.08  # measured 0.171
    assert naive["l2_error"] > 0.06  # measured 0.128
    assert naive["decay_rate_error"] > 5.0 * good["decay_rate_error"]


def test_viscosity_moment_on_lattice_is_the_lattice_factor():
    """On the unperturbed start lattice the renormalisation moment λ of every particle is
    the lattice factor of ``lattice_viscosity_factor`` (0.996 at h = 1.6 dx)."""
    scene = TaylorGreen({"resolution": 16, "perturbation": 0.0, "eta2": 1e-6})
    spec = scene.build()
    # every particle's volume m/rho the lattice cell dx^2 (the scene's start has the
    # uniform mass rho0 dx^2 at the density of the initial pressure, 0.3 % off it here)
    spec.particles["rho"][:] = spec.eos.rho0
    model = Model(spec)
    model.prime()
    lam = model.state.viscosity_moment.to_numpy()
    want = lattice_viscosity_factor(model.kernel, model.dx, "morris")
    assert want == pytest.approx(0.9958, abs=1e-3)
    assert np.max(np.abs(lam - want)) < 2e-3


def test_summation_density_is_rho0_on_lattice():
    scene = TaylorGreen({"resolution": 16, "perturbation": 0.0, "density": "summation",
                         "shifting": False, "transport_velocity": True})
    model = Model(scene.build())
    model.prime()
    rho = model.state.rho.to_numpy()
    # positions encode the initial pressure: |rho/rho0 - 1| <= 0.5/c^2 = 0.005
    assert np.max(np.abs(rho - 1.0)) < 6e-3
    assert float(np.mean(rho)) == pytest.approx(1.0, abs=1e-4)


def test_transport_velocity_and_shifting_are_exclusive():
    with pytest.raises(UserError):
        TaylorGreen({"transport_velocity": True})
