"""Geometry helpers (``tisph/services/geometry``): fills against areas and volumes, wall
layers against brute-force distances and analytic normals, the STL path and the assembled particle
arrays. Plain numpy, no Taichi."""

import math
import sys

import numpy as np
import pytest

from tisph.base.errors import UserError
from tisph.engine.fields.state import FLUID, WALL
from tisph.services import geometry as geo


def _cells_crossed(vertices: np.ndarray, dx: float) -> float:
    """An upper bound on the lattice cells a closed polyline crosses: a segment crosses at
    most |Δx|/dx + |Δy|/dx + 3 cells (one per grid line it passes, plus the ends)."""
    d = np.abs(np.diff(np.vstack([vertices, vertices[:1]]), axis=0))
    return float(np.sum(d.sum(axis=1) / dx + 3))


def _distance_to_cells(x: np.ndarray, centres: np.ndarray, dx: float) -> np.ndarray:
    """Brute force: the distance from each point to the union of the lattice cells (squares
    or cubes of side dx) around ``centres``, min over cells of |max(0, |x − c| − dx/2)|."""
    gap = np.maximum(np.abs(x[:, None, :] - centres[None, :, :]) - 0.5 * dx, 0.0)
    return np.sqrt((gap ** 2).sum(axis=2)).min(axis=1)


def _corner_count(layers: int, dim: int) -> int:
    """Nodes of one corner block (k + ½ in each of ``dim`` axes, k < layers) closer than
    ``layers`` to the corner: the wall rule 'depth < layers dx', by enumeration."""
    k = np.arange(layers) + 0.5
    g = np.meshgrid(*([k] * dim), indexing="ij")
    return int(np.sum(sum(a ** 2 for a in g) < layers ** 2))


# ------------------------------------------------------------------ fills
@pytest.mark.parametrize("dim", [2, 3])
def test_box_fill_counts(dim):
    """A box with corners on the lattice holds exactly Π L_a/dx nodes (volume/dx^d); one
    that is not holds ⌊L_a/dx⌋ or ⌈L_a/dx⌉ nodes per axis (a row of nodes at spacing dx in an
    interval of length L), and every node lies inside it."""
    dx = 0.1
    lo, hi = np.zeros(dim), np.array([1.0, 0.6, 0.8][:dim])
    x = geo.fill(geo.Box(lo, hi), dx)
    assert len(x) == round(np.prod(hi - lo) / dx ** dim)
    off = geo.Box(lo + 0.0137, hi + 0.0291)
    x = geo.fill(off, dx)
    per = (hi - lo) / dx
    assert np.prod(np.floor(per)) <= len(x) <= np.prod(np.ceil(per))
    assert np.all(off.inside(x))
    # on the lattice of tisph.cases.base.lattice: origin + (k + 1/2) dx
    np.testing.assert_allclose((x / dx - 0.5) % 1.0, 0.0, atol=1e-9)


def test_polygon_fill_matches_brute_force_and_area():
    """A non-convex polygon (an L with a notch): the filled nodes are exactly those that
    matplotlib's independent point-in-path test puts inside, and the particle area N dx²
    differs from the shoelace area only in cells the boundary crosses, by at most dx² each
    (bound: ``_cells_crossed``)."""
    from matplotlib.path import Path

    v = np.array([[0.013, 0.021], [1.507, 0.011], [1.491, 0.512], [0.733, 0.498],
                  [0.611, 0.806], [0.517, 1.203], [0.029, 1.188]])
    dx = 0.02
    poly = geo.Polygon(v)
    x = geo.fill(poly, dx)
    grid = geo.nodes(*poly.bounds(), dx)
    ref = grid[Path(v).contains_points(grid)]
    assert len(x) == len(ref)
    assert not np.setdiff1d(x.view([("a", float), ("b", float)]),
                            ref.view([("a", float), ("b", float)])).size
    assert abs(len(x) * dx ** 2 - poly.measure()) <= _cells_crossed(v, dx) * dx ** 2
    # ... and the first-order error is far smaller than that bound in practice
    assert abs(len(x) * dx ** 2 / poly.measure() - 1.0) < 0.01


def test_circle_fill_minus_obstacle():
    """A box minus a circle: N = N_box − (nodes inside the circle), and the circle's nodes
    fill πR² to within the cells its boundary crosses (a quarter arc crosses at most
    2R/dx + 3 cells); no fluid node lies in the circle."""
    dx = 0.05
    box = geo.Box([0.0, 0.0], [4.0, 2.0])
    cyl = geo.Ball([1.013, 0.987], 0.5)
    x = geo.fill(box, dx, minus=[cyl])
    inner = geo.fill(cyl, dx)
    assert len(x) == round(8.0 / dx ** 2) - len(inner)
    assert not np.any(cyl.inside(x))
    assert abs(len(inner) * dx ** 2 - math.pi * 0.25) <= 4 * (2 * 0.5 / dx + 3) * dx ** 2
    assert abs(len(inner) * dx ** 2 / (math.pi * 0.25) - 1.0) < 0.01


# ------------------------------------------------------------------ walls
@pytest.mark.parametrize("dim", [2, 3])
def test_box_walls_depth_normal_and_count(dim):
    """Walls of ``layers`` around a closed box: depth = the distance to the box, by brute
    force over its cells; x + depth·n lands on the box's surface (so n is the unit normal
    into the fluid: the face normal on a face, the diagonal to the edge or corner beyond
    it); count = the faces' slabs plus the edge and corner blocks' nodes within the depth
    rule, by enumeration (``_corner_count``)."""
    dx, layers = 0.1, 3
    hi = np.array([0.6, 0.5, 0.4][:dim])
    box = geo.Box(np.zeros(dim), hi)
    w = geo.walls_around(box, dx, layers)
    cells = geo.fill(box, dx)
    np.testing.assert_allclose(w.depth, _distance_to_cells(w.x, cells, dx), atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(w.normal, axis=1), 1.0, atol=1e-12)
    foot = w.x + w.depth[:, None] * w.normal
    assert np.all(_distance_to_cells(foot, cells, dx) < 1e-9)
    assert np.all(w.depth < layers * dx) and not np.any(box.inside(w.x))
    n = np.round(hi / dx).astype(int)
    if dim == 2:
        expected = 2 * layers * n.sum() + 4 * _corner_count(layers, 2)
    else:
        faces = 2 * layers * (n[0] * n[1] + n[1] * n[2] + n[0] * n[2])
        edges = 4 * _corner_count(layers, 2) * n.sum()
        expected = faces + edges + 8 * _corner_count(layers, 3)
    assert len(w) == expected


def test_tank_and_channel_walls():
    """Open-top tank: no wall above the box top, side-wall normals ±x, floor normals +y,
    count = floor slab + two side slabs up to the top + the two lower corner blocks.
    Channel plates: exactly 2·layers rows of n nodes, normals ±y, depths (k + ½) dx."""
    dx, nl = 0.1, 3
    box = geo.Box([0.0, 0.0], [1.0, 0.7])
    t = geo.tank_walls(box, dx, nl)
    assert np.all(t.x[:, 1] < 0.7)
    assert len(t) == nl * 10 + 2 * nl * 7 + 2 * _corner_count(nl, 2)
    side = t.x[:, 1] > 0
    np.testing.assert_allclose(np.abs(t.normal[side, 0]), 1.0)
    floor = (t.x[:, 0] > 0) & (t.x[:, 0] < 1)
    np.testing.assert_allclose(t.normal[floor], [[0.0, 1.0]] * floor.sum())
    c = geo.channel_walls(box, dx, nl)
    assert len(c) == 2 * nl * 10
    np.testing.assert_allclose(c.normal[:, 1], np.where(c.x[:, 1] < 0, 1.0, -1.0))
    np.testing.assert_allclose(c.normal[:, 0], 0.0)
    np.testing.assert_allclose(np.sort(np.unique(np.round(c.depth / dx, 9))),
                               np.arange(nl) + 0.5)
    with pytest.raises(ValueError, match="unknown face"):
        geo.walls_around(box, dx, nl, open=["+z"])
    with pytest.raises(ValueError, match="Box only"):
        geo.walls_around(geo.Ball([0, 0], 1.0), dx, nl, open=["+y"])


def test_square_corners_fill_the_frame():
    """corners="square": the whole frame of the box grown by the layers. 2D, a 6 × 5-cell
    box, 3 layers: (6 + 6)(5 + 6) − 6·5 = 102 nodes, the round rule's 2·3·(6 + 5) + 4·8 = 98
    (a 3 × 3 corner block keeps 8 nodes, (i + ½)² + (j + ½)² < 9 but for i = j = 2) plus the
    4 outermost corner nodes, whose depth is 2.5 √2 dx (> 3 dx) and normal (1, 1)/√2. 3D,
    a 6 × 5 × 4-cell box, 2 layers: 10·9·8 − 6·5·4 = 600. An open-top tank of 10 × 7 cells,
    3 layers: (10 + 6)(7 + 3) − 10·7 = 90. Other shapes or corner names are refused."""
    dx = 0.1
    box = geo.Box([0.0, 0.0], [0.6, 0.5])
    w = geo.walls_around(box, dx, 3, corners="square")
    assert len(w) == 102 and len(geo.walls_around(box, dx, 3)) == 98
    far = np.all(w.x < -0.2, axis=1)
    np.testing.assert_allclose(w.x[far], [[-0.25, -0.25]])
    np.testing.assert_allclose(w.depth[far], [2.5 * math.sqrt(2) * dx])
    np.testing.assert_allclose(w.normal[far], [[math.sqrt(0.5), math.sqrt(0.5)]])
    assert not np.any(box.inside(w.x))
    box3 = geo.Box([0.0, 0.0, 0.0], [0.6, 0.5, 0.4])
    assert len(geo.walls_around(box3, dx, 2, corners="square")) == 600
    tank = geo.tank_walls(geo.Box([0.0, 0.0], [1.0, 0.7]), dx, 3, corners="square")
    assert len(tank) == 90 and np.all(tank.x[:, 1] < 0.7)
    with pytest.raises(ValueError, match="Box only"):
        geo.walls_around(geo.Ball([0.0, 0.0], 1.0), dx, 3, corners="square")
    with pytest.raises(ValueError, match="round' or 'square"):
        geo.walls_around(box, dx, 3, corners="bevel")


def test_grid_chooses_from_the_given_nodes():
    """``grid``: the fills and walls choose from the nodes a case gives, keeping their
    floats and order. :func:`lattice` of [−0.3, 1.3)² at dx = 0.1 has 16² = 256 nodes
    (np.arange rows, within an ulp of :func:`nodes`, not equal); the unit square takes
    10² = 100 of them, the first being node (3, 3), index 3·16 + 3 = 51 of the x-major
    lattice, at (0.05, 0.05); its square frame the other 256 − 100 = 156, the first the
    lattice's first, (−0.25, −0.25). The nodes of one plate, lattice([0, −0.3], [1, 0]),
    give channel_walls that plate alone: 10 × 3 = 30 nodes, normals +y, depths (k + ½) dx."""
    dx = 0.1
    g = geo.lattice([-0.3, -0.3], [1.3, 1.3], dx)
    box = geo.Box([0.0, 0.0], [1.0, 1.0])
    x = geo.fill(box, dx, grid=g)
    assert len(g) == 256 and len(x) == 100
    assert np.array_equal(x, g[box.inside(g)]) and np.array_equal(x[0], g[51])
    np.testing.assert_allclose(x[0], [0.05, 0.05])
    w = geo.walls_around(box, dx, 3, corners="square", grid=g)
    assert len(w) == 156 and np.array_equal(w.x, g[~box.inside(g)])
    plate = geo.lattice([0.0, -0.3], [1.0, 0.0], dx)
    c = geo.channel_walls(box, dx, 3, grid=plate)
    assert len(c) == 30 and np.array_equal(c.x, plate)
    np.testing.assert_allclose(c.normal, [[0.0, 1.0]] * 30)
    np.testing.assert_allclose(np.unique(np.round(c.depth / dx, 9)), [0.5, 1.5, 2.5])
    with pytest.raises(ValueError, match="candidate nodes"):
        geo.fill(box, dx, grid=np.zeros((4, 3)))


def test_step_channel_walls():
    """A case's own shape through walls_around: the backward-facing step's fluid region
    (``cases/bfs/lattice.py``), h_s = 0.5, lattice box [−1, 1] × [0, 1], dx = 0.1, 2 layers,
    nodes from the widened box's corner (−1.2, −0.2). Walls, by rows of nodes (k + ½) dx
    from that corner: the upper plate's 2 rows over all 24 columns, 48; the floor's 2 rows
    under x > 0, 12 columns, 24; the step top's 2 rows (y = 0.45, 0.35) under x < 0, 24; the
    step face's columns x = −0.05, −0.15 below those rows, 3 rows each, 6; the corner
    block x, y < 0 within 2 dx of (0, 0): 3 of its 4 nodes (0.15√2 > 0.2), with the
    diagonal normals (1, 1)/√2 and (3, 1)/√10. No wall beyond the open ends: 105 in all."""
    from tisph.cases.bfs.lattice import StepChannel

    dx = 0.1
    ch = StepChannel(0.5, [-1.0, 0.0], [1.0, 1.0])
    w = geo.walls_around(ch, dx, 2, origin=[-1.2, -0.2])
    assert len(w) == 105
    x, y = w.x[:, 0], w.x[:, 1]
    assert np.sum(y > 1) == 48 and np.sum((y < 0) & (x > 0)) == 24
    assert np.sum((x < 0) & (y > 0.3) & (y < 0.5)) == 24
    assert np.sum((x < 0) & (y > 0) & (y < 0.3)) == 6
    corner = (x < 0) & (y < 0)
    assert np.sum(corner) == 3
    n = w.normal[corner][np.argsort(w.depth[corner])]
    np.testing.assert_allclose(n[0], [math.sqrt(0.5), math.sqrt(0.5)])
    np.testing.assert_allclose(np.sort(n[1:], axis=1), [[1, 3], [1, 3]] / np.sqrt(10.0))
    assert not np.any(ch.inside(w.x)) and np.all(w.depth < 2 * dx)
    with pytest.raises(ValueError, match="outside"):
        ch.nearest(np.array([[0.5, 0.5]]))


@pytest.mark.parametrize("dim", [2, 3])
def test_ball_obstacle_walls_are_analytic(dim):
    """A circular (spherical) obstacle: its wall nodes are exactly the nodes with
    R − layers dx < |x − c| < R (by enumeration), the normal is the radial unit vector
    (x − c)/|x − c| and the depth R − |x − c|, to rounding."""
    dx, nl, R = 0.05, 3, 0.31
    c = np.array([0.512, 0.489, 0.503][:dim])
    ball = geo.Ball(c, R)
    w = geo.walls_inside(ball, dx, nl)
    grid = geo.nodes(c - R, c + R, dx)
    r = np.linalg.norm(grid - c, axis=1)
    assert len(w) == np.sum((r < R) & (r > R - nl * dx))
    rw = np.linalg.norm(w.x - c, axis=1)
    np.testing.assert_allclose(w.normal, (w.x - c) / rw[:, None], atol=1e-12)
    np.testing.assert_allclose(w.depth, R - rw, atol=1e-12)


def test_square_obstacle_and_polygon_walls():
    """A square cylinder's walls: nodes inside it within layers dx of its edges (a hollow
    square: side² − (side − 2 layers)² cells), normals along ±x or ±y. A polygon's walls,
    as a container (outside) and as an obstacle (inside): depth against the distance to its
    boundary sampled every s = dx/400 (the sampled distance exceeds the true one by at most
    s/2), and x + depth·n on that boundary to the same s/2."""
    dx, nl = 0.05, 3
    sq = geo.Box([1.0, 0.75], [1.5, 1.25])
    w = geo.walls_inside(sq, dx, nl)
    assert len(w) == 10 ** 2 - 4 ** 2
    np.testing.assert_allclose(np.sort(np.abs(w.normal), axis=1), [[0.0, 1.0]] * len(w))
    v = np.array([[0.0, 0.0], [1.2, 0.1], [0.9, 0.8], [0.4, 0.5], [0.1, 0.9]])
    poly = geo.Polygon(v)
    pw = geo.walls_around(poly, dx, nl)
    s = dx / 400
    edges = np.vstack([v, v[:1]])
    samples = np.concatenate([
        a + np.linspace(0, 1, int(np.linalg.norm(b - a) / s) + 2)[:, None] * (b - a)
        for a, b in zip(edges[:-1], edges[1:])])

    def dist(p):
        return np.array([np.min(np.linalg.norm(samples - q, axis=1)) for q in p])

    pin = geo.walls_inside(poly, dx, nl)  # the same polygon as an obstacle
    for w, solid_inside in ((pw, False), (pin, True)):
        brute = dist(w.x)
        assert np.all(brute - w.depth >= -1e-12) and np.all(brute - w.depth <= s / 2 + 1e-12)
        assert np.all(dist(w.x + w.depth[:, None] * w.normal) <= s / 2 + 1e-12)
        assert np.all(poly.inside(w.x) == solid_inside) and np.all(w.depth < nl * dx)
    fl = geo.fill(poly, dx)
    lay = geo.Layout(dx)
    lay.add_fluid(fl)
    lay.add_walls(pw)
    lay.check()  # the fill and its walls share no node


# ------------------------------------------------------------------ meshes
def _cube(lo, hi):
    """A closed 12-triangle cube surface (outward orientation), from arrays."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    v = np.array([[lo[0] if i & 1 == 0 else hi[0], lo[1] if i & 2 == 0 else hi[1],
                   lo[2] if i & 4 == 0 else hi[2]] for i in range(8)])
    f = [[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4],
         [2, 6, 3], [3, 6, 7], [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5]]
    return v, np.array(f)


def test_mesh_cube_equals_box():
    """A lattice-aligned cube given as a triangle mesh fills and walls exactly as the Box
    does: the same nodes (count = volume/dx³), the same wall nodes, depths and normals; its
    volume by the divergence theorem is the box's. The lattice columns run through the
    diagonals of the cube's top and bottom triangles: the crossing count must see each once."""
    dx, nl = 0.1, 2
    lo, hi = [0.0, 0.0, 0.0], [0.6, 0.5, 0.4]
    mesh = geo.Mesh(*_cube(lo, hi))
    box = geo.Box(lo, hi)
    assert mesh.measure() == pytest.approx(box.measure(), rel=1e-12)
    xm, xb = geo.fill(mesh, dx), geo.fill(box, dx)
    assert len(xm) == len(xb) == 120
    np.testing.assert_allclose(np.sort(xm, axis=0), np.sort(xb, axis=0))
    wm, wb = geo.walls_around(mesh, dx, nl), geo.walls_around(box, dx, nl)
    om, ob = np.lexsort(wm.x.T), np.lexsort(wb.x.T)
    np.testing.assert_allclose(wm.x[om], wb.x[ob], atol=1e-12)
    np.testing.assert_allclose(wm.depth[om], wb.depth[ob], atol=1e-12)
    np.testing.assert_allclose(wm.normal[om], wb.normal[ob], atol=1e-12)


def test_mesh_octahedron_inside_and_depth():
    """The octahedron |x|₁ < 1 (8 triangles): inside agrees with |x|₁ < 1 at random points
    (those within 1e-6 of the surface left out), and inside a convex polytope the distance to
    the boundary is the least distance to a face plane, (1 − |x|₁)/√3: the obstacle walls'
    depths equal it to rounding."""
    v = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1.0]])
    f = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4],
                  [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])
    octa = geo.Mesh(v + 0.0123, f)
    assert octa.measure() == pytest.approx(4.0 / 3.0, rel=1e-12)
    rng = np.random.default_rng(5)
    p = rng.uniform(-1.2, 1.2, (4000, 3))
    l1 = np.abs(p).sum(axis=1)
    keep = np.abs(l1 - 1) > 1e-6
    np.testing.assert_array_equal(octa.inside(p[keep] + 0.0123), l1[keep] < 1)
    w = geo.walls_inside(octa, 0.1, 3)
    exact = (1 - np.abs(w.x - 0.0123).sum(axis=1)) / math.sqrt(3)
    np.testing.assert_allclose(w.depth, exact, atol=1e-12)
    assert len(w) > 0 and np.all(exact < 0.3)


def test_stl_file_fill():
    """A closed STL surface read through trimesh: a lattice-aligned box exported and read
    back fills with exactly volume/dx³ nodes; an open surface and a missing file are refused
    with a UserError."""
    trimesh = pytest.importorskip("trimesh")
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "box.stl"
        m = trimesh.creation.box(extents=[0.6, 0.5, 0.4])
        m.apply_translation([0.3, 0.25, 0.2])
        m.export(path)
        mesh = geo.Mesh.from_stl(path)
        assert len(geo.fill(mesh, 0.1)) == 120
        assert mesh.measure() == pytest.approx(0.12, rel=1e-6)
        opened = trimesh.Trimesh(m.vertices, m.faces[:-2])
        opened.export(Path(tmp) / "open.stl")
        with pytest.raises(UserError, match="not closed"):
            geo.Mesh.from_stl(Path(tmp) / "open.stl")
        with pytest.raises(UserError, match="not found"):
            geo.Mesh.from_stl(Path(tmp) / "none.stl")


def test_stl_without_trimesh_says_how_to_install(monkeypatch):
    """Without trimesh, reading a mesh file is a UserError that names the extra to install."""
    monkeypatch.setitem(sys.modules, "trimesh", None)  # makes ``import trimesh`` fail
    with pytest.raises(UserError, match=r"tisph\[geometry\]"):
        geo.Mesh.from_stl("anything.stl")


# ------------------------------------------------------------------ assembly
def test_layout_square_cylinder_channel():
    """A channel with a square cylinder: particle count = fluid (box area − cylinder area)/dx²
    + two plates + the hollow cylinder, body ids 0 (plates) and 1 (cylinder), −1 for fluid;
    the periodic axis' bounds are the box's; the arrays carry the lattice volume
    m = ρ0 dx² and, on request, the wall normals and depths; an overlapping group is refused."""
    dx, nl = 0.05, 3
    box = geo.Box([0.0, 0.0], [3.0, 1.0])
    cyl = geo.Box([1.0, 0.25], [1.5, 0.75])
    lay = geo.Layout(dx)
    lay.add_fluid(geo.fill(box, dx, minus=[cyl]))
    assert lay.add_walls(geo.channel_walls(box, dx, nl)) == 0
    assert lay.add_walls(geo.walls_inside(cyl, dx, nl)) == 1
    n_fluid = round((3.0 - 0.25) / dx ** 2)
    n_plates = 2 * nl * 60
    n_cyl = 10 ** 2 - 4 ** 2
    parts = lay.particles(1000.0, wall_geometry=True)
    assert len(parts["x"]) == n_fluid + n_plates + n_cyl
    assert np.sum(parts["kind"] == FLUID) == n_fluid
    assert np.sum(parts["kind"] == WALL) == n_plates + n_cyl
    np.testing.assert_array_equal(np.bincount(lay.body + 1), [n_fluid, n_plates, n_cyl])
    np.testing.assert_allclose(parts["m"], 1000.0 * dx ** 2)
    assert set(parts) >= {"x", "v", "rho", "m", "kind", "p", "wall_normal", "wall_depth"}
    lo, hi = lay.bounds()
    assert lo[0] == pytest.approx(0.0) and hi[0] == pytest.approx(3.0)
    assert lo[1] == pytest.approx(-nl * dx) and hi[1] == pytest.approx(1.0 + nl * dx)
    assert "wall_normal" not in lay.particles(1.0)
    lay.add_walls(geo.walls_inside(cyl, dx, nl), body=1)
    with pytest.raises(ValueError, match="share a lattice node"):
        lay.particles(1.0)
    with pytest.raises(ValueError, match="does not exist"):
        lay.add_walls(geo.walls_inside(cyl, dx, nl), body=5)


@pytest.mark.parametrize("dim", [2, 3])
def test_solid_obstacle_keeps_every_node(dim):
    """A square (cube) of side 0.5 at dx = 0.05 holds 10 nodes along each axis: with 3
    layers it is hollow, 10^d − 4^d nodes (the inner 4^d lie deeper than 3 dx), and
    ``solid`` keeps all 10^d, the deepest the 2^d central nodes, 4.5 dx = 0.225 from
    every face; unit normals throughout."""
    dx, nl = 0.05, 3
    cube = geo.Box([1.0] * dim, [1.5] * dim)
    assert len(geo.walls_inside(cube, dx, nl)) == 10 ** dim - 4 ** dim
    w = geo.walls_inside(cube, dx, nl, solid=True)
    assert len(w) == 10 ** dim
    assert w.depth.max() == pytest.approx(4.5 * dx)
    np.testing.assert_allclose(np.linalg.norm(w.normal, axis=1), 1.0)


def test_layout_lattice_order():
    """A square duct of side 1 and length 0.3 at dx = 0.1, periodic along x, its square
    wall frame 2 layers thick, all on one lattice of 3 × 14 × 14 nodes: 3 · 10² = 300 fluid
    and 3 (14² − 10²) = 288 wall particles, every node one or the other. In lattice order
    the particles are that lattice's nodes in its order (fluid and walls interleaved, the
    kinds where the node lies in the duct); in group order the fluid comes first."""
    dx, nl = 0.1, 2
    duct = geo.Box([0.0, 0.0, 0.0], [0.3, 1.0, 1.0])
    grid = geo.lattice([0.0, -0.2, -0.2], [0.3, 1.2, 1.2], dx)
    assert len(grid) == 588
    layouts = {}
    for order in ("lattice", "groups"):
        lay = geo.Layout(dx, order=order)
        lay.add_fluid(geo.fill(duct, dx, grid=grid))
        lay.add_walls(geo.walls_around(duct, dx, nl, open=["-x", "+x"], corners="square",
                                       grid=grid))
        layouts[order] = lay
    parts = layouts["lattice"].particles(1.0)
    np.testing.assert_array_equal(parts["x"], grid)
    np.testing.assert_array_equal(parts["kind"],
                                  np.where(duct.inside(grid), FLUID, WALL).astype(np.int32))
    np.testing.assert_array_equal(layouts["lattice"].body, np.where(duct.inside(grid), -1, 0))
    kind = layouts["groups"].kind
    assert np.all(kind[:300] == FLUID) and np.all(kind[300:] == WALL) and len(kind) == 588
    with pytest.raises(ValueError, match="order"):
        geo.Layout(dx, order="sorted")
