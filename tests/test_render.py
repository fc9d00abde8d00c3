"""Offscreen rendering: SPH interpolation onto pixels, colour maps, frames, the H.264 movie,
the Figure-6 panel, the HTML report, the live callbacks and ``tisph render``.

A tiny synthetic run folder (scene.json + snapshots written with write_snapshot) stands in
for a simulation, so none of these tests runs the solver."""

import json
from html.parser import HTMLParser
from pathlib import Path
from types import SimpleNamespace

import cv2
import numpy as np
import pytest

from tisph.base.errors import UserError
from tisph.engine.fields.state import FLUID, SPARE, WALL
from tisph.services.io.snapshots import write_snapshot

# its tests share a module fixture (one run): one xdist worker takes them all
pytestmark = pytest.mark.xdist_group("render")

DX = 1.0 / 24
H = 1.3 * DX
LAYERS = 3
LX = 2.0


def lattice(lo, hi, dx):
    """Cell-centred lattice points of the box lo..hi."""
    nx = int(round((hi[0] - lo[0]) / dx))
    ny = int(round((hi[1] - lo[1]) / dx))
    gx = lo[0] + (np.arange(nx) + 0.5) * dx
    gy = lo[1] + (np.arange(ny) + 0.5) * dx
    X, Y = np.meshgrid(gx, gy)
    return np.stack([X.ravel(), Y.ravel()], axis=1)


def channel_particles(t=0.0):
    """Fluid in [0, LX] x [0, 1] between 3-layer walls; u = 4y(1-y)(1 + t/10), v = 0."""
    fluid = lattice([0.0, 0.0], [LX, 1.0], DX)
    bottom = lattice([0.0, -LAYERS * DX], [LX, 0.0], DX)
    top = lattice([0.0, 1.0], [LX, 1.0 + LAYERS * DX], DX)
    x = np.concatenate([fluid, bottom, top])
    kind = np.concatenate([np.full(len(fluid), FLUID), np.full(len(bottom) + len(top), WALL)])
    n = len(x)
    v = np.zeros((n, 2))
    fl = kind == FLUID
    v[fl, 0] = 4.0 * x[fl, 1] * (1.0 - x[fl, 1]) * (1.0 + t / 10.0)
    return {"x": x, "v": v, "rho": np.ones(n), "p": np.zeros(n), "m": np.full(n, DX * DX),
            "kind": kind.astype(np.int32), "pid": np.arange(n, dtype=np.int32)}


SOLIDS = [([-1e9, -1e9], [1e9, 0.0]), ([-1e9, 1.0], [1e9, 1e9])]
LO = [0.0, -LAYERS * DX]
HI = [LX, 1.0 + LAYERS * DX]


def scene_meta(n):
    return {"scene": "channel_test", "params": {"re": 100.0}, "t_end": 3.0, "dim": 2,
            "dx": DX, "h": H, "particles": n,
            "domain": {"lo": LO, "hi": HI, "periodic": [True, False]},
            "solids": SOLIDS, "fluid_region": [[-1e9, 0.0], [1e9, 1.0]],
            "reference_velocity": 1.0, "rho0": 1.0, "c0": 10.0,
            "fields": ["x", "v", "rho", "p", "m", "kind", "pid"]}


def make_run(path: Path, times=(0.0, 1.0, 2.0, 3.0)) -> Path:
    path.mkdir(parents=True, exist_ok=True)
    n = len(channel_particles()["x"])
    (path / "scene.json").write_text(json.dumps(scene_meta(n)))
    for k, t in enumerate(times):
        write_snapshot(path / "snapshots" / f"snap_{k * 10:08d}.h5", channel_particles(t),
                       {"time": t, "step": k * 10, "scene": "channel_test",
                        "params": {"re": 100.0}})
    return path


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    return make_run(tmp_path_factory.mktemp("render") / "run")


def listing(path: Path) -> set:
    return {p.relative_to(path) for p in path.rglob("*")}


# ------------------------------------------------------------------ rasteriser
def _lattice_unit(dx=DX):
    x = lattice([0.0, 0.0], [1.0, 1.0], dx)
    return x, np.full(len(x), dx * dx), np.full(len(x), FLUID, np.int32)


def _interior(lo, hi, w, h, margin):
    """Mask of pixel centres at least ``margin`` inside the unit square."""
    xc = lo[0] + (np.arange(w) + 0.5) * (hi[0] - lo[0]) / w
    yc = hi[1] - (np.arange(h) + 0.5) * (hi[1] - lo[1]) / h
    inx = (xc > margin) & (xc < 1 - margin)
    iny = (yc > margin) & (yc < 1 - margin)
    return iny[:, None] & inx[None, :], xc, yc


@pytest.mark.parametrize("pixels_per_h", [None, 3.0])
def test_uniform_and_linear_fields(pixels_per_h):
    from tisph.services.render.rasteriser import Rasteriser

    x, vol, kind = _lattice_unit()
    lo, hi, w, h = (-0.25, -0.25), (1.25, 1.25), 150, 120
    r = Rasteriser(len(x), lo, hi, w, h, H, pixels_per_h=pixels_per_h)
    assert r.render(x, np.full(len(x), 0.7), vol, kind).value.shape == (h, w, 2)
    inside, xc, yc = _interior(lo, hi, w, h, 2 * H)
    # a uniform field is reproduced exactly by Shepard normalisation (f32 rounding)
    out = r.render(x, np.full(len(x), 0.7), vol, kind)
    assert np.all(out.fluid[inside])
    assert np.max(np.abs(out.channel(0)[inside] - 0.7)) < 1e-5
    # linear in x (and y in channel 1): away from the edges within 1e-3 (slope 2, dx 0.042)
    q = np.stack([2.0 * x[:, 0] + 1.0, -x[:, 1]], axis=1)
    out = r.render(x, q, vol, kind)
    ex = np.broadcast_to(2.0 * xc[None, :] + 1.0, (h, w))
    ey = np.broadcast_to(-yc[:, None], (h, w))
    assert np.max(np.abs(out.channel(0)[inside] - ex[inside])) < 1e-3
    assert np.max(np.abs(out.channel(1)[inside] - ey[inside])) < 1e-3
    # the full-support interior has sum V W = 1 (kernel normalisation), within 2 %
    assert np.max(np.abs(out.fluid_weight[inside] - 1.0)) < 0.02
    # more than 2h outside the particles there is no weight: empty, NaN
    far, _, _ = _interior(lo, hi, w, h, -2.2 * H)
    assert np.all(out.empty[~far]) and np.all(np.isnan(out.channel(0)[~far]))


def test_spare_particles_are_ignored_and_walls_do_not_contribute():
    from tisph.services.render.rasteriser import Rasteriser

    x, vol, kind = _lattice_unit()
    q = x[:, 0].copy()
    r = Rasteriser(len(x) + 50, (0, 0), (1, 1), 64, 64, H, pixels_per_h=None)
    ref = r.render(x, q, vol, kind).channel(0)
    xs = np.concatenate([x, np.full((50, 2), 0.5)])
    qs = np.concatenate([q, np.full(50, 1e6)])
    ks = np.concatenate([kind, np.full(50, SPARE, np.int32)])
    got = r.render(xs, qs, np.concatenate([vol, np.full(50, DX * DX)]), ks).channel(0)
    np.testing.assert_allclose(got, ref, rtol=1e-6, equal_nan=True)
    # wall particles carrying huge values in the left half change nothing on the right
    kw = kind.copy()
    kw[x[:, 0] < 0.5] = WALL
    qw = np.where(kw == WALL, 1e6, q)
    out = r.render(x, qw, vol, kw)
    right = np.arange(64) > 40
    np.testing.assert_allclose(out.channel(0)[8:-8, right], ref[8:-8, right], atol=1e-5)
    assert np.all(out.wall[:, :28]) and not np.any(out.fluid[:, :28])


def test_periodic_wrap_fills_corners():
    from tisph.services.render.rasteriser import Rasteriser

    x, vol, kind = _lattice_unit()
    r = Rasteriser(len(x), (0, 0), (1, 1), 80, 80, H, periodic=(True, True))
    out = r.render(x, np.sin(2 * np.pi * x[:, 0]), vol, kind)
    assert np.all(out.fluid)
    assert np.max(np.abs(out.fluid_weight - 1.0)) < 0.02
    xc = (np.arange(80) + 0.5) / 80
    err = out.channel(0) - np.sin(2 * np.pi * xc)[None, :]
    assert np.max(np.abs(err)) < 0.03  # the kernel's smoothing of a sine at h = 0.054


# float32 unit roundoff: the rasteriser's carried weights and sums are f32
U32 = 2.0 ** -24


def pixel_points(lo, hi, w, h, plane=None):
    """Pixel centres of a w x h view, row 0 at the top, row-major: (h * w, dim) points of
    the particles' space (on a slice, the plane's coordinate on its normal axis)."""
    xc = lo[0] + (np.arange(w) + 0.5) * (hi[0] - lo[0]) / w
    yc = hi[1] - (np.arange(h) + 0.5) * (hi[1] - lo[1]) / h
    X, Y = np.meshgrid(xc, yc)
    if plane is None:
        return np.stack([X.ravel(), Y.ravel()], axis=1)
    p = np.full((X.size, 3), float(plane.at))
    u, v = plane.axes
    p[:, u], p[:, v] = X.ravel(), Y.ravel()
    return p


def brute_sums(points, view, x, values, vol, kind, kernel, periods=None):
    """The rasteriser's sums at ``points`` by brute force over every particle in float64,
    the Shepard values, and bounds on the f32 render's rounding error of both: four arrays,
    sums and their bound (P, 4), values and their bound (P, 2).

    ``view``: the image's (lo, hi); ``periods[a]``: the period of axis a (None: bounded),
    for the minimum image. The
    bounds follow the render's arithmetic, to first order and then doubled (for the second
    order and slack). Particle b carries c_b = V_b (f, f q0, f q1, 1 - f), f = 0 for walls,
    rounded to f32 (q_b is taken as rounded to f32 here as there). Its distance r_b from
    the pixel centre p comes from f32 coordinates: x_b rounded (u |x_b| per coordinate), p
    from lo + (c + 1/2) dx or hi - (r + 1/2) dy (3 u (|p| + L), L = max |lo|, |hi|), their
    difference and norm, so that |dr| <= delta_b = sqrt(dim) u (3 (|p| + L) + |x_b|)
    + (dim + 2) u r_b (max norms). W is then
    evaluated with t = 1 - q/2 to an absolute 2u, so |dW| <= e_b = |W'| (delta_b + 4 h u)
    + 10 u W. The product W c_b adds u and the sum of the K nonzero terms (K - 1) u:

        sums:   E_j = sum_b |c_bj| (e_b + (K + 2) u W_b);
        values: a weight error moves S_k = A_k / B by sum_b dW_b c0_b (q_bk - S_k) / B (the
                Shepard normalisation cancels its common part), the arithmetic by (K + 2) u
                (sum_b W_b c0_b |q_bk| / B + |S_k|).

    Spare particles are dropped, as the render drops them.
    """
    n = len(x)
    q = np.zeros((n, 2))
    vq = np.asarray(values, dtype=np.float32).astype(np.float64).reshape(n, -1)
    q[:, :vq.shape[1]] = vq
    live = np.asarray(kind) != SPARE
    x, q = np.asarray(x, float)[live], q[live]
    vol, kind = np.asarray(vol, float)[live], np.asarray(kind)[live]
    f = (kind != WALL).astype(float)
    c = np.stack([vol * f, vol * f * q[:, 0], vol * f * q[:, 1], vol * (1 - f)], axis=1)
    dim, u, h = x.shape[1], U32, kernel.h
    big = np.abs(np.asarray(view, dtype=float)).max()
    out = [np.zeros((len(points), 4)), np.zeros((len(points), 4)),
           np.full((len(points), 2), np.nan), np.full((len(points), 2), np.nan)]
    for s in range(0, len(points), 512):
        p = points[s:s + 512]
        d = p[:, None, :] - x[None, :, :]
        for a, per in enumerate(periods or [None] * dim):
            if per:
                d[..., a] -= per * np.round(d[..., a] / per)
        r = np.linalg.norm(d, axis=-1)
        w = kernel.w_numpy(r)
        k = (w > 0).sum(axis=1, keepdims=True)
        delta = (np.sqrt(dim) * u * (3 * (np.abs(p).max(axis=1)[:, None] + big)
                                     + np.abs(x).max(axis=1)[None, :]) + (dim + 2) * u * r)
        e = np.abs(kernel.dwdr_numpy(r)) * (delta + 4 * h * u) + 10 * u * w
        sums = w @ c
        out[0][s:s + 512] = sums
        out[1][s:s + 512] = 2.0 * ((e + (k + 2) * u * w) @ np.abs(c))
        b = sums[:, :1]
        ok = b[:, 0] > 0
        sv = sums[ok, 1:3] / b[ok]
        move = np.stack([np.sum(e[ok] * c[:, 0] * np.abs(q[None, :, j] - sv[:, j:j + 1]),
                                axis=1) for j in range(2)], axis=1)
        arith = (k[ok] + 2) * u * ((w[ok] * c[:, 0]) @ np.abs(q) / b[ok] + np.abs(sv))
        out[2][s:s + 512][ok] = sv
        out[3][s:s + 512][ok] = 2.0 * (move / b[ok] + arith)
    return tuple(out)


def lattice3(n, dx):
    """Cell-centred n^3 lattice of spacing dx from the origin."""
    g = (np.arange(n) + 0.5) * dx
    X, Y, Z = np.meshgrid(g, g, g, indexing="ij")
    return np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)


@pytest.mark.parametrize("dim", [2, 3])
def test_uniform_lattice_renders_the_constant_to_rounding(dim):
    """A constant c on a lattice renders to c at every fluid pixel, to rounding only.

    Shepard normalisation divides sum_b W_b fl(V c) by sum_b W_b fl(V) with the same f32
    W_b in both (one weight per particle and pixel multiplies the carried vector), so
    whatever error the weights have cancels. What remains: c rounded to f32 (u), V c and V
    rounded (u each), the products (u each) and the two sums of K nonzero terms ((K - 1) u
    each), so |S/c - 1| <= (2K + 4) u = 2 (K + 2) u to first order, K counted per pixel by
    brute force (at most 24 in 2D and 75 in 3D at h = 1.3 dx): 3.1e-6 resp. 9.2e-6
    relative. The 3D set is sliced at z = 0.37, no lattice plane (a constant needs none).
    """
    from tisph.engine.physics.kernel import make_kernel
    from tisph.services.render.rasteriser import Rasteriser, SlicePlane

    c = 0.7
    if dim == 2:
        x, vol, kind = _lattice_unit()
        plane, dxp = None, DX
    else:
        dxp = 1.0 / 16
        x = lattice3(16, dxp)
        vol, kind = np.full(len(x), dxp ** 3), np.full(len(x), FLUID, np.int32)
        plane = SlicePlane(axis=2, at=0.37)
    h = 1.3 * dxp
    lo, hi, w, ht = (-0.2, -0.1), (1.2, 1.1), 56, 48
    r = Rasteriser(len(x), lo, hi, w, ht, h, pixels_per_h=None, plane=plane)
    out = r.render(x, np.full(len(x), c), vol, kind)
    kern = make_kernel("wendland", dim, h)
    pts = pixel_points(lo, hi, w, ht, plane)
    k = np.concatenate([(kern.w_numpy(np.linalg.norm(pts[s:s + 512, None] - x[None], axis=-1))
                         > 0).sum(axis=1) for s in range(0, len(pts), 512)]).reshape(ht, w)
    fl = out.fluid
    assert fl.sum() > 0.5 * w * ht  # the lattice fills most of the view
    err = np.abs(out.channel(0)[fl] - c)
    assert np.all(err <= 2 * (k[fl] + 2) * U32 * c), (err.max(), k.max())


def test_linear_field_on_a_lattice_is_exact_at_its_symmetry_points():
    """u = a . x on a lattice renders as a . p at pixel centres p on lattice points and
    midpoints, away from the edges, to rounding only.

    S(p) - a.p = a . sum_b W_b V (x_b - p) / sum_b W_b V, and the lattice's mirror images
    through a lattice point or a midpoint (per axis) pair each x_b - p with its negative at
    the same |x_b - p| once the support (2.6 dx) lies inside the lattice: the first moment
    vanishes in exact arithmetic. The view's pixels are dx/2 wide with centres at multiples
    of dx/2, exactly those points. The tolerance is the f32 rounding bound of
    :func:`brute_sums` for the values (2e-6 to 1e-5 here, for |u| <= 1.2); off these
    points the first moment alone makes errors of ~3e-4 (checked below: more than 10 times
    the tolerance), so the test tells an exact interpolant from a merely close one.
    """
    from tisph.engine.physics.kernel import make_kernel
    from tisph.services.render.rasteriser import Rasteriser

    x, vol, kind = _lattice_unit()
    a = np.array([1.5, -0.8])
    q = x @ a
    n = int(round(1 / DX))
    lo, hi, w = (-DX / 4, -DX / 4), (1 + DX / 4, 1 + DX / 4), 2 * n + 1
    r = Rasteriser(len(x), lo, hi, w, w, H, pixels_per_h=None)
    got = r.render(x, q, vol, kind).channel(0).ravel()
    pts = pixel_points(lo, hi, w, w)
    inner = np.all((pts > 2 * H + DX) & (pts < 1 - 2 * H - DX), axis=1)
    kern = make_kernel("wendland", 2, H)
    _, _, _, tol = brute_sums(pts[inner], (lo, hi), x, q, vol, kind, kern)
    tol = tol[:, 0]
    err = np.abs(got[inner] - pts[inner] @ a)
    assert inner.sum() > 400 and np.all(err <= tol), (err.max(), np.nanmax(tol))
    # a view shifted by a third of a pixel has centres off the symmetry points
    shift = DX / 6
    r2 = Rasteriser(len(x), (lo[0] + shift, lo[1]), (hi[0] + shift, hi[1]), w, w, H,
                    pixels_per_h=None)
    off = r2.render(x, q, vol, kind).channel(0).ravel()
    err2 = np.abs(off[inner] - (pts[inner] + [shift, 0]) @ a)
    assert err2.max() > 10 * np.nanmax(tol)


def test_3d_slice_of_a_linear_field_gives_the_plane_coordinate():
    """u = z on a 3D lattice, sliced at z0 = 0.5 (midway between lattice planes), renders as
    z0 at every pixel whose support stays inside the lattice, to rounding only.

    The mirror z -> 2 z0 - z maps the lattice to itself and keeps |p - x_b| for every pixel
    centre p of the plane, so sum_b W_b V (z_b - z0) = 0: the Shepard value is exactly z0
    wherever the plane's support ball lies in the lattice, with no symmetry in x or y needed.
    Tolerance: the f32 rounding bound of :func:`brute_sums` (~1e-5 here). Slicing at
    z0 + dx/4 instead, which is no mirror plane, misses z0 + dx/4 by ~3e-4, which must be
    more than 10 times the tolerance.
    """
    from tisph.engine.physics.kernel import make_kernel
    from tisph.services.render.rasteriser import Rasteriser, SlicePlane

    dxp = 1.0 / 16
    h = 1.3 * dxp
    x = lattice3(16, dxp)
    vol, kind = np.full(len(x), dxp ** 3), np.full(len(x), FLUID, np.int32)
    lo, hi, w = (0.0, 0.0), (1.0, 1.0), 40
    kern = make_kernel("wendland", 3, h)
    errs = []
    for z0 in (0.5, 0.5 + dxp / 4):
        plane = SlicePlane(axis=2, at=z0)
        r = Rasteriser(len(x), lo, hi, w, w, h, pixels_per_h=None, plane=plane)
        got = r.render(x, x[:, 2], vol, kind).channel(0).ravel()
        pts = pixel_points(lo, hi, w, w, plane)
        inner = np.all((pts[:, :2] > 2 * h) & (pts[:, :2] < 1 - 2 * h), axis=1)
        tol = brute_sums(pts[inner], (lo, hi), x, x[:, 2], vol, kind, kern)[3][:, 0]
        errs.append((np.abs(got[inner] - z0), tol))
    (err, tol), (err_off, _) = errs
    assert np.all(err <= tol), (err.max(), np.nanmax(tol))
    assert err_off.max() > 10 * np.nanmax(tol)


def _random_set(n, dim, rng):
    """n random particles in the unit box: values in [-1, 1]^2, volumes 1/n within 50 %,
    15 % walls and 5 % spare (the spare ones carrying huge values, which must not show)."""
    x = rng.uniform(0.0, 1.0, (n, dim))
    q = rng.uniform(-1.0, 1.0, (n, 2))
    vol = rng.uniform(0.5, 1.5, n) / n
    kind = np.where(rng.uniform(size=n) < 0.15, WALL, FLUID).astype(np.int32)
    spare = rng.uniform(size=n) < 0.05
    kind[spare] = SPARE
    q[spare] = 1e6
    return x, q, vol, kind


@pytest.mark.parametrize("kernel,periodic", [("wendland", (False, False)),
                                             ("cubic", (True, True))])
def test_2d_sums_match_brute_force(kernel, periodic):
    """The four sums and both Shepard channels of a random 2D set (walls, spare particles,
    unequal volumes) equal a float64 brute-force sum over all particles, per pixel within the
    f32 rounding bound of :func:`brute_sums` (first order, doubled).

    This is the old renderer's picture as well: it summed the same Wendland kernel (same
    normalisation 7/(4 pi h^2), support 2h) over the same particles, and against this
    reference on a 3000-particle set of this kind its errors were those of the new one
    (sums within 1.4e-5 of the pixel's weight, channels within 9e-6); new and old channels
    differ there by at most 6.4e-6 of max |q|. The view reaches beyond the particles in the
    bounded case (empty and partly covered pixels) and wraps both axes in the periodic one,
    with the cubic spline there (the kernel is the engine's, whichever is named).
    """
    from tisph.engine.physics.kernel import make_kernel
    from tisph.services.render.rasteriser import Rasteriser

    rng = np.random.default_rng(11)
    n = 1500
    x, q, vol, kind = _random_set(n, 2, rng)
    h = 1.3 / np.sqrt(n)
    if periodic[0]:
        lo, hi, periods = (0.0, 0.0), (1.0, 1.0), [1.0, 1.0]
    else:
        lo, hi, periods = (-0.1, -0.05), (1.1, 1.05), None
    w, ht = 72, 60
    r = Rasteriser(n, lo, hi, w, ht, h, periodic=periodic, pixels_per_h=None, kernel=kernel)
    assert r.periodic == list(periodic)
    got = r.evaluate(x, q, vol, kind).reshape(-1, 4)
    sums, bound, value, tol = brute_sums(pixel_points(lo, hi, w, ht), (lo, hi), x, q, vol,
                                         kind, make_kernel(kernel, 2, h), periods)
    assert np.all(np.abs(got - sums) <= bound)
    raster = r.render(x, q, vol, kind)
    fl = raster.fluid.ravel()
    assert fl.sum() > 0.5 * w * ht
    err = np.abs(raster.value.reshape(-1, 2)[fl] - value[fl])
    assert np.all(err <= tol[fl]), (err.max(), tol[fl].max())


@pytest.mark.parametrize("axis", [0, 1])
def test_3d_slice_matches_brute_force(axis):
    """A slice x[axis] = 0.93 through a random 3D set equals the float64 brute-force sums
    over all particles in 3D at the plane's pixel points, per pixel within the rounding
    bound of :func:`brute_sums`.

    The normal axis is periodic with period 1 (``SlicePlane.period``), so particles near
    x[axis] = 0 reach the plane through the minimum image (0.93 is within the support,
    0.16, of 1); the image's first axis is periodic and its second bounded. An x-slice draws
    (y, z), a y-slice (x, z): a mix-up of the axes would fail the comparison.
    """
    from tisph.engine.physics.kernel import make_kernel
    from tisph.services.render.rasteriser import Rasteriser, SlicePlane

    rng = np.random.default_rng(5 + axis)
    n = 4000
    x, q, vol, kind = _random_set(n, 3, rng)
    h = 1.3 * n ** (-1 / 3)
    plane = SlicePlane(axis=axis, at=0.93, period=(0.0, 1.0))
    lo, hi, w, ht = (0.0, -0.05), (1.0, 1.05), 44, 40
    r = Rasteriser(n, lo, hi, w, ht, h, periodic=(True, False), pixels_per_h=None,
                   plane=plane)
    got = r.evaluate(x, q, vol, kind).reshape(-1, 4)
    periods = [None] * 3
    periods[axis], periods[plane.axes[0]] = 1.0, 1.0
    sums, bound, _, _ = brute_sums(pixel_points(lo, hi, w, ht, plane), (lo, hi), x, q,
                                   vol, kind, make_kernel("wendland", 3, h), periods)
    assert np.all(np.abs(got - sums) <= bound)
    assert np.count_nonzero(sums[:, 0] > 0.3) > 0.5 * w * ht


def test_serial_and_parallel_binning_render_the_same_bits():
    """Both counting sorts of the engine's cell grid leave every cell in ascending particle
    order (the parallel one by its in-cell sort), so the sums run in the same order and the
    pictures agree bit for bit, not merely to rounding."""
    from tisph.services.render.rasteriser import Rasteriser

    rng = np.random.default_rng(3)
    x, q, vol, kind = _random_set(2000, 2, rng)
    h = 1.3 / np.sqrt(2000)
    outs = [Rasteriser(2100, (0, 0), (1, 1), 64, 64, h, periodic=(True, False),
                       pixels_per_h=None, binning=b).evaluate(x, q, vol, kind)
            for b in ("serial", "parallel")]
    assert np.array_equal(outs[0], outs[1])


def test_slice_solid_mask_and_shapes_are_checked():
    """On a slice the solids are 3D boxes: one the plane crosses masks its cross-section in
    the image's axes, one it misses masks nothing; a 3D rasteriser refuses 2D positions."""
    from tisph.services.render.rasteriser import Rasteriser, SlicePlane, solid_mask

    plane = SlicePlane(axis=1, at=0.5)  # the image is (x, z)
    boxes = [([0.0, 0.4, 0.0], [0.5, 0.6, 0.25]), ([0.5, 0.7, 0.5], [1.0, 0.9, 1.0])]
    m = solid_mask(boxes, (0, 0), (1, 1), 4, 4, plane)
    expect = np.zeros((4, 4), bool)
    expect[3, :2] = True  # x < 0.5, z < 0.25: the bottom row's left half
    assert np.array_equal(m, expect)
    r = Rasteriser(10, (0, 0), (1, 1), 8, 8, 0.1, plane=plane)
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        r.render(np.zeros((10, 2)), np.zeros(10), np.ones(10), np.zeros(10, np.int32))
    with pytest.raises(ValueError, match="slice axis"):
        SlicePlane(axis=3)


def test_vorticity_of_solid_body_rotation():
    from tisph.services.render.context import SceneInfo
    from tisph.services.render.pipeline import FieldRenderer

    x, vol, kind = _lattice_unit()
    om = 1.5
    v = np.stack([-om * (x[:, 1] - 0.5), om * (x[:, 0] - 0.5)], axis=1)
    info = SceneInfo("rot", {}, (0, 0), (1, 1), (False, False), H, DX)
    fr = FieldRenderer(info, "vorticity", max_particles=len(x), size=(120, 120))
    arrays = {"x": x, "v": v, "rho": np.ones(len(x)), "m": vol, "kind": kind}
    ras = fr.raster(arrays)
    inside, _, _ = _interior((0, 0), (1, 1), 120, 120, 2.5 * H)
    assert np.max(np.abs(ras.channel(0)[inside] - 2 * om)) < 0.05


def test_solids_and_walls_are_grey_and_sizes_are_as_asked(run_dir):
    from tisph.services.render import colormaps
    from tisph.services.render.context import SceneInfo
    from tisph.services.render.pipeline import FieldRenderer

    info = SceneInfo.from_json(json.loads((run_dir / "scene.json").read_text()))
    arrays = channel_particles(1.0)
    fr = FieldRenderer(info, "speed", max_particles=len(arrays["x"]), size=(333, 77))
    rgb = fr.field_rgb(arrays)
    assert rgb.shape == (77, 333, 3) and rgb.dtype == np.uint8
    yc = HI[1] - (np.arange(77) + 0.5) * (HI[1] - LO[1]) / 77
    grey = np.all(rgb == np.array(colormaps.SOLID_GREY, np.uint8), axis=2)
    assert np.all(grey[(yc < 0) | (yc > 1)])
    assert not np.any(grey[(yc > 2 * H) & (yc < 1 - 2 * H)])
    frame = fr.frame(arrays, 1.0)
    assert frame.dtype == np.uint8 and frame.shape[0] % 2 == 0 and frame.shape[1] % 2 == 0
    assert frame.shape[1] >= 333 and frame.shape[0] > 77


def test_default_size_and_size_parsing():
    from tisph.services.render.pipeline import default_size, parse_size

    assert default_size((0, 0), (12, 1.3)) == (960, 104)
    w, h = default_size((0, 0), (1, 1))
    assert h == 720 and w == 720
    assert parse_size("640x100") == (640, 100)
    for bad in ("640", "axb", "0x10", "640x100x3"):
        with pytest.raises(UserError):
            parse_size(bad)


def test_colormap_limits_and_background():
    from tisph.services.render import colormaps

    for name in ("viridis", "coolwarm"):
        t = colormaps.get(name)
        assert t.shape == (256, 3) and t.dtype == np.uint8
    img = np.array([[np.nan, 0.0, 1.0, -5.0, 5.0, 0.5]])
    rgb = colormaps.apply(img, 0.0, 1.0, "viridis")
    t = colormaps.get("viridis")
    assert tuple(rgb[0, 0]) == colormaps.BACKGROUND
    assert np.array_equal(rgb[0, 1], t[0]) and np.array_equal(rgb[0, 2], t[255])
    assert np.array_equal(rgb[0, 3], t[0]) and np.array_equal(rgb[0, 4], t[255])
    assert np.array_equal(rgb[0, 5], t[128])


def test_colour_bar_ticks_are_round_and_span_the_limits():
    from tisph.services.render.frame import colour_bar, format_tick, nice_ticks

    assert nice_ticks(0.0, 1.5) == [0.0, 0.5, 1.0, 1.5]
    assert nice_ticks(-10.0, 10.0) == [-10.0, -5.0, 0.0, 5.0, 10.0]
    assert nice_ticks(-0.5, 4.5) == [0.0, 1.0, 2.0, 3.0, 4.0]  # the kinds
    assert [format_tick(t) for t in nice_ticks(-0.02, 0.02)] == ["-0.02", "-0.01", "0",
                                                                  "0.01", "0.02"]
    bar = colour_bar(500, "viridis", 0.0, 1.5, "speed |u|/U")
    assert bar.shape == (52, 500, 3) and bar.dtype == np.uint8


def test_quantities_scales_and_eddy_viscosity():
    from tisph.services.render import quantities
    from tisph.services.render.context import SceneInfo

    info = SceneInfo("s", {"re": 100.0}, (0, 0), (1, 1), (False, False), H, DX,
                     reference_velocity=2.0, rho0=1000.0)
    a = {"x": np.zeros((2, 2)), "v": np.array([[2.0, 0.0], [0.0, -1.0]]),
         "rho": np.array([1000.0, 1010.0]), "p": np.array([4000.0, 0.0]),
         "kind": np.zeros(2, np.int32), "eddy_viscosity": np.array([0.02, 0.0])}
    g = lambda n: quantities.particle_values(quantities.get(n), a, info)
    np.testing.assert_allclose(g("speed"), [1.0, 0.5])
    np.testing.assert_allclose(g("u"), [1.0, 0.0])
    np.testing.assert_allclose(g("v"), [0.0, -0.5])
    np.testing.assert_allclose(g("pressure"), [1.0, 0.0])
    np.testing.assert_allclose(g("density"), [0.0, 0.01])
    np.testing.assert_allclose(g("eddy_viscosity_ratio"), [2.0, 0.0])
    del a["eddy_viscosity"]
    with pytest.raises(UserError, match="eddy_viscosity.*sps"):
        g("eddy_viscosity_ratio")
    with pytest.raises(UserError, match="unknown field"):
        quantities.get("nope")
    for q in quantities.QUANTITIES.values():
        assert q.limits[1] > q.limits[0] and q.label


# ------------------------------------------------------------------ movie, PNG, panel
def test_movie_reads_back_with_frame_count_and_size(tmp_path):
    from tisph.services.render.movie import MovieWriter

    path = tmp_path / "m.mp4"
    with MovieWriter(path, fps=10) as mw:
        for k in range(7):
            img = np.full((63, 101, 3), 30 * k, np.uint8)  # odd: padded to 102 x 64
            img[:, : 10 + 10 * k] = (250, 20, 20)
            mw.write(img)
            assert not path.exists()  # written under a temporary name until closed
    assert path.exists() and not list(tmp_path.glob(".m.mp4.tmp*"))
    cap = cv2.VideoCapture(str(path))
    assert cap.isOpened()
    fourcc = int(cap.get(cv2.CAP_PROP_FOURCC))
    codec = "".join(chr((fourcc >> (8 * i)) & 0xFF) for i in range(4)).lower()
    assert codec in ("avc1", "h264")
    frames = []
    while True:
        ok, f = cap.read()
        if not ok:
            break
        frames.append(f)
    cap.release()
    assert len(frames) == 7
    assert frames[0].shape == (64, 102, 3)
    # colour survives encoding: the red bar of the last frame (BGR in OpenCV)
    assert frames[-1][30, 40, 2] > 200 and frames[-1][30, 40, 0] < 60


def test_movie_abort_leaves_nothing(tmp_path):
    from tisph.services.render.movie import MovieWriter

    with pytest.raises(RuntimeError):
        with MovieWriter(tmp_path / "a.mp4") as mw:
            mw.write(np.zeros((16, 16, 3), np.uint8))
            raise RuntimeError("stop")
    assert list(tmp_path.iterdir()) == []


def test_png_round_trip(tmp_path):
    from tisph.services.render.movie import write_png

    img = np.zeros((20, 30, 3), np.uint8)
    img[..., 0] = 255
    write_png(tmp_path / "a.png", img)
    back = cv2.imread(str(tmp_path / "a.png"))
    assert back.shape == (20, 30, 3) and back[0, 0, 2] == 255 and back[0, 0, 0] == 0
    assert [p.name for p in tmp_path.iterdir()] == ["a.png"]


def test_panel_has_one_labelled_tile_per_snapshot():
    from tisph.services.render.panel import compose_panel, panel_layout, panel_times

    tiles = [(8.0 * (k + 1), np.full((40, 200, 3), 40 * k, np.uint8)) for k in range(5)]
    img, boxes = compose_panel(tiles, cmap="viridis", vmin=0, vmax=1, label="speed",
                               title="bfs")
    assert len(boxes) == 5
    rows = panel_layout(5, 40)
    assert [b[0] for b in boxes] == rows
    assert img.shape[0] == rows[-1] + 40 + 4 + 52 and img.shape[1] == 200 + 96
    for (r, c, th, tw), (_, tile) in zip(boxes, tiles):
        assert np.array_equal(img[r:r + th, c:c + tw], tile)
        label = img[r:r + th, :c]
        assert np.any(label < 128)  # the time label is drawn beside each tile
    assert panel_times([0, 4, 8, 12, 16, 20, 24, 28, 32], 8.0, 32.0) == [2, 4, 6, 8]
    assert panel_times([0, 1, 2, 3], 8.0, 3.0) == [1, 2, 3]  # too short: t_end/5 steps


# ------------------------------------------------------------------ live callbacks
class FakeModel:
    """Just enough of tisph.engine.model.Model for Simulation.run and the render callbacks: a
    real ParticleState whose channel flow speeds up with time."""

    def __init__(self):
        from tisph.engine.fields.state import ParticleState

        self.arrays = channel_particles(0.0)
        n = len(self.arrays["x"])
        self.dim = 2
        self.state = ParticleState(n, 2)
        self.state.from_numpy(self.arrays)
        self.h, self.dx = H, DX
        self.spec = SimpleNamespace(domain=SimpleNamespace(lo=LO, hi=HI,
                                                           periodic=[True, False]))
        self.eos = SimpleNamespace(rho0=1.0)
        self.primed = False
        self.dt = 0.05
        self.t = 0.0

    def prime(self):
        self.primed = True

    def step(self, dt):
        self.t += dt
        self.state.v.from_numpy(channel_particles(self.t)["v"].astype(np.float32))

    def next_dt(self):
        pass


def fake_scene():
    """A Scene with the channel's solids and the interface's defaults otherwise."""
    from tisph.base.params import Param
    from tisph.cases.base import Scene

    class ChannelTest(Scene):
        name = "channel_test"
        parameters = {"re": Param(100.0, "Reynolds number")}
        reference_velocity = 1.0
        panel_interval = None

        def solids(self):
            return SOLIDS

        def build(self):
            raise NotImplementedError("the renderer's tests build no model of this scene")

    return ChannelTest()


@pytest.fixture(scope="module")
def live_run(tmp_path_factory):
    from tisph.app.runner import RunOptions
    from tisph.engine.simulation import Simulation
    from tisph.services.render.live import render_callbacks

    run = tmp_path_factory.mktemp("live")
    sim = Simulation(FakeModel(), 1.0)
    cbs = render_callbacks(sim, fake_scene(), run, RunOptions(fps=10), 1.0)
    for cb in cbs:
        sim.add_callback(cb)
    sim.run()
    return run, sim


def test_live_callbacks_write_movie_frames_final_and_panel(live_run):
    from tisph.services.render.panel import panel_layout

    run, sim = live_run
    stats = json.loads((run / "render.json").read_text())
    assert stats["disabled"] is None
    # frame_every defaults to t_end/120 < dt: every step plus t = 0
    cap = cv2.VideoCapture(str(run / "movie.mp4"))
    n = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
    ok, f = cap.read()
    cap.release()
    assert ok and n == sim.iteration + 1 == stats["movie_frames"]
    # ten PNG intervals over the run, numbered by interval, plus t = 0
    pngs = sorted(p.name for p in (run / "frames").glob("*.png"))
    assert pngs == [f"frame_{k:05d}.png" for k in range(11)]
    final = cv2.imread(str(run / "final.png"))
    assert final is not None and final.shape == f.shape[:2] + (3,)
    # the panel: t_end/5 intervals (the scene has none) give 5 tiles
    panel = cv2.imread(str(run / "figure6.png"))
    th = min(stats["size"][1], 300)  # tiles taller than 300 px are shrunk
    assert stats["panel_tiles"] == 5
    assert panel.shape[0] == panel_layout(5, th)[-1] + th + 4 + 52
    assert not list(run.rglob(".*tmp*"))


def test_live_unknown_field_is_a_user_error(tmp_path):
    from tisph.app.runner import RunOptions
    from tisph.engine.simulation import Simulation
    from tisph.services.render.live import render_callbacks

    sim = Simulation(FakeModel(), 1.0)
    with pytest.raises(UserError, match="unknown field"):
        render_callbacks(sim, fake_scene(), tmp_path, RunOptions(render_field="bogus"), 1.0)
    with pytest.raises(UserError, match="sps"):
        render_callbacks(sim, fake_scene(), tmp_path,
                         RunOptions(render_field="eddy_viscosity_ratio"), 1.0)
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------ report
VOID = {"meta", "img", "br", "hr", "link", "input", "source", "col", "area", "base", "wbr",
        "embed", "track", "param"}


class _Checker(HTMLParser):
    def __init__(self):
        super().__init__()
        self.stack, self.refs, self.errors, self.doctype = [], [], [], False

    def handle_decl(self, decl):
        self.doctype = decl.lower() == "doctype html"

    def handle_starttag(self, tag, attrs):
        for k, v in attrs:
            if k in ("src", "href"):
                self.refs.append(v)
        if tag not in VOID:
            self.stack.append(tag)

    def handle_endtag(self, tag):
        if tag in VOID:
            return
        if not self.stack or self.stack[-1] != tag:
            self.errors.append(f"</{tag}> closes {self.stack[-1:] or 'nothing'}")
        else:
            self.stack.pop()


def test_report_is_valid_html_with_existing_links(live_run):
    from urllib.parse import unquote

    from tisph.services.render.movie import write_png
    from tisph.services.render.report import write_report

    run, sim = live_run
    write_png(run / "streamlines.png", np.zeros((10, 10, 3), np.uint8))
    summary = {"scene": "channel_test", "complete": True, "particles": 1404, "steps": 20,
               "sim_time": 1.0, "wall_seconds": 0.5, "particle_steps_per_second": 56160.0,
               "arch": "cpu", "precision": "f32", "metrics": {"l2_error": 0.01, "hist": [1]},
               "metrics_doc": {"l2_error": "RMS <error>"}}
    (run / "summary.json").write_text(json.dumps(summary))
    path = write_report(run)
    text = path.read_text()
    p = _Checker()
    p.feed(text)
    p.close()
    assert p.doctype and not p.errors and p.stack == []
    assert p.refs and all((run / unquote(r)).is_file() for r in p.refs)
    for must in ("movie.mp4", "figure6.png", "final.png", "streamlines.png",
                 "frames/frame_00000.png"):
        assert must in p.refs
    assert "<video controls" in text and "l2_error" in text and "&lt;error&gt;" in text
    assert "56160" in text and "particle-steps/s" in text


# ------------------------------------------------------------------ tisph render
def test_render_main_png_movie_panel(run_dir, tmp_path):
    from tisph.app.render_command import render_main

    out = tmp_path / "out"
    assert render_main([str(run_dir), "--movie", "--panel", "--out", str(out),
                        "--size", "480x300", "--cmap", "magma"]) == 0
    img = cv2.imread(str(out / "render_speed.png"))
    assert img is not None and img.shape[1] == 480
    cap = cv2.VideoCapture(str(out / "render_speed.mp4"))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 4
    cap.release()
    assert cv2.imread(str(out / "panel_speed.png")) is not None
    assert render_main([str(run_dir), "--field", "vorticity", "--out", str(out)]) == 0
    assert (out / "render_vorticity.png").is_file()


def _corrupt_run(tmp_path):
    run = make_run(tmp_path / "corrupt", times=(0.0, 1.0))
    snap = sorted((run / "snapshots").glob("*.h5"))[-1]
    snap.write_bytes(b"this is not hdf5" * 10)
    return run


def _empty_run(tmp_path):
    run = tmp_path / "empty"
    run.mkdir()
    (run / "scene.json").write_text(json.dumps(scene_meta(10)))
    return run


@pytest.mark.parametrize("case", [
    (["--field", "nope"], "unknown field"),
    (["--cmap", "nope"], "unknown colour map"),
    (["--size", "640by100"], "WIDTHxHEIGHT"),
    (["--limits", "1"], "MIN,MAX"),
    (["--field", "eddy_viscosity_ratio"], "sps"),
    (["--bogus"], "unrecognized"),
    ("missing", "not found"),
    ("empty", "no snapshots"),
    ("corrupt", "corrupt"),
])
def test_render_main_bad_arguments_write_nothing(run_dir, tmp_path, case):
    from tisph.app.render_command import render_main

    args, msg = case
    target = run_dir
    if args == "missing":
        target, args = tmp_path / "no_such_run", []
    elif args == "empty":
        target, args = _empty_run(tmp_path), []
    elif args == "corrupt":
        target, args = _corrupt_run(tmp_path), ["--movie"]
    before = listing(target) if target.exists() else set()
    out = tmp_path / "out"
    with pytest.raises(UserError, match=msg) as err:
        render_main([str(target), "--out", str(out), *args])
    assert "\n" not in str(err.value)
    assert not out.exists()
    after = listing(target) if target.exists() else set()
    assert after == before
