"""The body-force metric (``tisph/services/analysis/body_force.py``): Newton's third law against the
fluid's momentum balance, the hydrostatic force on a floor, and the wall shear of plane
Poiseuille flow at steady state."""

import math

import numpy as np
import pytest

from tests.conftest import run_scene_inline
from tisph.base.params import Param
from tisph.cases.base import Scene, as_domain
from tisph.cases.channel import Poiseuille
from tisph.engine.fields.state import FLUID, WALL
from tisph.engine.model import Model
from tisph.services import geometry as geo
from tisph.services.analysis.body_force import BodyForces, force_coefficients


class _Basin(Scene):
    """Still water of depth H over a floor, 2D or 3D: an open-top tank (floor and side walls,
    three bodies in 2D: floor, left, right) or, with ``periodic``, a layer periodic along x
    (and z) over a floor alone. Starts hydrostatic, p = ρ0 g (H − y) and ρ from the inverse
    Tait equation, with consistent masses m = ρ dx^d for fluid and wall particles alike."""

    name = "basin"
    parameters = {"resolution": Param(12, "particles over the depth", "int", min=4, max=100),
                  "periodic": Param(False, "periodic along x (no side walls)", "onoff"),
                  "dim": Param(2, "2 or 3", "int", min=2, max=3),
                  "nu": Param(0.0, "kinematic viscosity", min=0.0)}
    depth = 1.0
    width = 0.75

    @property
    def reference_velocity(self):
        return math.sqrt(2.0 * self.depth)

    def build(self):
        p = self.params
        self.dim = d = p["dim"]
        dx, h = self.spacing_and_h(self.depth, p["resolution"])
        nl = max(p["wall_layers"], math.ceil(2 * h / dx))
        self.dx, self.layers = dx, nl
        top = [self.width] * (d - 1) + [self.depth]
        water = geo.Box([0.0] * d, top)
        lay = geo.Layout(dx)
        lay.add_fluid(geo.fill(water, dx))
        if p["periodic"]:
            ends = [f"{s}{'xyz'[a]}" for a in range(d - 1) for s in "-+"]
            lay.add_walls(geo.walls_around(water, dx, nl, open=ends + [f"+{'xyz'[d - 1]}"]))
        else:
            walls = geo.tank_walls(water, dx, nl)
            up = walls.normal[:, d - 1]
            floor = up > 0.5
            lay.add_walls(geo.Walls(walls.x[floor], walls.normal[floor], walls.depth[floor]))
            side = walls.x[:, 0] > 0.5 * self.width
            for which in (~floor & ~side, ~floor & side):
                lay.add_walls(geo.Walls(walls.x[which], walls.normal[which],
                                        walls.depth[which]))
        self.layout = lay
        g = [0.0] * (d - 1) + [-1.0]
        self.g = g
        eos = self.make_eos(self.reference_velocity)
        parts = lay.particles(eos.rho0)
        x = parts["x"]
        pres = eos.rho0 * (self.depth - x[:, d - 1])  # the walls' too: Adami's extrapolation
        rho = eos.rho0 * (pres / eos.b + 1.0) ** (1.0 / eos.gamma)  # inverse of eq. 4
        parts["rho"], parts["p"], parts["m"] = rho, pres, rho * dx ** d
        self.eos = eos
        wall = self.make_wall(dx, self.reference_velocity, g)
        effects = self.fluid_effects(p["nu"], wall, g)
        lo, hi = lay.bounds()
        hi[d - 1] = self.depth + 0.5
        periodic = [p["periodic"] and a < d - 1 for a in range(d)]
        if p["periodic"]:
            lo[:d - 1], hi[:d - 1] = [0.0] * (d - 1), [self.width] * (d - 1)
        return self.spec(dx, h, as_domain(lo, hi, periodic), parts, eos, effects, wall=wall)


def _primed(scene):
    model = Model(scene.build())
    model.prime()
    return model


def test_forces_on_all_walls_balance_the_fluid_momentum():
    """Newton's third law: fluid–fluid pair forces cancel in Σ_a m_a a_a, so the forces of
    the fluid on all bodies add up to Σ_B F_B = −Σ_a m_a (a_a − g) at any state. Checked on
    a 2D tank (three bodies) stirred with random velocities, so that the viscous term
    contributes, right after ``prime`` (the accelerations and the metric see one state).
    Tolerance: both sides are float32 sums of ~10^4 pair terms, each at most ~ρ0 g dx^d
    (the pressure gradient times a particle's volume); rounding leaves ~√N ε ≈ 1e-5 of the
    weight Σ m g at worst (measured 4e-7); the tolerance is 1e-5 of the weight."""
    scene = _Basin({"resolution": 10, "nu": 0.05})
    model = Model(scene.build())
    rng = np.random.default_rng(3)
    st = model.state
    v = st.v.to_numpy()
    fl = st.kind.to_numpy() == FLUID
    v[fl] = 0.2 * rng.standard_normal((fl.sum(), 2))
    st.v.from_numpy(v)
    model.prime()
    forces = BodyForces(model, scene.layout.body).compute()
    assert set(forces) == {"pressure_gradient", "viscosity", "total"}
    assert forces["total"].shape == (3, 2)
    arr = st.to_numpy(["acc", "m", "kind"])
    fl = arr["kind"] == FLUID
    m = arr["m"][fl].astype(float)
    balance = -(m[:, None] * (arr["acc"][fl] - np.array(scene.g))).sum(axis=0)
    weight = m.sum()
    np.testing.assert_allclose(forces["total"].sum(axis=0), balance, rtol=0, atol=1e-5 * weight)
    # the viscous part is far from negligible here, and the sides push outwards
    assert np.abs(forces["viscosity"]).max() > 1e-3 * weight
    assert forces["total"][1, 0] < 0 < forces["total"][2, 0]


@pytest.mark.parametrize("dim", [2, 3])
def test_floor_carries_the_hydrostatic_pressure(dim):
    """Still water of depth H periodic along the floor: the fluid presses on the floor with
    p(0) per unit area, F_y = −ρ0 g H A (A = the floor's length or area), the fluid's weight
    per column. In SPH: the wall pressure is Adami's extrapolation of the linear hydrostatic
    field (exactly p(y_w) = ρ0 g (H − y_w): every term of its Shepard average is that value,
    up to (ρ_f/ρ0 − 1) g Δy ≲ 5e-4 ρ0 g H), and in the sum of (p_a + p_b) ∇W over the pairs
    that straddle the floor the linear part of p cancels between the pairs of each offset,
    which leaves −p(0) A λ with λ = −V Σ_d d_y ∂W/∂y(d), the lattice sum of the kernel's
    first moment (1 in the continuum; 0.974 in 2D and 0.979 in 3D for Wendland C2 at
    h = 1.3 dx), computed here by brute force over the lattice with ∂W/∂r by central
    differences of W. The masses m = ρ V leave density factors ρ_b/ρ_a − 1 =
    O((p_b − p_a)/(ρ0 c²)) ≲ 1e-3 that are odd in the pair, ≲ 1e-4 in the sum, and
    float32 sums add ~1e-6: tolerance 1e-3 of −λ ρ0 g H A (measured 1.8e-4 in 2D, 1.7e-4
    in 3D). The floor's tangential force vanishes by symmetry to float32 noise (1e-4 of it).
    (Starting hydrostatic is not the SPH equilibrium: the fluid first settles until the
    floor carries its whole weight, by the balance of the test above.)"""
    scene = _Basin({"resolution": 12, "periodic": True, "dim": dim})
    model = _primed(scene)
    f = BodyForces(model, scene.layout.body).total()
    assert f.shape == (1, dim)
    dx = scene.dx
    kernel = model.kernel
    n = int(math.ceil(kernel.support / dx)) + 1
    axis = np.arange(-n, n + 1) * dx
    d = np.stack([g.ravel() for g in np.meshgrid(*([axis] * dim), indexing="ij")], axis=1)
    r = np.linalg.norm(d, axis=1)
    d, r = d[r > 0], r[r > 0]
    eps = 1e-6 * kernel.h
    dwdr = (kernel.w_numpy(r + eps) - kernel.w_numpy(r - eps)) / (2 * eps)
    lam = -dx ** dim * np.sum(d[:, -1] * dwdr * d[:, -1] / r)
    area = scene.width ** (dim - 1)
    expected = -scene.eos.rho0 * 1.0 * scene.depth * area * lam
    assert abs(lam - 1.0) < 0.03  # 2.6 % short in 2D, 2.1 % in 3D at h = 1.3 dx
    assert f[0, -1] == pytest.approx(expected, rel=1e-3)
    assert np.all(np.abs(f[0, :-1]) < 1e-4 * abs(expected))


def test_poiseuille_wall_shear_balances_the_driving_force():
    """Plane Poiseuille flow between plates at y = 0 and 1, driven by the body force per unit
    mass F = 8 ν U: at steady state the plates hold the fluid back with −F M in total (M the
    fluid mass), F M/2 each by symmetry (τ_w = μ du/dy = ρ F/2 per plate and unit length).
    The start-up series (``cases/channel.py``) gives the total wall shear at time t as
    F M [1 − Σ_{n odd} 8/(π² n²) e^{−n² π² ν t}]; at ν t = 1 the remainder is
    8/π² e^{−π²} = 4.2e-5. By the momentum balance of the first test, what the walls carry
    beyond that is F M − Σ m dv/dt: the SPH start-up transient (decayed like the analytic
    one) and the acoustic ringing of the weakly compressible fluid, measured 1.6e-4 of F M at
    Re = 1 with 8 particles across (6e-4 with 10, 3e-4 at Re = 5); tolerance 3e-3. The two
    plates carry equal halves by the mirror symmetry of lattice and flow, to float32 noise
    (3e-7 of F M measured, 1e-4 allowed), and the drag is all viscous (the pressure's
    x-component is float32 noise: 2e-7 of F M measured, 1e-3 allowed)."""
    scene = Poiseuille({"resolution": 8, "re": 1.0})
    nu = 1.0 / scene.params["re"]
    sim, _ = run_scene_inline(scene, 1.0 / nu, callbacks=False)
    arr = sim.model.spec.particles
    x, kind = arr["x"], arr["kind"]
    body = np.where(kind == WALL, (x[:, 1] > 0.5).astype(int), -1)
    f = BodyForces(sim.model, body).compute()
    st = sim.model.state.to_numpy(["m", "kind"])
    mass = st["m"][st["kind"] == FLUID].sum()
    drive = 8.0 * nu * scene.reference_velocity * mass
    total = f["total"]
    assert total[:, 0].sum() == pytest.approx(drive, rel=3e-3)
    assert abs(total[0, 0] - total[1, 0]) < 1e-4 * drive
    assert abs(f["pressure_gradient"][:, 0].sum()) < 1e-3 * drive


def test_force_coefficients():
    """C = F/(½ ρ U² A): a force of 3 on ρ = 2, U = 1, A = 1.5 is C = 2."""
    np.testing.assert_allclose(force_coefficients([3.0, -1.5], 2.0, 1.0, 1.5), [2.0, -1.0])
    with pytest.raises(ValueError):
        force_coefficients([1.0, 0.0], 1.0, 0.0, 1.0)
