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
