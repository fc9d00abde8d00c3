"""Backward-facing step: geometry, buffers and recycling, the imposed inflow, mass balance,
stability at the paper's Re = 132,000. (The laminar step against its published solution:
``test_bfs_laminar.py``.)"""

import numpy as np
import pytest

from tisph.cases.bfs.scene import BackwardFacingStep
from tisph.engine.fields.state import FLUID, INLET, OUTLET, SPARE, WALL
from tisph.engine.model import Model
from tisph.engine.simulation import Callback, IterationInterval, Simulation
from tisph.services.reliability.watch import InstabilityWatch


def build(params):
    sc = BackwardFacingStep(params)
    return sc, Model(sc.build())


def test_geometry_no_fluid_in_solids_and_wall_layers_complete():
    sc = BackwardFacingStep({"resolution": 18})
    x, kind, geo = sc.geometry()
    hs = sc.h_step
    fl = kind != WALL
    xf = x[fl]
    assert np.all(xf[:, 1] > 0) and np.all(xf[:, 1] < 1)
    assert not np.any((xf[:, 0] < 0) & (xf[:, 1] < hs))  # nothing inside the step
    xw = x[~fl]
    solid = (xw[:, 1] > 1) | (xw[:, 1] < 0) | ((xw[:, 0] < 0) & (xw[:, 1] < hs))
    assert np.all(solid)
    # complete layers: for fluid particles away from the open ends, the kernel support is
    # filled — Shepard sum Σ V W within 1.5 % of 1 (as on an unbounded lattice)
    dx, h = geo["dx"], geo["h"]
    from tisph.engine.physics.kernel import WendlandC2

    k = WendlandC2(2, h)
    sel = np.nonzero(fl & (x[:, 0] > geo["x_in"] + 2 * h) & (x[:, 0] < geo["x_out"] - 2 * h))[0]
    sel = sel[:: max(1, len(sel) // 400)]
    for i in sel:
        r = np.linalg.norm(x - x[i], axis=1)
        assert abs(np.sum(k.w_numpy(r)) * dx * dx - 1.0) < 0.015
    # every wall particle has a unit normal into the fluid
    nrm = geo["normal"][~fl]
    assert np.allclose(np.linalg.norm(nrm, axis=1), 1.0)


@pytest.mark.parametrize("integrator", ["kdk", "verlet"])
def test_padded_list_sweep_equals_the_unpadded_one(integrator):
    """The paper's BFS set-up (every pair term the step has: pressure, Cleary viscosity with
    the SPS eddy viscosity, repulsive walls, wall functions, delta-SPH, the velocity
    gradient, buffers): the sweep over list rows padded to 8 slots (the CPU default) gives the
    rates of the unpadded sweep on the same start, to f32 round-off (1e-5 of the largest);
    counting the padding slots as neighbours would add each row's first neighbour up to 7
    more times."""
    rates = {}
    for pad in (1, 8):
        sc = BackwardFacingStep({"resolution": 12, "integrator": integrator})
        spec = sc.build()
        spec.list_pad = pad
        m = Model(spec)
        assert m.nbrs.pad == pad
        m.prime()
        order = np.argsort(m.state.pid.to_numpy())
        rates[pad] = {k: getattr(m.state, k).to_numpy()[order] for k in ("acc", "drho")}
    for k in ("acc", "drho"):
        scale = np.abs(rates[1][k]).max()
        assert scale > 0
        assert np.abs(rates[8][k] - rates[1][k]).max() < 1e-5 * scale, k


def test_presets_match_paper_particle_counts():
    for key, n in (("40k", 40062), ("160k", 160122)):
        sc = BackwardFacingStep({})
        sc.set_resolution(None, key)
        got = len(sc.geometry()[0])
        assert abs(got - n) / n < 0.03


def run(params, t_end, band=0.05):
    sc, m = build(params)
    sim = Simulation(m, t_end)
    for cb in sc.callbacks(sim, None):
        sim.add_callback(cb)
    sc.params["density_band"] = band
    watch = InstabilityWatch(m, sc)
    sim.add_callback(Callback(watch, IterationInterval(20), name="watch"))
    sim.run()
    return sc, m, sim, watch


def test_buffers_conserve_particles_and_mass_flux():
    """Over 27 time units at coarse resolution no particle is lost or duplicated, and the
    mass in equals the mass out within 1 % over the averaging window (after t = 12: before
    that the particles settle from the start lattice into a disordered packing and the
    domain gives up ~2 % of its particles; measured)."""
    # without inflow turbulence: at 12 across, its fluctuations move the domain's content
    # by ~1 % over this window (measured 1.3 %); at the default resolution the balance is
    # 0.04 % with it (README)
    sc, m, sim, watch = run({"resolution": 12, "averaging_start": 12.0, "outlet_length": 15,
                             "inflow_turbulence": 0.0}, 27.0)
    st = m.state.to_numpy(["x", "kind", "pid"])
    k = st["kind"]
    assert sorted(st["pid"].tolist()) == list(range(m.state.n))
    active = k != SPARE
    xa = np.round(st["x"][active] / (0.01 * m.dx)).astype(np.int64)
    assert len(np.unique(xa, axis=0)) == active.sum()  # no two particles on one spot
    ob = sim.scene_state.open_boundary
    assert ob.total_in > 300 and ob.total_out > 300
    flux = np.asarray(sim.scene_state.flux_history)
    sel = flux[:, 0] >= 12.0
    m_in = flux[sel][-1, 1] - flux[sel][0, 1]
    m_out = flux[sel][-1, 2] - flux[sel][0, 2]
    assert abs(m_in - m_out) / m_in < 0.01
    n0 = int(np.sum(np.isin(sc.build().particles["kind"], [FLUID, INLET, OUTLET])))
    n1 = int(np.sum(np.isin(k, [FLUID, INLET, OUTLET])))
    assert n1 - n0 == ob.total_in - ob.total_out
    # the imposed flux: each buffer row j carries u(y_j)/dx particles per unit time through
    # x_in, so the window's count is Σ_j u(y_j)/dx · Δt (1,270 here, 8 rows); the count can
    # miss by one particle per row (0.6 %)
    rows = (1.0 / 1.5) / m.dx  # H1 = H2/1.5
    y = 1.0 / 3.0 + (np.arange(round(rows)) + 0.5) * m.dx
    imposed = np.sum(sc.inlet_velocity(y)) / m.dx * (flux[sel][-1, 0] - flux[sel][0, 0])
    assert abs(m_in - imposed) / imposed < 0.01


def test_inflow_is_the_one_seventh_power_law():
    """The inflow buffer's target velocities at the default resolution (20 rows across H1)
    follow u = U (2d/H1)^(1/7): a log–log fit of u against 2d/H1 gives the exponent 1/7 to
    1e-4 (f32), U = 1 to 1e-4, and the rows' mean is the bulk velocity n/(n+1) = 0.875 plus
    the midpoint rule's 0.29 % for 20 rows, within 0.1 % (n = 6 or 8 would be 2 % off)."""
    sc = BackwardFacingStep({})
    spec = sc.build()
    kind = spec.particles["kind"]
    y = spec.particles["x"][kind == INLET, 1]
    u = spec.particles["inlet_target_velocity"][kind == INLET, 0]
    h1 = 1.0 - sc.h_step
    d = np.minimum(y - sc.h_step, 1.0 - y) * 2.0 / h1
    slope, icpt = np.polyfit(np.log(d), np.log(u), 1)
    assert abs(slope - 1.0 / 7.0) < 1e-4 and abs(np.exp(icpt) - 1.0) < 1e-4
    assert len(np.unique(np.round(y, 6))) == 20
    assert abs(np.mean(u) / (0.875 * 1.0029) - 1.0) < 1e-3


def test_re132000_short_run_stays_stable():
    """The paper's set-up (sps + wall functions) at the default resolution for 2 time units:
    no NaN, |ρ/ρ0 − 1| < 3 %, no particle in a wall (the watch trips otherwise)."""
    sc, m, sim, watch = run({}, 2.0, band=0.03)
    st = m.state.to_numpy(["x", "v", "rho", "kind"])
    f = st["kind"] == FLUID
    assert np.all(np.isfinite(st["v"])) and np.all(np.isfinite(st["rho"]))
    assert np.max(np.abs(st["rho"][f] - 1.0)) < 0.03
    assert watch.max_density_variation < 0.03
    assert np.max(m.state.eddy_viscosity.to_numpy()) > 0  # SPS active
    assert np.max(m.state.wall_shear_stress.to_numpy()) > 0  # wall functions active
    # the run-time estimate's time step (CFL-limited here) is the one the run took, within 10 %
    dt, limit = sc.estimated_dt()
    assert limit == "cfl" and abs(sim.time / sim.iteration - dt) < 0.1 * dt


@pytest.mark.slow
def test_inflow_band_and_fixed_filter_are_resolution_independent():
    """The inflow-turbulence wavelengths and, with ``filter_length``, the SPS filter width Δ
    are physical lengths: the same at two resolutions (to round-off), and at the default the
    band starts at 4 dx (0.2 H1 = 4/30 H2)."""
    a = BackwardFacingStep({"resolution": 30})
    b = BackwardFacingStep({"resolution": 60})
    sa, sb = a.turbulence_scales(a.spacing()), b.turbulence_scales(b.spacing())
    assert np.allclose(sa, sb, rtol=1e-12)
    assert abs(sa[0] - 4.0 / 30.0) < 1e-12 and abs(sa[1] - 0.5 * 2.0 / 3.0) < 1e-12
    # below the band's floor the 4 dx limit wins (what the particles can carry)
    c = BackwardFacingStep({"resolution": 12})
    assert abs(c.turbulence_scales(c.spacing())[0] - 4.0 / 12.0) < 1e-12
    deltas = []
    for res in (30, 60):
        sc, m = build({"resolution": res, "filter_length": 0.13})
        deltas.append(m.turbulence.delta)
    assert abs(deltas[0] - 0.13 / 3.0) < 1e-12 and abs(deltas[1] - deltas[0]) < 1e-12
    _, m = build({"resolution": 30})
    assert abs(m.turbulence.delta - m.h) < 1e-12  # default: Δ = h (paper section 3)


def test_an_inlet_channel_of_fewer_than_four_particles_is_refused():
    """Expansion ratio 7.474 at 7 across H2 leaves H1/dx = 0.9 particles for the inflow
    profile, which the analysis cannot read): refused before the
    run with a one-line UserError naming the count; 4 rows (resolution 6, ER 1.5) build."""
    from tisph.base.errors import UserError

    with pytest.raises(UserError, match="0.9 particles across the inlet channel"):
        BackwardFacingStep({"resolution": 7, "expansion_ratio": 7.474})
    assert BackwardFacingStep({"resolution": 6}).particle_count() > 0
