"""Unit tests of the physics passes against hand-computed or analytic values."""

import math

import numpy as np
import pytest
import taichi as ti

from tisph.engine.fields.state import FLUID, SPARE, WALL, ParticleState
from tisph.engine.model import Domain, Model, ModelSpec
from tisph.engine.physics.continuity import ContinuityEquation
from tisph.engine.physics.density_diffusion import DensityDiffusion
from tisph.engine.physics.eos import TaitEOS
from tisph.engine.physics.kernel import WendlandC2
from tisph.engine.physics.momentum import (
    ClearyViscosity,
    PressureGradient,
    lattice_viscosity_factor,
)
from tisph.engine.physics.turbulence import SmagorinskyViscosity
from tisph.engine.physics.wall_function import WallFunction, friction_velocity, wall_kernel_moment
from tisph.services.geometry.arrays import lattice


def lattice_model(n=30, effects=(), periodic=(False, False), v=None, rho=None, extra=None,
                  turbulence=None, eos=None, integrator="kdk"):
    dx = 1.0 / n
    x = lattice([0, 0], [1, 1], dx)
    N = len(x)
    eos = eos or TaitEOS(1.0, 10.0)
    parts = {"x": x, "v": np.zeros((N, 2)) if v is None else v(x),
             "rho": np.ones(N) if rho is None else rho(x), "m": np.full(N, dx * dx),
             "kind": np.full(N, FLUID, dtype=np.int32), "p": np.zeros(N)}
    parts.update(extra or {})
    if parts["m"] is None:  # consistent masses m = ρ dx²
        parts["m"] = parts["rho"] * dx * dx
    spec = ModelSpec(dim=2, dx=dx, h=1.3 * dx, domain=Domain([0, 0], [1, 1], list(periodic)),
                     particles=parts, eos=eos, effects=list(effects), turbulence=turbulence,
                     integrator=integrator)
    m = Model(spec)
    m.prime()
    return m


def gradient_lattice_factor(ratio=1.3):
    """λ_g = −Σ_b V_b y_b² F(r_b) on the unit lattice: the SPH gradient of a linear field
    on a square lattice is λ_g times the exact one (λ_g → 1 in the continuum limit)."""
    k = WendlandC2(2, ratio)
    g = np.arange(-4, 5, dtype=float)
    X, Y = np.meshgrid(g, g, indexing="ij")
    r = np.hypot(X, Y).ravel()
    y = Y.ravel()
    keep = r > 0
    r, y = r[keep], y[keep]
    return float(-np.sum(k.dwdr_numpy(r) / r * y * y))


LAMBDA_G = None


def lam_g():
    global LAMBDA_G
    if LAMBDA_G is None:
        LAMBDA_G = gradient_lattice_factor()
    return LAMBDA_G


def test_gradient_lattice_factor_is_close_to_one():
    assert 0.95 < lam_g() < 1.0


def interior(m, margin=3.0):
    x = m.state.x.to_numpy()
    d = margin * m.kernel.support
    return x, (x[:, 0] > d) & (x[:, 0] < 1 - d) & (x[:, 1] > d) & (x[:, 1] < 1 - d)


def test_viscosity_lattice_factor_reproduces_clearys_xi():
    """ξ = 4/λ with the lattice factor λ gives Cleary's empirical 4.963 (2D) within 1 %."""
    k = WendlandC2(2, 1.3)
    lam = lattice_viscosity_factor(k, 1.0, "cleary")
    assert abs(4.0 / lam - 4.963) / 4.963 < 0.01
    lam_m = lattice_viscosity_factor(k, 1.0, "morris")
    assert 0.95 < lam_m < 0.99
    # continuum limit: at h = 4 dx the lattice sum is within 1 % of the integral
    assert abs(lattice_viscosity_factor(WendlandC2(2, 4.0), 1.0, "cleary") - 1.0) < 0.01


def test_pressure_gradient_of_linear_field():
    """−Σ m (P_a/ρ_a² + P_b/ρ_b²) ∇W = −λ_g ∇p/ρ for p = p0 + g x (interior, 0.5 %)."""
    eos = TaitEOS(1.0, 10.0)
    g = 0.5

    def rho(x):
        p = 1.0 + g * x[:, 0]
        return (p / eos.b + 1.0) ** (1.0 / 7.0)

    m = lattice_model(40, [ContinuityEquation(), PressureGradient()], rho=rho, eos=eos,
                      extra={"m": None})
    x, sel = interior(m)
    a = m.state.acc.to_numpy()[sel]
    r = m.state.rho.to_numpy()[sel]
    assert np.max(np.abs(a[:, 0] + lam_g() * g / r)) < 0.005 * g
    assert np.max(np.abs(a[:, 1])) < 0.01 * g


@pytest.mark.parametrize("clip", [False, True])
def test_clipped_tension_leaves_a_stretched_patch_at_rest(clip):
    """A free square patch uniformly stretched to ρ = 0.99 ρ0 (no walls, no gravity). Tait's
    pressure there is P0 (0.99⁷ − 1) = −0.970 for c = 10, ρ0 = 1 (P0 = c² ρ0/7): uniform, so
    the interior feels no force, but an edge particle's pressure sum is one-sided, so the
    tension pulls the edge inwards, by an acceleration of order |P|/(ρ h). With
    ``clip_tension`` the pressure is floored at 0: a
    pressure field that is zero everywhere exerts no force, so every acceleration is 0
    exactly (any nonzero value is a leak of the tension)."""
    eos = TaitEOS(1.0, 10.0, clip_tension=clip)
    m = lattice_model(30, [ContinuityEquation(), PressureGradient()], eos=eos,
                      rho=lambda x: np.full(len(x), 0.99))
    p = m.state.p.to_numpy()
    a = m.state.acc.to_numpy()
    x = m.state.x.to_numpy()
    if clip:
        assert np.all(p == 0.0)
        assert np.max(np.abs(a)) == 0.0
    else:
        assert np.allclose(p, eos.b * (0.99 ** 7 - 1.0), rtol=1e-5)
        left = x[:, 0] < x[:, 0].min() + 1e-9   # the left edge column: pulled towards +x
        assert np.all(a[left, 0] > 0.0)
        # the one-sided sum is of order |P|/(ρ h) = 0.970/(0.99 · 1.3/30) = 22.6
        assert np.min(a[left, 0]) > 0.25 * 0.970 / (0.99 * 1.3 / 30)


def test_continuity_uniform_and_linear_velocity():
    m = lattice_model(30, [ContinuityEquation()], v=lambda x: np.tile([0.7, -0.2], (len(x), 1)))
    _, sel = interior(m, 0.0)
    assert np.max(np.abs(m.state.drho.to_numpy())) < 1e-5  # Galilean: uniform flow
    eps = 0.3
    m = lattice_model(30, [ContinuityEquation()],
                      v=lambda x: np.stack([eps * x[:, 0], np.zeros(len(x))], 1))
    _, sel = interior(m)
    d = m.state.drho.to_numpy()[sel]
    assert np.max(np.abs(d + lam_g() * eps)) < 0.002 * eps  # dρ/dt = −ρ ∇·v


@pytest.mark.parametrize("integrator", ["kdk", "verlet"])
def test_momentum_conserved_in_periodic_box(integrator):
    """Pressure + viscosity + δ-SPH are pairwise antisymmetric: total momentum stays
    constant to round-off (f32) over 200 steps of a disordered, moving box (with the
    one-sweep leapfrog too: each level is updated by sums of the same antisymmetric terms,
    Euler steps included)."""
    rng = np.random.default_rng(11)

    def vel(x):
        return rng.normal(0, 0.3, x.shape)

    eff = [ContinuityEquation(), DensityDiffusion(0.1), PressureGradient(),
           ClearyViscosity(0.01)]
    m = lattice_model(32, eff, periodic=(True, True), v=vel,
                      rho=lambda x: 1.0 + 0.005 * rng.standard_normal(len(x)),
                      integrator=integrator)
    mass = m.state.m.to_numpy()
    p0 = (mass[:, None] * m.state.v.to_numpy()).sum(0)
    scale = np.sum(mass * np.linalg.norm(m.state.v.to_numpy(), axis=1))
    for _ in range(200):
        m.step(m.dt)
        m.next_dt()
    p1 = (mass[:, None] * m.state.v.to_numpy()).sum(0)
    assert np.max(np.abs(p1 - p0)) < 2e-5 * scale
    assert np.max(np.abs(m.state.v.to_numpy())) > 0.02  # it did move


def test_smagorinsky_viscosity_of_linear_shear():
    """u = γ y: |S| = √(2 S:S) = γ, so ν_T = (C_S h)² γ (paper eq. 7), interior, times the
    lattice gradient factor λ_g (0.2 %)."""
    gamma = 2.0
    sps = SmagorinskyViscosity(0.2)
    m = lattice_model(30, [ContinuityEquation()], turbulence=sps,
                      v=lambda x: np.stack([gamma * x[:, 1], np.zeros(len(x))], 1))
    _, sel = interior(m)
    nut = m.state.eddy_viscosity.to_numpy()[sel]
    want = (0.2 * m.h) ** 2 * gamma * lam_g()
    assert np.max(np.abs(nut - want)) < 0.002 * want


def test_smagorinsky_viscosity_matches_brute_force_next_to_a_wall():
    """ν_T from the velocity gradient the density pass sums equals an O(N²) numpy sum of
    (∇v)_a = Σ_b (m_b/ρ_b)(v_b − v_a) ⊗ ∇W_ab (paper eq. 7) on a jittered, sheared flow over
    an Adami wall, whose particles lend their no-slip ghost velocity: relative error < 1e-4
    (f32 round-off) on every fluid particle, the near-wall ones included."""
    from tisph.engine.physics.walls import GeneralisedWall

    rng = np.random.default_rng(3)
    n, nl = 16, 3
    dx = 1.0 / n
    fluid = lattice([0, 0], [1, 1], dx) + rng.uniform(-0.2, 0.2, (n * n, 2)) * dx
    wall = lattice([0, -nl * dx], [1, 0], dx)
    x = np.concatenate([fluid, wall])
    N = len(x)
    kind = np.concatenate([np.full(len(fluid), FLUID), np.full(len(wall), WALL)])
    v = np.stack([np.sin(3 * x[:, 1]) + 0.3 * x[:, 0], 0.2 * np.cos(2 * x[:, 0])], 1)
    v[kind == WALL] = 0.0
    rho = 1.0 + 0.01 * rng.standard_normal(N)
    parts = {"x": x, "v": v, "rho": rho, "m": np.full(N, dx * dx), "p": np.zeros(N),
             "kind": kind.astype(np.int32)}
    sps = SmagorinskyViscosity(0.2)
    spec = ModelSpec(dim=2, dx=dx, h=1.3 * dx,
                     domain=Domain([0, -nl * dx], [1, 1.5], [True, False]), particles=parts,
                     eos=TaitEOS(1.0, 10.0), effects=[ContinuityEquation()],
                     wall=GeneralisedWall(), turbulence=sps)
    m = Model(spec)
    m.prime()  # extrapolates the ghost velocities before the density pass that uses them
    s = m.state
    xs, vs, rs = s.x.to_numpy(), s.v.to_numpy(), s.rho.to_numpy()
    ks, ms = s.kind.to_numpy(), s.m.to_numpy()
    vg = s.wall_ghost_velocity.to_numpy()
    vlend = np.where((ks == WALL)[:, None], vg, vs)
    nut = s.eddy_viscosity.to_numpy()
    h = m.h
    sigma = 7.0 / (4.0 * math.pi * h * h)
    length = 1.0
    worst = 0.0
    for i in np.flatnonzero(ks == FLUID):
        d = xs[i] - xs
        d[:, 0] -= length * np.round(d[:, 0] / length)
        r = np.hypot(d[:, 0], d[:, 1])
        q = r / h
        near = (r > 0) & (q < 2)
        dwdr = -5.0 * sigma * q[near] * (1 - q[near] / 2) ** 3 / h
        gw = (dwdr / r[near])[:, None] * d[near]
        vol = (ms / rs)[near]
        grad = np.einsum("b,bi,bj->ij", vol, vlend[near] - vs[i], gw)
        sbar = 0.5 * (grad + grad.T)
        want = (0.2 * h) ** 2 * math.sqrt(2.0 * np.sum(sbar * sbar))
        worst = max(worst, abs(nut[i] - want) / want)
    assert worst < 1e-4
    assert np.all(nut[ks == WALL] == 0.0)


@ti.kernel
def _solve(wf: ti.template(), u: ti.types.ndarray(), y: ti.types.ndarray(),
           out: ti.types.ndarray()):
    for i in range(u.shape[0]):
        out[i] = wf.solve(u[i], y[i], 0.0)


@pytest.mark.parametrize("y_plus", [2.0, 8.0, 11.0, 15.0, 30.0, 60.0, 99.0])
def test_wall_function_friction_velocity(y_plus):
    """Given V_* and y, eq. 8/9 give ū; solving back recovers V_* (Taichi and host)."""
    nu = 1.0 / 132000
    ustar = 0.04
    y = y_plus * nu / ustar
    u_plus = y_plus if y_plus < 11.6 else 2.54 * math.log(y_plus) + 5.56
    u = u_plus * ustar
    assert abs(friction_velocity(u, y, nu) - ustar) < 1e-6 * ustar
    wf = WallFunction(nu, 1.0, 3, iterations=30)
    out = np.zeros(1, dtype=np.float32)
    _solve(wf, np.array([u], np.float32), np.array([y], np.float32), out)
    assert abs(out[0] - ustar) < 2e-3 * ustar


def _wall_function_model(n: int, nl: int, nu: float, fluid_u: float, wall_u: float = 0.0):
    """A unit square of fluid at spacing 1/n over ``nl`` rows of flat wall (periodic in x),
    the fluid moving at (fluid_u, 0) and the wall sliding along itself at (wall_u, 0), with
    the wall-function term alone; primed (rates of this state)."""
    dx = 1.0 / n
    fluid = lattice([0, 0], [1, 1], dx)
    wall = lattice([0, -nl * dx], [1, 0], dx)
    x = np.concatenate([fluid, wall])
    N = len(x)
    kind = np.concatenate([np.full(len(fluid), FLUID), np.full(len(wall), WALL)])
    v = np.zeros((N, 2))
    v[: len(fluid), 0] = fluid_u
    v[len(fluid):, 0] = wall_u
    normal = np.zeros((N, 2))
    normal[len(fluid):, 1] = 1.0
    depth = np.zeros(N)
    depth[len(fluid):] = -x[len(fluid):, 1]
    parts = {"x": x, "v": v, "rho": np.ones(N), "m": np.full(N, dx * dx), "p": np.zeros(N),
             "kind": kind.astype(np.int32), "wall_normal": normal, "wall_depth": depth}
    spec = ModelSpec(dim=2, dx=dx, h=1.3 * dx,
                     domain=Domain([0, -nl * dx], [1, 1], [True, False]), particles=parts,
                     eos=TaitEOS(1.0, 10.0), effects=[WallFunction(nu, 1.0, nl, iterations=50)])
    m = Model(spec)
    m.prime()
    return m


def test_wall_function_force_integrates_to_shear_stress():
    """Σ over fluid of m_a a_a from the wall-function term = τ_w × wall length."""
    n, nl, nu = 30, 3, 1e-4
    dx = 1.0 / n
    m = _wall_function_model(n, nl, nu, fluid_u=1.0)
    k = m.state.kind.to_numpy()
    xs = m.state.x.to_numpy()
    tau = m.state.wall_shear_stress.to_numpy()
    first = (k == WALL) & (xs[:, 1] > -dx)
    tau_w = float(np.mean(tau[first]))
    want = friction_velocity(1.0, 0.5 * dx, nu) ** 2
    assert abs(tau_w - want) < 0.02 * want
    force = np.sum((m.state.m.to_numpy() * m.state.acc.to_numpy()[:, 0])[k == FLUID])
    assert abs(force + tau_w * 1.0) < 0.02 * tau_w
    assert wall_kernel_moment(m.kernel, dx, nl) > 0


def test_wall_function_term_is_zero_and_finite_without_slip():
    """Fluid at rest on a wall that moves along itself at 0.5: every fluid particle slips by
    u_t = (−0.5, 0) on the wall, so each feels the term, and τ_w from eq. 8–9 at u = 0.5 is
    positive. Fluid moving with the wall has u_t = 0: t̂ = u_t/|u_t| is undefined, the
    term is selected out (not divided by zero) and the acceleration is exactly 0, not NaN.
    The first case pushes the fluid along the wall's motion (+x): the force per unit wall
    length is τ_w (checked to 2 % as above)."""
    n, nl, nu = 20, 3, 1e-4
    dx = 1.0 / n
    forces = []
    for fluid_u in (0.0, 0.5):
        m = _wall_function_model(n, nl, nu, fluid_u=fluid_u, wall_u=0.5)
        acc = m.state.acc.to_numpy()[m.state.kind.to_numpy() == FLUID]
        assert np.all(np.isfinite(acc))
        forces.append(acc)
    at_rest, moving = forces
    assert np.any(at_rest[:, 0] != 0.0)
    tau_w = friction_velocity(0.5, 0.5 * dx, nu) ** 2
    assert abs(np.sum(dx * dx * at_rest[:, 0]) - tau_w) < 0.02 * tau_w
    assert np.all(moving == 0.0)


def test_density_diffusion_is_a_laplacian():
    """δ-SPH term for ρ = 1 + ε x² (interior of a lattice): 2 δ h c0 · ε · 2 λ_M-like factor.
    Compared with the same sum evaluated by hand in numpy (brute force), to 0.5 %, and zero
    for a linear density."""
    eps = 0.01
    dd = DensityDiffusion(0.1)
    m = lattice_model(30, [dd], rho=lambda x: 1.0 + eps * x[:, 0] ** 2,
                      extra={"m": None})
    x, sel = interior(m)
    d = m.state.drho.to_numpy()
    rho = m.state.rho.to_numpy().astype(float)
    mass = m.state.m.to_numpy().astype(float)
    k = m.kernel
    coef = 2 * 0.1 * k.h * 10.0
    for i in np.nonzero(sel)[0][:20]:
        xij = x[i] - x
        r = np.linalg.norm(xij, axis=1)
        gw = (k.dwdr_numpy(r) / np.maximum(r, 1e-12))[:, None] * xij
        want = np.sum(coef * (rho[i] - rho) * np.sum(xij * gw, 1) / (r * r + 0.01 * k.h ** 2)
                      * mass / rho)
        assert abs(d[i] - want) < 5e-3 * abs(want) + 1e-7
    assert np.all(d[sel] > 0)  # a minimum of ρ diffuses upwards everywhere: ∇²ρ = 2ε > 0
    quad = float(np.median(d[sel]))
    m = lattice_model(30, [DensityDiffusion(0.1)], rho=lambda x: 1.0 + eps * x[:, 0])
    _, sel = interior(m)
    assert np.max(np.abs(m.state.drho.to_numpy()[sel])) < 0.03 * quad  # O(ε²) residual


def test_repulsive_wall_force_by_hand():
    """Monaghan (1994) LJ force of one wall particle at distance r0/2: D (2^12 − 2^4)/r."""
    from tisph.engine.physics.walls import RepulsiveWall

    dx = 0.1
    x = np.array([[0.5, 0.5], [0.5, 0.45]])
    parts = {"x": x, "v": np.zeros((2, 2)), "rho": np.ones(2), "m": np.full(2, dx * dx),
             "kind": np.array([FLUID, WALL], np.int32), "p": np.zeros(2)}
    wall = RepulsiveWall(2.0, dx)
    spec = ModelSpec(dim=2, dx=dx, h=1.3 * dx, domain=Domain([0, 0], [1, 1], [False, False]),
                     particles=parts, eos=TaitEOS(1.0, 10.0), effects=[], wall=wall)
    m = Model(spec)
    m.prime()
    k = m.state.kind.to_numpy()
    a = m.state.acc.to_numpy()[k == FLUID][0]
    r = 0.05
    assert abs(a[1] - 2.0 * (2 ** 12 - 2 ** 4) / r) < 1e-3 * 2.0 * (2 ** 12 - 2 ** 4) / r
    assert abs(a[0]) < 1e-3


def test_generalised_wall_holds_a_hydrostatic_column():
    """Adami walls with the hydrostatic correction: next to the floor a resting column feels
    the same residual acceleration as in its interior (the lattice gradient factor, ~6 % of
    g here, measured), within 2 % of g: the wall adds little error of its own."""
    from tisph.engine.physics.momentum import BodyForce
    from tisph.engine.physics.walls import GeneralisedWall

    n, nl, g = 20, 3, 1.0
    dx = 1.0 / n
    eos = TaitEOS(1.0, 10.0)
    fluid = lattice([0, 0], [1, 1], dx)
    wall = lattice([0, -nl * dx], [1, 0], dx)
    x = np.concatenate([fluid, wall])
    N = len(x)
    kind = np.concatenate([np.full(len(fluid), FLUID), np.full(len(wall), WALL)])
    p = np.where(kind == FLUID, g * (1.0 - x[:, 1]), 0.0)
    rho = np.where(kind == FLUID, (p / eos.b + 1.0) ** (1 / 7.0), 1.0)
    parts = {"x": x, "v": np.zeros((N, 2)), "rho": rho, "m": np.full(N, dx * dx), "p": p,
             "kind": kind.astype(np.int32)}  # uniform masses, as every scene builds them
    spec = ModelSpec(dim=2, dx=dx, h=1.3 * dx,
                     domain=Domain([0, -nl * dx], [1, 1.5], [True, False]), particles=parts,
                     eos=eos, effects=[ContinuityEquation(), PressureGradient(),
                                       BodyForce([0.0, -g])],
                     wall=GeneralisedWall([0.0, -g]))
    m = Model(spec)
    m.prime()
    xs = m.state.x.to_numpy()
    k = m.state.kind.to_numpy()
    a = m.state.acc.to_numpy()
    near_floor = (k == FLUID) & (xs[:, 1] < 3 * dx)
    inner = (k == FLUID) & (xs[:, 1] > 6 * dx) & (xs[:, 1] < 0.6)
    ref = float(np.mean(a[inner, 1]))
    assert abs(ref) < 0.07 * g
    assert np.max(np.abs(a[near_floor, 1] - ref)) < 0.02 * g  # measured 1.3 %


@pytest.mark.parametrize("integrator", ["kdk", "verlet"])
def test_three_dimensional_step_conserves_momentum(integrator):
    """The same passes in 3D (dimension-generic kernels), with either integrator: a
    disordered periodic box keeps its total momentum to round-off and its density near ρ0
    over 50 steps."""
    rng = np.random.default_rng(5)
    n = 12
    dx = 1.0 / n
    x = lattice([0, 0, 0], [1, 1, 1], dx)
    N = len(x)
    parts = {"x": x, "v": rng.normal(0, 0.2, (N, 3)), "rho": np.ones(N),
             "m": np.full(N, dx ** 3), "kind": np.full(N, FLUID, dtype=np.int32),
             "p": np.zeros(N)}
    eff = [ContinuityEquation(), DensityDiffusion(0.1), PressureGradient(),
           ClearyViscosity(0.01)]
    spec = ModelSpec(dim=3, dx=dx, h=1.3 * dx, domain=Domain([0, 0, 0], [1, 1, 1], [True] * 3),
                     particles=parts, eos=TaitEOS(1.0, 10.0), effects=eff,
                     integrator=integrator)
    m = Model(spec)
    m.prime()
    mass = m.state.m.to_numpy()
    p0 = (mass[:, None] * m.state.v.to_numpy()).sum(0)
    scale = np.sum(mass * np.linalg.norm(m.state.v.to_numpy(), axis=1))
    for _ in range(50):
        m.step(m.dt)
        m.next_dt()
    p1 = (mass[:, None] * m.state.v.to_numpy()).sum(0)
    assert np.max(np.abs(p1 - p0)) < 2e-5 * scale
    assert np.max(np.abs(m.state.rho.to_numpy() - 1.0)) < 0.03


def _box_spec(rng, n=24, uniform_mass=True, masses=None):
    dx = 1.0 / n
    x = (lattice([0, 0], [1, 1], dx) + rng.uniform(-0.2, 0.2, (n * n, 2)) * dx) % 1.0
    N = len(x)
    parts = {"x": x, "v": rng.normal(0, 0.3, (N, 2)),
             "rho": 1.0 + 0.005 * rng.standard_normal(N),
             "m": np.full(N, dx * dx) if masses is None else masses(N, dx),
             "kind": np.full(N, FLUID, dtype=np.int32), "p": np.zeros(N)}
    eff = [ContinuityEquation(), DensityDiffusion(0.1), PressureGradient(),
           ClearyViscosity(0.01)]
    return ModelSpec(dim=2, dx=dx, h=1.3 * dx, domain=Domain([0, 0], [1, 1], [True, True]),
                     particles=parts, eos=TaitEOS(1.0, 10.0), effects=eff,
                     uniform_mass=uniform_mass)


@pytest.mark.parametrize("integrator", ["kdk", "verlet"])
def test_uniform_mass_constant_gives_the_rates_of_the_mass_field(integrator):
    """With every particle of one mass the pair terms take m_j as a compile-time constant
    (``ParticleState.mass``): dρ/dt and dv/dt equal those read from the mass field, up to
    f32 round-off (1e-5 of the largest rate)."""
    models = []
    for uniform in (True, False):
        spec = _box_spec(np.random.default_rng(5), uniform_mass=uniform)
        spec.integrator = integrator
        m = Model(spec)
        m.prime()
        models.append(m)
    a, b = models
    assert a.state.uniform_mass == pytest.approx(1.0 / 24 ** 2, rel=1e-6)
    assert b.state.uniform_mass is None
    for name in ("drho", "acc"):
        ra, rb = getattr(a.state, name).to_numpy(), getattr(b.state, name).to_numpy()
        assert np.max(np.abs(ra - rb)) < 1e-5 * np.max(np.abs(rb))
        assert np.max(np.abs(rb)) > 1.0  # the rates are not trivially zero


def test_uniform_mass_only_when_every_live_particle_has_it():
    """Masses that differ keep the field; a spare particle's mass does not count (it takes
    a live particle's mass when an open boundary recycles it); loading masses other than
    the compiled constant is refused."""
    rng = np.random.default_rng(2)

    def varied(N, dx):
        return dx * dx * (1.0 + 0.01 * rng.standard_normal(N))

    m = Model(_box_spec(rng, masses=varied))
    assert m.state.uniform_mass is None
    spec = _box_spec(rng)
    spec.particles["kind"][:7] = SPARE
    spec.particles["m"][:7] = 0.0
    m = Model(spec)
    assert m.state.uniform_mass == pytest.approx(1.0 / 24 ** 2, rel=1e-6)
    bad = m.state.to_numpy(["m", "kind"])
    bad["m"][10] *= 2.0
    with pytest.raises(ValueError, match="uniform mass"):
        m.state.from_numpy(bad)


@pytest.mark.parametrize("gamma", [7.0, 7.5, 1.0])
def test_tait_pressure_by_hand(gamma):
    """Paper eq. 4, P = B[(ρ/ρ0)^γ − 1] with B = c²ρ0/γ (eq. 5) computed here by hand
    (c = 10, ρ0 = 1.2), against numpy, for a whole γ (repeated multiplication) and a
    fractional one (pow): 1e-5 of B."""
    eos = TaitEOS(1.2, 10.0, gamma)
    b = 10.0 ** 2 * 1.2 / gamma
    rng = np.random.default_rng(3)
    m = lattice_model(20, [], rho=lambda x: 1.2 * (1.0 + 0.03 * rng.standard_normal(len(x))),
                      eos=eos)
    rho = m.state.rho.to_numpy().astype(float)
    want = b * ((rho / 1.2) ** gamma - 1.0)
    assert eos.integer_gamma == float(gamma).is_integer()
    assert np.max(np.abs(m.state.p.to_numpy() - want)) < 1e-5 * b


def test_cleary_viscous_term_by_hand():
    """Paper eq. 3, second bracket, summed here by hand for seven particles scattered
    within one support of each other, with random velocities and densities:

        dv_a/dt = Σ_b m_b ξ/(ρ_a ρ_b) · 4 μ_a μ_b/(μ_a + μ_b) · (v_ab · r_ab)/(r_ab² + η²) ∇_a W_ab,

    μ = ρ ν, ξ = 4 given, η² = 0.01 h², and the Wendland C2 gradient written out
    (∇_a W = r_ab/r · σ (−5 q/h)(1 − q/2)³, σ = 7/(4π h²)). The effect's accelerations
    (no pressure term in the model) agree to 1e-5 of the largest (f32)."""
    rng = np.random.default_rng(11)
    dx, nu, xi = 0.1, 0.02, 4.0
    h = 1.3 * dx
    n = 7
    x = 0.5 + rng.uniform(-0.09, 0.09, (n, 2))
    v = rng.normal(0, 1.0, (n, 2))
    rho = 1.0 + 0.02 * rng.standard_normal(n)
    m = np.full(n, dx * dx) * (1.0 + 0.1 * rng.uniform(size=n))
    parts = {"x": x, "v": v, "rho": rho, "m": m, "kind": np.full(n, FLUID, dtype=np.int32),
             "p": np.zeros(n)}
    spec = ModelSpec(dim=2, dx=dx, h=h, domain=Domain([0, 0], [1, 1], [False, False]),
                     particles=parts, eos=TaitEOS(1.0, 10.0),
                     effects=[ClearyViscosity(nu, xi=xi)], uniform_mass=False)
    model = Model(spec)
    model.prime()
    got = model.state.acc.to_numpy()
    sigma = 7.0 / (4.0 * math.pi * h * h)
    want = np.zeros((n, 2))
    for a in range(n):
        for b in range(n):
            rab = x[a] - x[b]
            r = np.linalg.norm(rab)
            q = r / h
            if a == b or q >= 2.0:
                continue
            grad = rab / r * sigma * (-5.0 * q / h) * (1.0 - q / 2.0) ** 3
            mu_a, mu_b = rho[a] * nu, rho[b] * nu
            vab = v[a] - v[b]
            want[a] += (m[b] * xi / (rho[a] * rho[b]) * 4.0 * mu_a * mu_b / (mu_a + mu_b)
                        * vab.dot(rab) / (r * r + 0.01 * h * h) * grad)
    assert np.max(np.abs(want)) > 1.0  # the term is not trivially zero
    assert np.max(np.abs(got - want)) < 1e-5 * np.max(np.abs(want))


def test_loading_an_unknown_particle_field_is_refused():
    """Arrays are loaded by field name; a name no field has (misspelt, or the field of an
    effect that is off) is refused rather than dropped, naming it."""
    m = lattice_model(8, [ContinuityEquation()])
    data = m.state.to_numpy(["x", "v"])
    data["wall_normall"] = data["v"]
    with pytest.raises(ValueError, match="no particle field named wall_normall"):
        m.state.from_numpy(data)


def test_loading_fields_round_trips_every_shape_and_type():
    """``from_numpy`` fills every named field in one kernel from packed columns: scalar,
    vector and matrix floats and scalar ints come back bit for bit (distinct random values
    in every component, so a column taken from the wrong offset or transposed shows), and an
    array of the wrong shape is refused naming the field."""
    st = ParticleState(37, 2)
    st.add("tensor", (2, 2), "test", "a matrix field")
    st.add("cell", (2,), "test", "an int vector field", dtype="int")
    rng = np.random.default_rng(7)
    data = {"x": rng.random((37, 2)), "rho": rng.random(37), "tensor": rng.random((37, 2, 2)),
            "kind": rng.integers(0, 4, 37), "pid": rng.permutation(37),
            "cell": rng.integers(-5, 5, (37, 2))}
    st.from_numpy(data)
    back = st.to_numpy(list(data))
    for k, arr in data.items():
        want = arr.astype(np.int32) if arr.dtype.kind == "i" else arr.astype(np.float32)
        assert np.array_equal(back[k], want), k
    with pytest.raises(ValueError, match="field 'rho' takes an array of shape"):
        st.from_numpy({"rho": np.zeros(36)})
