"""The k–ε closure (``tisph/engine/physics/k_epsilon.py``): the decay of homogeneous turbulence
against its analytic solution, the SPH diffusion of k against a brute-force lattice sum and
the conservation law it is built to keep, and the BFS scene's refusals."""

import numpy as np
import pytest
import taichi as ti

from tests.test_physics import lattice_model
from tisph.engine.physics.continuity import ContinuityEquation
from tisph.engine.physics.k_epsilon import C_2, C_MU, SIGMA_K, KEpsilonViscosity, inflow_turbulence


@ti.data_oriented
class NoWalls:
    """A periodic box: every particle is far from any wall."""

    @ti.func
    def wall_distance(self, x):
        return 1e6

    def describe(self):
        return {}


def _box(n, k0, eps0, nu=0.0, k_field=None, eps_field=None):
    closure = KEpsilonViscosity(NoWalls(), k0, eps0, nu, wall_values=False)
    m = lattice_model(n, [ContinuityEquation()], periodic=(True, True), turbulence=closure)
    if k_field is not None:
        x = m.state.x.to_numpy()
        closure.k.from_numpy(k_field(x).astype(np.float32))
        closure.eps.from_numpy(eps_field(x).astype(np.float32))
        closure.nu_t.from_numpy((C_MU * k_field(x) ** 2 / eps_field(x)).astype(np.float32))
    return m, closure


def test_homogeneous_decay_converges_to_the_analytic_solution_at_first_order():
    """Without mean strain, and with k and ε uniform (no net diffusion), the model reduces to
    dk/dt = −ε, dε/dt = −C_2 ε²/k, whose solution is k = k0 (1 + (C_2 − 1) ε0 t/k0)^(−n),
    ε = ε0 (1 + (C_2 − 1) ε0 t/k0)^(−n−1), n = 1/(C_2 − 1) (Pope, Turbulent Flows §10.4).
    The sinks are taken implicitly (first order), so the error at t = 2 k0/ε0 must halve
    with Δt: e(Δt) = a Δt + b Δt², and the ratio of the errors at 2Δt and Δt is
    2 + 2 (b/a) Δt. Measured 2.23 at Δt = 0.04 / 0.02 k0/ε0, so (b/a) Δt = 0.03 at the
    Δt = 0.01 / 0.005 used here: the ratio is 2 within 5 %. At Δt = 0.005 the error of k is
    below 0.5 %."""
    k0, eps0, t_end = 0.01, 0.01, 2.0
    n = 1.0 / (C_2 - 1.0)
    base = 1.0 + (C_2 - 1.0) * eps0 * t_end / k0
    k_exact, eps_exact = k0 * base ** -n, eps0 * base ** (-n - 1.0)
    errors = []
    for dt in (0.01, 0.005):
        m, closure = _box(12, k0, eps0)
        for _ in range(round(t_end / dt)):
            m.step(dt)
        k = closure.k.to_numpy()
        eps = closure.eps.to_numpy()
        assert np.ptp(k) < 1e-6 * k0  # it stays uniform
        errors.append((k.mean() / k_exact - 1.0, eps.mean() / eps_exact - 1.0))
    ratio_k = errors[0][0] / errors[1][0]
    ratio_eps = errors[0][1] / errors[1][1]
    assert ratio_k == pytest.approx(2.0, rel=0.05)
    assert ratio_eps == pytest.approx(2.0, rel=0.05)
    assert abs(errors[1][0]) < 0.005
    nut = closure.nu_t.to_numpy()
    assert np.allclose(nut, C_MU * k ** 2 / eps, rtol=1e-5)


def _diffusion_rate(closure):
    gain = closure.gain.to_numpy()
    loss = closure.loss.to_numpy()
    return gain[:, 0] - loss[:, 0] * closure.k.to_numpy()


def test_diffusion_of_k_matches_the_lattice_sum_and_the_laplacian():
    """k = k0 (1 + a sin 2πx) with ε = ε0 (k/k0)², so that ν_T = C_μ k0²/ε0 is uniform and
    the diffusivity D = ν_T/σ_k too. On the periodic lattice the pair sum is, by symmetry,
    rate_a = 2 D sin(2πx_a) k0 a Σ_b V (cos 2πx_b − 1) F(r_b) over the lattice offsets b
    (F = −x·∇W/(r² + η²), V = dx²): that brute-force sum, evaluated here with numpy, must
    match the code. The code's rate is a difference, gain − loss·k, of two float32 sums of
    about 30 terms each of size L k ≈ 0.07 (a thousand times the rate): each carries a
    round-off of about 30 · 6e-8 of it, so the match is asserted to 2e-6 of max |gain|
    (measured 2.3e-7; 2e-6 is 0.2 % of the rate's amplitude). Expanding cos, the sum is
    Λ D ∇²k (1 + O((2π h)²)), ∇²k = −4π² k0 a sin 2πx, with the lattice factor
    Λ = Σ_b V x_b² F(r_b) of this form on the square lattice (η² included): 0.963 at
    h = 1.3 dx, so the operator diffuses 3.7 % less than D on a lattice. The q²h² term is
    0.3 % at 40 across (0.951 / 0.960 / 0.962 at 20 / 40 / 80): asserted within 1 % of Λ."""
    n, k0, eps0, a = 40, 0.01, 0.01, 0.2
    m, closure = _box(n, k0, eps0, k_field=lambda x: k0 * (1 + a * np.sin(2 * np.pi * x[:, 0])),
                      eps_field=lambda x: eps0 * (1 + a * np.sin(2 * np.pi * x[:, 0])) ** 2)
    closure._diffusion()
    rate = _diffusion_rate(closure)
    x = m.state.x.to_numpy()
    d = C_MU * k0 ** 2 / eps0 / SIGMA_K
    dx, h = 1.0 / n, m.h
    g = np.arange(-6, 7) * dx
    gx, gy = np.meshgrid(g, g, indexing="ij")
    r = np.hypot(gx, gy).ravel()
    ox = gx.ravel()
    keep = (r > 0) & (r < m.kernel.support)
    dwdr = m.kernel.dwdr_numpy(r[keep])
    f = -(r[keep] * dwdr) / (r[keep] ** 2 + 0.01 * h * h)  # −x·∇W = −r W'(r)
    lattice = 2 * d * k0 * a * np.sum(dx * dx * (np.cos(2 * np.pi * ox[keep]) - 1.0) * f)
    want = lattice * np.sin(2 * np.pi * x[:, 0])
    gain = np.abs(closure.gain.to_numpy()[:, 0]).max()
    assert np.max(np.abs(rate - want)) < 2e-6 * gain
    analytic = -4 * np.pi ** 2 * d * k0 * a
    big_lambda = np.sum(dx * dx * ox[keep] ** 2 * f)
    assert big_lambda == pytest.approx(0.963, abs=0.001)
    assert lattice / analytic == pytest.approx(big_lambda, rel=0.01)


def test_diffusion_conserves_the_total_of_k():
    """The pair coefficient c_ab = 2 m_b/(ρ_a + ρ_b) (D_a + D_b) F_ab makes m_a c_ab symmetric,
    so Σ_a m_a (∇·D∇k)_a = 0 for any field: on random k and ε (ν_T varying by 100×) the sum
    vanishes to float32 round-off, 1e-5 of Σ_a m_a |rate_a|."""
    rng = np.random.default_rng(3)
    n = 24
    kr = rng.uniform(0.001, 0.02, n * n)
    er = rng.uniform(0.001, 0.05, n * n)
    m, closure = _box(n, 0.01, 0.01, k_field=lambda x: kr, eps_field=lambda x: er)
    closure._diffusion()
    rate = _diffusion_rate(closure)
    mass = m.state.m.to_numpy()
    assert abs(np.sum(mass * rate)) < 1e-5 * np.sum(mass * np.abs(rate))


def test_inflow_turbulence_of_a_stream():
    """k = 1.5 (I U)², ε = C_μ^{3/4} k^{3/2}/ℓ: at I = 0.05, U = 1, ℓ = 0.07 the hand values
    k = 3.75e-3, ε = 0.1643 · 2.296e-4/0.07 = 5.39e-4 (to 1e-3)."""
    k, eps = inflow_turbulence(0.05, 1.0, 0.07)
    assert k == pytest.approx(3.75e-3, rel=1e-12)
    assert eps == pytest.approx(5.39e-4, rel=1e-3)
    with pytest.raises(ValueError):
        inflow_turbulence(0.0, 1.0, 0.07)


def test_hydraulic_diameter_of_channel_duct_and_pipe():
    """D_h = 4A/P by hand: a 2D channel of height H (walls on two sides per unit width,
    P = 2) has 2H; a square duct of side H (A = H², P = 4H) has H; a circular pipe of radius
    r (A = πr², P = 2πr) has 2r. The inflow length is 0.07 D_h (exact to rounding)."""
    import math

    from tisph.engine.physics.k_epsilon import hydraulic_diameter, inflow_length

    assert hydraulic_diameter(0.5, None) == 1.0
    assert math.isclose(hydraulic_diameter(0.3 ** 2, 4 * 0.3), 0.3, rel_tol=1e-15)
    assert math.isclose(hydraulic_diameter(math.pi * 0.2 ** 2, 2 * math.pi * 0.2), 0.4,
                        rel_tol=1e-15)
    assert math.isclose(inflow_length(2.0), 0.14, rel_tol=1e-15)
