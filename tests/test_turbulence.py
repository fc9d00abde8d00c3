"""The mixing-length closure (physics/turbulence.py) and the step's wall distances
(cases/bfs/walls.py)."""

import numpy as np
import taichi as ti

from tests.test_physics import interior, lam_g, lattice_model
from tisph.cases.bfs.walls import StepWalls
from tisph.engine.physics.continuity import ContinuityEquation
from tisph.engine.physics.turbulence import ESCUDIER_LAMBDA, KAPPA, MixingLengthViscosity


@ti.data_oriented
class FloorWall:
    """One wall at y = 0 under a layer 1 thick."""

    @ti.func
    def wall_distance(self, x):
        return x[1]

    @ti.func
    def layer_thickness(self, x):
        return 1.0

    def describe(self):
        return {}


def test_mixing_length_viscosity_of_linear_shear():
    """u = γ y over a wall at y = 0: |S| = γ, so ν_T = min(κ y, λ δ)² γ (Escudier 1966,
    κ = 0.41, λ = 0.09, δ = 1), times the lattice gradient factor λ_g, on the interior
    (both the κ y part, y < 0.22, and the capped part): relative error < 0.2 % (f32 and the
    gradient's round-off, as the Smagorinsky test)."""
    gamma = 2.0
    closure = MixingLengthViscosity(FloorWall())
    m = lattice_model(30, [ContinuityEquation()], turbulence=closure,
                      v=lambda x: np.stack([gamma * x[:, 1], np.zeros(len(x))], 1))
    x, sel = interior(m, margin=1.5)
    nut = m.state.eddy_viscosity.to_numpy()[sel]
    ell = np.minimum(KAPPA * x[sel, 1], ESCUDIER_LAMBDA * 1.0)
    want = ell ** 2 * gamma * lam_g()
    assert np.any(KAPPA * x[sel, 1] < ESCUDIER_LAMBDA * 1.0)  # both branches are tested
    assert np.max(np.abs(nut - want) / want) < 0.002


def _segment_distance(p, a, b):
    ab = b - a
    t = np.clip(((p - a) @ ab) / (ab @ ab), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * ab), axis=1)


def test_step_wall_distance_is_the_nearest_wall_segment():
    """d(x) of the step channel against brute force: the least distance to the four wall
    segments (upper y = 1, step top y = h_s for x < 0, face x = 0, lower y = 0 for x ≥ 0),
    on 2,000 random fluid points: agreement to 1e-5 (f32)."""
    hs = 1.0 / 3.0
    walls = StepWalls(hs)
    rng = np.random.default_rng(5)
    p = np.column_stack([rng.uniform(-2, 4, 6000), rng.uniform(0, 1, 6000)])
    p = p[(p[:, 0] >= 0) | (p[:, 1] >= hs)][:2000]
    big = 10.0
    segs = [((-big, 1.0), (big, 1.0)), ((-big, hs), (0.0, hs)), ((0.0, 0.0), (0.0, hs)),
            ((0.0, 0.0), (big, 0.0))]
    want = np.min([_segment_distance(p, np.array(a), np.array(b)) for a, b in segs], axis=0)
    pts = ti.Vector.field(2, ti.f32, len(p))
    out = ti.field(ti.f32, len(p))
    thick = ti.field(ti.f32, len(p))
    pts.from_numpy(p.astype(np.float32))

    @ti.kernel
    def evaluate():
        for i in pts:
            out[i] = walls.wall_distance(pts[i])
            thick[i] = walls.layer_thickness(pts[i])

    evaluate()
    assert np.max(np.abs(out.to_numpy() - want)) < 1e-5
    half = np.where(p[:, 0] < 0, 0.5 * (1 - hs), 0.5)  # the local channel's half-height
    assert np.allclose(thick.to_numpy(), half)


def test_box_walls_give_the_step_distance_and_a_duct_distance_in_3d():
    """The closures' generic wall distance (``engine/physics/wall_distance.py``), from a
    scene's solid boxes, against brute force: for the step's three solid boxes (``bfs``
    ``solids()``) the least distance to the four wall segments, as the step's own walls
    above; in 3D, inside a square duct of unit side along x (solids y < 0, y > 1, z < 0,
    z > 1), d = min(y, 1 − y, z, 1 − z). Agreement to 1e-5 (f32 coordinates of order 1)."""
    from tisph.cases.bfs.scene import BackwardFacingStep
    from tisph.engine.physics.wall_distance import BoxWalls

    scene = BackwardFacingStep({})
    hs = scene.h_step
    rng = np.random.default_rng(7)
    p = np.column_stack([rng.uniform(-2, 4, 6000), rng.uniform(0, 1, 6000)])
    p = p[(p[:, 0] >= 0) | (p[:, 1] >= hs)][:2000]
    big = 10.0
    segs = [((-big, 1.0), (big, 1.0)), ((-big, hs), (0.0, hs)), ((0.0, 0.0), (0.0, hs)),
            ((0.0, 0.0), (big, 0.0))]
    want2 = np.min([_segment_distance(p, np.array(a), np.array(b)) for a, b in segs], axis=0)
    q = rng.uniform(0, 1, (2000, 3))
    want3 = np.min([q[:, 1], 1 - q[:, 1], q[:, 2], 1 - q[:, 2]], axis=0)
    big = 1e6
    duct = BoxWalls([([-big, -big, -big], [big, 0.0, big]), ([-big, 1.0, -big], [big, big, big]),
                     ([-big, -big, -big], [big, big, 0.0]), ([-big, -big, 1.0], [big, big, big])],
                    0.5)
    for walls, pts_np, want in ((BoxWalls(scene.solids(), 0.5), p, want2), (duct, q, want3)):
        assert np.max(np.abs(_distances(walls, pts_np) - want)) < 1e-5


def _distances(walls, p: np.ndarray) -> np.ndarray:
    pts = ti.Vector.field(p.shape[1], ti.f32, len(p))
    out = ti.field(ti.f32, len(p))
    pts.from_numpy(p.astype(np.float32))

    @ti.kernel
    def evaluate():
        for i in pts:
            out[i] = walls.wall_distance(pts[i])

    evaluate()
    return out.to_numpy()
