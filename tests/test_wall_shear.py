"""The wall shear stress record (``tisph/cases/bfs/wall_shear.py``): τ_w per wall column of
plane Poiseuille flow at steady state against the momentum balance, and the reattachment
where a batch-averaged τ_w(x) turns positive."""

import numpy as np
import pytest

from tests.conftest import run_scene_inline
from tisph.cases.bfs.reattachment import instantaneous_reattachment
from tisph.cases.bfs.wall_shear import (
    WallShearAccumulator,
    fitted_zero,
    wall_shear_reattachment,
)
from tisph.cases.channel import Poiseuille
from tisph.engine.fields.state import WALL


class _Clock:
    """The one attribute the accumulator reads from a simulation."""

    def __init__(self, t: float):
        self.time = t


def test_poiseuille_wall_shear_per_column():
    """Plane Poiseuille flow between plates y = 0 and 1, driven by F = 8 ν U per unit mass:
    at steady state each plate holds back half the drive, τ_w = ρ0 F/2 per unit length (the
    fluid's mass per unit length is ρ0 · 1 on the lattice that fills the channel), and the
    record's τ_w summed over the columns times their width is that half of F M. At ν t = 1
    the analytic start-up remainder is 4.2e-5 and the SPH transient and acoustic ringing
    1.6e-4 of F M (``tests/test_body_force.py``, the same run): tolerance 3e-3 on the sum.
    By the translational symmetry of lattice and flow along the periodic x every column
    carries the same τ_w: measured to 4e-6 of the mean in float32, 1e-3 allowed (a wall
    particle binned into the wrong column would move about a third of a column's force,
    one of its 3 layers, into the next). The near-wall flow runs in
    +x, so τ_w > 0 (the sign the reattachment search reads)."""
    scene = Poiseuille({"resolution": 8, "re": 1.0})
    nu = 1.0 / scene.params["re"]
    sim, _ = run_scene_inline(scene, 1.0 / nu, callbacks=False)
    arr = sim.model.spec.particles
    x, kind = np.asarray(arr["x"]), np.asarray(arr["kind"])
    lower = (kind == WALL) & (x[:, 1] < 0.0)
    dx = 1.0 / 8
    centres = np.unique(np.round(x[lower, 0] / dx, 6)) * dx
    acc = WallShearAccumulator(sim.model, lower, centres, dx, batch_span=1.0)
    tau = acc.sample()
    drive = 8.0 * nu * scene.reference_velocity
    rho0 = sim.model.eos.rho0
    assert len(tau) == len(centres) == round(scene.channel_length() / dx)
    assert np.all(tau > 0)
    lx = scene.channel_length()
    assert np.sum(tau * acc.widths) == pytest.approx(0.5 * drive * rho0 * lx, rel=3e-3)
    assert np.abs(tau / tau.mean() - 1.0).max() < 1e-3


def test_reattachment_where_the_batch_mean_shear_turns_positive():
    """τ_w(x) = c (x − x_R) with x_R = 2.3 h in every batch but scaled by a batch factor:
    the zero of a linear function is found exactly by linear interpolation (so x_R to
    round-off, 1e-12), and batches that agree leave a steadiness of zero to round-off. The
    batch means are sample-weighted: two samples in the first batch, one in the second, are
    averaged as three samples."""
    h = 0.5
    x = np.linspace(0.01, 5.0, 200)
    acc = WallShearAccumulator.__new__(WallShearAccumulator)
    acc.centres, acc.widths, acc.batch_span = x, np.full(len(x), x[1] - x[0]), 1.0
    acc.batches = []
    acc.sample = lambda: (x - 2.3 * h) * acc._scale
    for t, scale in ((0.1, 1.0), (0.6, 3.0), (1.2, 2.0), (2.2, 1.0), (3.4, 0.5)):
        acc._scale = scale
        acc(_Clock(t))
    means = acc.batch_means()
    assert [b["samples"] for b in means] == [2, 1, 1, 1]
    assert np.allclose(means[0]["tau"], (x - 2.3 * h) * 2.0)
    r = wall_shear_reattachment(x, means, h, t_start=0.0, t_steady=0.0)
    assert r["reattachment"] == pytest.approx(2.3, abs=1e-12)
    assert r["steadiness"] == pytest.approx(0.0, abs=1e-12)
    assert [c["type"] for c in r["crossings"]] == ["reattachment"]


def test_fitted_zero_carries_the_curvature_bias_derived():
    """On τ = α ξ + γ ξ² with ξ = x − x0 and columns symmetric about x0, the least-squares
    line has slope α (Σ ξ³ = 0) and intercept γ ⟨ξ²⟩, so its zero lies at x0 − γ ⟨ξ²⟩/α:
    a hand computation, met to round-off (1e-12) with one pass. A rigid shift of the profile
    by s moves the zero by s exactly (the motion of a bubble is not smoothed away)."""
    dx, x0, alpha, gamma, w = 0.01, 1.2, 2.0, 0.7, 0.105
    x = x0 + dx * np.arange(-300, 301)
    xi = x - x0
    tau = alpha * xi + gamma * xi ** 2
    inside = np.abs(xi) <= w
    expected = x0 - gamma * np.mean(xi[inside] ** 2) / alpha
    assert fitted_zero(x, tau, x0, w, passes=1) == pytest.approx(expected, abs=1e-12)
    linear = alpha * xi
    assert fitted_zero(x, alpha * (xi - 0.037), x0, w) == pytest.approx(x0 + 0.037,
                                                                        abs=1e-12)
    assert np.isnan(fitted_zero(x, linear, x0, 0.5 * dx))  # one column: no line


def test_fitted_zero_cuts_column_noise_by_the_square_root_of_the_columns():
    """τ_j = α (x_j − x0) + ε_j with independent ε_j of standard deviation σ ≪ α dx, x0
    drawn uniformly within a column. Linearised, the zero of the line through the two
    columns that bracket x0 (a fraction s of the way) moves by −((1 − s) ε_0 + s ε_1)/α,
    of variance σ² ((1 − s)² + s²)/α², which averages 2/3 σ²/α² over s; the line through the
    n columns of the window moves by its intercept at the centroid over α, of variance
    σ²/(n α²), n = 2w/dx = 20 columns in ±0.1 at dx = 0.01 (a window not centred on a
    column holds 20). With 3,000 draws the sample standard deviations carry 1.3 % standard
    error: each is asserted within 6 % of its derivation, so the fitted zero is √(3n/2) ≈ 5.5
    times steadier than the bracketing pair's."""
    rng = np.random.default_rng(7)
    dx, alpha, sigma, w, h = 0.01, 1.0, 5e-4, 0.1, 1.0
    x = dx * np.arange(1, 301)
    raw, fit = [], []
    for _ in range(3000):
        x0 = 2.3 + dx * rng.uniform()
        tau = alpha * (x - x0) + sigma * rng.standard_normal(len(x))
        r = instantaneous_reattachment(x, tau, h)
        raw.append(r - x0)
        fit.append(fitted_zero(x, tau, r, w) - x0)
    n = 20
    assert np.std(raw) == pytest.approx(np.sqrt(2 / 3) * sigma / alpha, rel=0.06)
    assert np.std(fit) == pytest.approx(sigma / (alpha * np.sqrt(n)), rel=0.06)
