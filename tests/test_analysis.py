"""Tests of the step's post-processing (tisph.cases.bfs) and of the generic statistics
(tisph.services.analysis) on synthetic mean fields with known answers (pure numpy; no
simulation is run)."""

import math

import numpy as np
import pytest

from tisph.cases.bfs.profiles import (
    DEFAULT_STATIONS,
    plot_profiles,
    read_profiles_csv,
    velocity_profiles,
    write_profiles_csv,
)
from tisph.cases.bfs.reattachment import (
    batch_means_interval,
    instantaneous_reattachment,
    mean_reattachment_length,
    separation_points,
    wall_zero_crossings,
)
from tisph.cases.bfs.references import (
    KIM_1980_REATTACHMENT,
    REATTACHMENT_REFERENCES,
    table1_reference_rows,
)
from tisph.cases.bfs.streamlines import plot_streamlines, stream_function
from tisph.services.analysis.stats import mser_truncation, statistically_steady

H = 1.0 / 3.0  # step height for H2 = 1, expansion ratio 1.5
# Gaussian dip on the upper wall: u = 1 - 1.5 exp(-((x - 6h) / 2h)^2) = 0 at 6h -+ 2h sqrt(ln 1.5)
UPPER_SEP = 6.0 - 2.0 * math.sqrt(math.log(1.5))
UPPER_REATT = 6.0 + 2.0 * math.sqrt(math.log(1.5))
# the crossings are located by linear interpolation: stated tolerance 1 % of h
TOL_H = 0.01


def f_lower(x):
    """Zeros at 7h (reattachment), 12h (secondary separation), 14h (its reattachment);
    reversed for 0 < x < 7h."""
    return (np.tanh((x - 7 * H) / H) * np.tanh((x - 12 * H) / (0.5 * H))
            * np.tanh((x - 14 * H) / (0.5 * H)))


def f_upper(x):
    return 1.0 - 1.5 * np.exp(-(((x - 6 * H) / (2 * H)) ** 2))


def synthetic_field(dx_over_h=0.125, offset=0.04):
    """BFS-shaped grid, x/h in about [-5, 30] (node positions offset so no zero is on a node),
    y in [0, 1]; u = f_lower below mid-height, f_upper above; step masked."""
    xs = H * (np.arange(int(round(35 / dx_over_h)) + 1) * dx_over_h - 5.0 + offset)
    ys = np.linspace(0.0, 1.0, 31)
    X, Y = np.meshgrid(xs, ys)
    u = np.where(Y < 0.5, f_lower(X), f_upper(X))
    v = np.zeros_like(u)
    fluid = ~((X < 0) & (Y < H - 1e-12))
    return xs, ys, u, v, fluid


# ---------------------------------------------------------------- zero crossings


def test_crossing_of_linear_row_is_exact():
    xs = np.linspace(0.0, 1.0, 11)
    c = wall_zero_crossings(xs, xs - 0.37)
    assert len(c) == 1 and c[0]["type"] == "reattachment"
    assert abs(c[0]["x"] - 0.37) < 1e-12
    c = wall_zero_crossings(xs, 0.37 - xs)
    assert len(c) == 1 and c[0]["type"] == "separation"
    assert abs(c[0]["x"] - 0.37) < 1e-12


def test_crossing_zero_runs_gaps_and_x_min():
    xs = np.arange(8.0)
    u = np.array([1.0, 0.0, 0.0, -1.0, np.nan, -1.0, 1.0, 2.0])
    c = wall_zero_crossings(xs, u)
    assert [d["type"] for d in c] == ["separation", "reattachment"]
    assert abs(c[0]["x"] - 1.5) < 1e-12  # middle of the zero run at x = 1, 2
    assert abs(c[1]["x"] - 5.5) < 1e-12
    # no crossing across the NaN gap, none where u only touches zero
    assert wall_zero_crossings(xs[:6], np.array([-1.0, -1, -1, -1, np.nan, 1])) == []
    assert wall_zero_crossings(xs[:3], np.array([1.0, 0.0, 1.0])) == []
    # x_min drops the first crossing
    c = wall_zero_crossings(xs, u, x_min=3.0)
    assert len(c) == 1 and abs(c[0]["x"] - 5.5) < 1e-12


def test_mean_reattachment_on_synthetic_field():
    xs, ys, u, _, fluid = synthetic_field()
    xr = mean_reattachment_length(xs, ys, u, fluid, H)
    assert abs(xr - 7.0) < TOL_H
    # an explicit row gives the same answer (u is independent of y below mid-height)
    assert abs(mean_reattachment_length(xs, ys, u, fluid, H, y_row=0.2) - 7.0) < TOL_H


def test_reattachment_zero_on_a_node_is_exact():
    xs, ys, u, _, fluid = synthetic_field(offset=0.0)  # x = 7h is a node, u = 0 there
    assert abs(mean_reattachment_length(xs, ys, u, fluid, H) - 7.0) < 1e-9


def test_separation_points_both_walls_and_mask_hole():
    xs, ys, u, _, fluid = synthetic_field()
    fluid[1, np.argmin(np.abs(xs - 10 * H))] = False  # the first row above the wall has a hole
    sp = separation_points(xs, ys, u, fluid, H)
    assert abs(sp["y_lower_over_h"] - 2 * (1 / 30) / H) < 1e-9  # so the second row is used
    assert abs(sp["y_upper_over_h"] - (29 / 30) / H) < 1e-9
    lower = sp["lower"]
    assert [c["type"] for c in lower] == ["reattachment", "separation", "reattachment"]
    for c, x in zip(lower, (7.0, 12.0, 14.0)):
        assert abs(c["x_over_h"] - x) < TOL_H
    upper = sp["upper"]
    assert [c["type"] for c in upper] == ["separation", "reattachment"]
    assert abs(upper[0]["x_over_h"] - UPPER_SEP) < TOL_H
    assert abs(upper[1]["x_over_h"] - UPPER_REATT) < TOL_H


def test_row_fallback_when_every_row_has_a_hole():
    xs, ys, u, _, fluid = synthetic_field()
    i20 = np.argmin(np.abs(xs - 20 * H))
    for j in range(ys.size):
        fluid[j, i20 + j] = False  # a hole in every row, far from the crossings
    with pytest.warns(RuntimeWarning, match="no row next to the lower wall"):
        xr = mean_reattachment_length(xs, ys, u, fluid, H)
    assert abs(xr - 7.0) < TOL_H
    fluid[:, xs > 0] = False
    with pytest.raises(ValueError):
        mean_reattachment_length(xs, ys, u, fluid, H)


def test_interpolation_error_shrinks_with_the_grid():
    """Linear interpolation of the curved upper-wall zero: worst error over grid offsets
    < 1 % h already at dx = h/4, and second order (about 4x smaller when dx halves)."""
    worst = []
    for dx in (0.25, 0.125):
        errs = []
        for off in np.linspace(0.0, dx, 8, endpoint=False) + 0.003:
            xs, ys, u, _, fluid = synthetic_field(dx_over_h=dx, offset=off)
            sp = separation_points(xs, ys, u, fluid, H)
            errs.append(abs(sp["upper"][0]["x_over_h"] - UPPER_SEP))
        worst.append(max(errs))
    assert worst[0] < TOL_H
    assert 3.0 < worst[0] / worst[1] < 5.0


def test_corner_eddy_no_reversal_and_no_reattachment():
    xs = H * np.linspace(0.01, 30.0, 400)
    # corner eddy u > 0 for x < 0.8 h, then reversed until 7 h
    u = np.tanh((xs - 7 * H) / H) * np.tanh((0.8 * H - xs) / (0.2 * H)) * -1.0
    assert u[0] > 0 and u[np.argmin(np.abs(xs - 3 * H))] < 0
    assert abs(instantaneous_reattachment(xs, u, H) - 7.0) < TOL_H
    assert instantaneous_reattachment(xs, np.ones_like(xs), H) == 0.0
    assert math.isnan(instantaneous_reattachment(xs, -np.ones_like(xs), H))
    # reversed flow that only starts 20 h downstream is not the step's recirculation
    far = np.where((xs > 20 * H) & (xs < 22 * H), -1.0, 1.0)
    assert instantaneous_reattachment(xs, far, H) == 0.0


def test_noise_blip_in_the_corner_eddy_is_not_the_bubble():
    """A laminar step's corner eddy has u ~ 1 % of U; noise can flip one node at the foot
    negative. The reversed run of that node (0.05 h long) must not be taken for the bubble:
    the primary reattachment ends the longest reversed run (7 h here, exact to the
    interpolation tolerance), not the first."""
    xs = H * np.linspace(0.01, 30.0, 400)
    u = np.tanh((xs - 7 * H) / H) * np.tanh((0.8 * H - xs) / (0.2 * H)) * -1.0
    u[0] = -0.01  # the blip: reversed at the first node, forward again at the second
    assert u[1] > 0
    assert abs(instantaneous_reattachment(xs, u, H) - 7.0) < TOL_H


def test_forward_sliver_inside_the_bubble_is_bridged():
    """The pattern of the turbulent step's batch means at 176k particles: corner eddy
    (u > 0) to 0.8 h, reversed to 2.7 h, a forward sliver to 3.2 h, reversed to 8.8 h. With
    ``start_within_h`` = 3 h the primary bubble starts too late, but the 0.5 h sliver (< the
    1 h bridge) makes it start where the run before it did: x_R = 8.8 h (the run before
    alone read 2.7 h). A second bubble downstream, after 2 h of attached flow, is not joined
    on: the end is the primary run's own."""
    xs = H * np.linspace(0.01, 30.0, 1201)
    x = xs / H
    u = np.where(x < 0.8, 0.01, -0.3)
    u = np.where((x > 2.7) & (x < 3.2), 0.05, u)
    u = np.where(x > 8.8, 0.5, u)
    for within in (2.0, 3.0, 5.0):
        assert abs(instantaneous_reattachment(xs, u, H, start_within_h=within) - 8.8) < TOL_H
    second = np.where((x > 10.8) & (x < 12.0), -0.2, u)
    assert abs(instantaneous_reattachment(xs, second, H, start_within_h=3.0) - 8.8) < TOL_H
    # a forward stretch of 1.5 h is attached flow, not a sliver: the corner run is then the
    # only one that starts within 3 h, and the bubble after it the longest within 5 h (the
    # default, for corner eddies that reach 3.6 h)
    wide = np.where((x > 2.7) & (x < 4.2), 0.05, u)
    assert abs(instantaneous_reattachment(xs, wide, H, start_within_h=3.0) - 2.7) < TOL_H
    assert abs(instantaneous_reattachment(xs, wide, H) - 8.8) < TOL_H


def test_instantaneous_row_ignores_upstream_and_gaps():
    xs = H * np.linspace(-5.0, 25.0, 301)
    u = np.tanh((xs - 5.5 * H) / H)
    u[xs < 0] = 1.0  # the inlet flow upstream is not part of the search
    u[np.argmin(np.abs(xs - 2 * H))] = np.nan
    assert abs(instantaneous_reattachment(xs, u, H) - 5.5) < TOL_H


# ---------------------------------------------------------------- batch means


def test_batch_means_exact_case():
    # 10 batches of 5 samples, batch k constant = k: mean 4.5, s = std(0..9) = sqrt(55/6)
    series = np.repeat(np.arange(10.0), 5)
    ci = batch_means_interval(series, n_batches=10, confidence=0.95)
    t975_9 = 2.2621571627409915  # Student t quantile 0.975, 9 dof
    assert abs(ci["mean"] - 4.5) < 1e-12
    assert abs(ci["half_width"] - t975_9 * math.sqrt(55.0 / 6.0) / math.sqrt(10.0)) < 1e-9
    assert ci["n_batches"] == 10 and ci["batch_size"] == 5 and ci["n_samples"] == 50
    assert ci["min"] == 0.0 and ci["max"] == 9.0


def test_batch_means_drops_nan_and_oldest_remainder():
    series = np.concatenate([[100.0, np.nan], np.repeat(np.arange(4.0), 3)])
    ci = batch_means_interval(series, n_batches=4)
    assert ci["n_nan"] == 1 and ci["n_samples"] == 12  # the oldest sample (100) is dropped
    assert abs(ci["mean"] - 1.5) < 1e-12 and ci["max"] == 100.0


def test_batch_means_coverage_iid_normal():
    """iid normal data: the t interval is exact, so 95 % of intervals cover the true mean
    (400 replications: binomial sd 1.1 %, allowed 3.5 %)."""
    rng = np.random.default_rng(1234)
    hits = 0
    for _ in range(400):
        x = 2.0 + 0.5 * rng.standard_normal(200)
        ci = batch_means_interval(x, n_batches=10)
        hits += ci["low"] <= 2.0 <= ci["high"]
    assert abs(hits / 400 - 0.95) < 0.035


def test_batch_means_coverage_ar1():
    """AR(1), phi = 0.8 (correlation time ~ 5 samples) with batches of 400: coverage close to
    95 % (200 replications, allowed 0.95 -+ 0.05)."""
    from scipy.signal import lfilter

    rng = np.random.default_rng(99)
    phi = 0.8
    hits = 0
    for _ in range(200):
        e = rng.standard_normal(4200)
        x = lfilter([1.0], [1.0, -phi], e)[200:]  # drop the start-up
        ci = batch_means_interval(x, n_batches=10)
        hits += ci["low"] <= 0.0 <= ci["high"]
    assert abs(hits / 200 - 0.95) < 0.05


# ---------------------------------------------------------------- steadiness


def test_stationary_noise_is_steady():
    rng = np.random.default_rng(5)
    t = np.linspace(0.0, 40.0, 4001)
    steady = [statistically_steady(t, 0.3 + 0.2 * rng.standard_normal(t.size))["steady"]
              for _ in range(40)]
    assert np.mean(steady) >= 0.9


def test_ramp_is_not_steady():
    t = np.linspace(0.0, 10.0, 1001)
    r = statistically_steady(t, t)
    assert r["steady"] is False
    assert r["mean_drift"] > 2.0 * r["mean_allowed"]
    assert abs(r["mean_drift"] - 2.5) < 0.01  # window 2.5, slope 1
    assert r["start_at_limit"] is True


def test_transient_start_time():
    """Exponential approach 1 - exp(-t/2) plus noise 0.05: MSER-5 places the start where the
    transient has decayed below the noise, between 2 and 6 time constants."""
    rng = np.random.default_rng(7)
    t = np.linspace(0.0, 40.0, 4001)
    starts = []
    for _ in range(10):
        r = statistically_steady(t, 1 - np.exp(-t / 2) + 0.05 * rng.standard_normal(t.size))
        assert r["steady"]
        starts.append(r["t_start"])
    assert 4.0 <= min(starts) and max(starts) <= 12.0


def test_mser_finds_step_change():
    x = np.concatenate([np.full(500, 5.0), np.zeros(1500)])
    i0, at_limit = mser_truncation(x, 5)
    assert i0 == 500 and not at_limit


# ---------------------------------------------------------------- stream function


@pytest.mark.parametrize("cell_centred", [False, True])
def test_stream_function_uniform_flow(cell_centred):
    ny = 21
    ys = (np.arange(ny) + 0.5) / ny if cell_centred else np.linspace(0.0, 1.0, ny)
    xs = np.linspace(-1.0, 3.0, 41)
    u = np.ones((ny, xs.size))
    fluid = np.ones_like(u, dtype=bool)
    psi = stream_function(xs, ys, u, np.zeros_like(u), fluid)
    if not cell_centred:
        assert np.max(np.abs(psi - ys[:, None])) < 1e-12  # psi = y exactly
    # with the wall given at y = 0 (and y = h upstream of a step), psi = y - y_wall exactly
    X, Y = np.meshgrid(xs, ys)
    step = ~((X < 0) & (Y < H))
    psi = stream_function(xs, ys, u, np.zeros_like(u), step, h=H)
    exact = np.where(X < 0, Y - H, Y)
    assert np.nanmax(np.abs(psi - exact)) < 1e-12
    assert np.isnan(psi[~step]).all() and np.isfinite(psi[step]).all()


def test_stream_function_bridges_a_masked_node():
    ys = np.linspace(0.0, 1.0, 11)
    xs = np.array([0.0, 1.0])
    u = np.tile((2 * ys)[:, None], (1, 2))  # u = 2y, psi = y^2
    fluid = np.ones_like(u, dtype=bool)
    fluid[5, 0] = False
    psi = stream_function(xs, ys, u, np.zeros_like(u), fluid)
    assert math.isnan(psi[5, 0])
    # trapezoid over a linear u is exact; the bridged node is interpolated linearly, also exact
    assert np.nanmax(np.abs(psi - (ys**2)[:, None])) < 1e-12


def test_solid_body_rotation_gives_closed_contours():
    """u = -y, v = x inside the disc r < R: psi = (R^2 - r^2) / 2 up to the first-node offset,
    and its contours are closed circles."""
    import contourpy

    n = 121
    g = np.linspace(-1.0, 1.0, n)
    X, Y = np.meshgrid(g, g)
    R = 0.9
    fluid = X**2 + Y**2 < R**2
    psi = stream_function(g, g, -Y, X, fluid)
    dy = g[1] - g[0]
    exact = 0.5 * (R**2 - X**2 - Y**2)
    # the lowest fluid node of a column lies within dy of the circle: offset <= R dy
    assert np.nanmax(np.abs(psi - exact)[fluid & (X**2 + Y**2 < 0.8**2)]) < R * dy
    z = np.where(fluid, psi, np.nan)
    lines = contourpy.contour_generator(g, g, z).lines(0.5 * (R**2 - 0.5**2))
    assert len(lines) == 1
    line = lines[0]
    assert np.allclose(line[0], line[-1])  # closed
    r = np.hypot(line[:, 0], line[:, 1])
    assert abs(r.mean() - 0.5) < 2 * dy and np.ptp(r) < 4 * dy


def bfs_like_field():
    """A divergence-free field with a recirculation bubble behind the step from a known stream
    function: psi0 = s(eta)(3 - 2 eta) eta^2 (channel flow, eta the distance from the lower wall
    scaled by the local channel height) minus a bubble 0.1 exp(-((x - 3.5h)/2h)^2) sin(pi y/h)
    in 0 < y < h, x > 0; u = d psi0/dy, v = -d psi0/dx by central differences."""
    xs = H * np.linspace(-4.0, 20.0, 241)
    ys = np.linspace(0.0, 1.0, 61)
    X, Y = np.meshgrid(xs, ys)
    fluid = ~((X < 0) & (Y < H - 1e-12))
    eta = np.clip(np.where(X < 0, (Y - H) / (1 - H), Y), 0.0, 1.0)
    bub = 0.1 * np.exp(-(((X - 3.5 * H) / (2 * H)) ** 2)) * np.sin(np.pi * np.clip(Y / H, 0, 1))
    psi0 = eta**2 * (3 - 2 * eta) - bub * (X > 0)
    u = np.gradient(psi0, ys, axis=0)
    v = -np.gradient(psi0, xs, axis=1)
    return xs, ys, u, v, fluid, psi0


def test_stream_function_recovers_a_known_bubble():
    xs, ys, u, v, fluid, psi0 = bfs_like_field()
    psi = stream_function(xs, ys, u, v, fluid, h=H)
    # trapezoid of a central-difference u: O(dy^2) (dy = h/20), allowed 1 % of the flow rate
    assert np.nanmax(np.abs(psi - psi0)[fluid]) < 0.01
    j, i = np.unravel_index(np.nanargmin(np.where(fluid, psi, np.nan)), psi.shape)
    j0, i0 = np.unravel_index(np.argmin(np.where(fluid, psi0, np.inf)), psi0.shape)
    assert psi0[j0, i0] < -0.01 and abs(psi[j, i] - psi0[j0, i0]) < 0.002  # the bubble ...
    assert abs(i - i0) <= 1 and abs(j - j0) <= 1  # ... centred where it should be


# ---------------------------------------------------------------- profiles and figures


def test_velocity_profiles_interpolate_and_round_trip(tmp_path):
    xs = H * np.linspace(-2.0, 12.0, 57)  # dx = h/4, stations fall between columns
    ys = np.linspace(0.0, 1.0, 16)
    X, Y = np.meshgrid(xs, ys)
    u = 0.5 + 0.1 * X / H + Y**2  # linear in x: interpolation between columns is exact
    fluid = ~((X < 0) & (Y < H))
    prof = velocity_profiles(xs, ys, 2.0 * u, fluid, H, U=2.0)
    assert list(prof) == list(DEFAULT_STATIONS)
    for s, p in prof.items():
        assert p["y_over_h"].size == ys.size
        exact = 0.5 + 0.1 * s + (p["y_over_h"] * H) ** 2
        assert np.max(np.abs(p["u_over_U"] - exact)) < 1e-12
    path = write_profiles_csv(tmp_path / "profiles.csv", prof)
    back = read_profiles_csv(path)
    assert list(back) == list(prof)
    for s in prof:
        assert np.max(np.abs(back[s]["u_over_U"] - prof[s]["u_over_U"])) == 0.0
        assert np.max(np.abs(back[s]["y_over_h"] - prof[s]["y_over_h"])) == 0.0
    with pytest.raises(ValueError):
        velocity_profiles(xs, ys, u, fluid, H, stations=(20.0,))


def _decoded(path):
    import matplotlib.image as mpimg

    img = mpimg.imread(str(path))
    return img


def test_figures_decode(tmp_path):
    xs, ys, u, v, fluid, _ = bfs_like_field()
    sp = separation_points(xs, ys, u, fluid, H)
    xr = mean_reattachment_length(xs, ys, u, fluid, H)
    p = plot_streamlines(tmp_path / "s" / "streamlines.png", xs, ys, u, v, fluid, H,
                         reattachment_x_over_h=xr, separation=sp, title="synthetic")
    img = _decoded(p)
    assert img.shape[0] > 100 and img.shape[1] > 500
    assert float(np.std(img[..., :3])) > 0.01  # not a blank canvas
    assert not list((tmp_path / "s").glob(".*tmp*"))  # no temporary left behind
    prof = velocity_profiles(xs, ys, u, fluid, H)
    ref = {1.33: {"y_over_h": np.array([0.5, 1.5]), "u_over_U": np.array([0.2, 0.8])}}
    q = plot_profiles(tmp_path / "profiles.png", prof, reference=ref, title="profiles")
    img = _decoded(q)
    assert img.shape[0] > 100 and img.shape[1] > 300
    assert float(np.std(img[..., :3])) > 0.01


# ---------------------------------------------------------------- references


def test_reference_values():
    rows = table1_reference_rows(only_table1=True)
    assert [r["L_over_h"] for r in rows] == [7.0, 6.4, 5.86, 11.24, 16.65, 4.87, 10.0, 13.6]
    assert [r["N"] for r in rows[2:]] == [40062, 160122, 360482] * 2
    assert KIM_1980_REATTACHMENT == 7.0 and rows[0]["uncertainty"] == 1.0
    allrows = table1_reference_rows()
    assert len(allrows) == len(REATTACHMENT_REFERENCES) == 11
    by_case = {r["case"]: r["L_over_h"] for r in allrows}
    assert by_case["DNS, Le, Moin & Kim"] == 6.28
    assert by_case["Experiment, Driver & Seegmiller"] == 6.26
    assert all(r["source"] for r in allrows)
    allrows[0]["L_over_h"] = -1.0  # copies: the module data is untouched
    assert REATTACHMENT_REFERENCES[0]["L_over_h"] == 7.0


# ---------------------------------------------------------------- density statistics


def test_density_statistics_by_hand():
    """201 fluid particles with |rho/rho0 - 1| = 0.5e-4, 1.5e-4, ..., 0.02005 (alternately
    above and below rho0; none on the 1 % mark) and one wall particle far off the band:
    median 0.01005, 99th percentile 0.01985 (the 199th value, numpy's linear interpolation
    at rank 198), maximum 0.02005 at the last fluid particle, fraction above 1 % 101/201;
    the wall is not counted; the state survives a checkpoint round trip."""
    from types import SimpleNamespace

    from tisph.engine.fields.state import FLUID, WALL
    from tisph.services.analysis.density import DensityStatistics

    dev = (np.arange(201) + 0.5) * 1e-4
    sign = np.where(np.arange(201) % 2 == 0, 1.0, -1.0)
    rho = np.concatenate([2.0 * (1.0 + sign * dev), [3.0]])
    x = np.stack([np.arange(202) * 0.1, np.full(202, 0.5)], axis=1)
    kind = np.concatenate([np.full(201, FLUID), [WALL]])

    def field(a):
        return SimpleNamespace(to_numpy=lambda: a)

    model = SimpleNamespace(state=SimpleNamespace(rho=field(rho), x=field(x), kind=field(kind)))
    ds = DensityStatistics(model, 2.0)
    ds(SimpleNamespace(time=3.0))
    t, p50, p99, mx, above, xm, ym = ds.rows[0]
    assert p50 == pytest.approx(0.01005, abs=1e-12)
    assert p99 == pytest.approx(0.01985, abs=1e-12)
    assert mx == pytest.approx(0.02005, abs=1e-12)
    assert above == pytest.approx(101 / 201, abs=1e-12)
    assert (xm, ym) == pytest.approx((20.0, 0.5))
    out = ds.summary(0.0, 0.5)
    assert out["density_variation_worst"]["x"] == pytest.approx(40.0)
    assert ds.summary(4.0, 0.5)["density_variation_p99"] is None
    again = DensityStatistics(model, 2.0)
    again.load_state_dict(ds.state_dict())
    assert again.rows == ds.rows


def test_bfs_report_keeps_the_stations_of_a_short_grid(tmp_path):
    """A mean-field grid ending at x = 4 h (a run with ``outlet_length=4``) holds only Kim's
    stations 1.33 and 2.66 h: the report writes those profiles and lists them, instead of
    failing on the stations beyond the grid."""
    from tisph.cases.bfs.report import analyse

    xs, ys, u, v, fluid = synthetic_field()
    keep = xs <= 4.0 * H
    mean = {"xs": xs[keep], "ys": ys, "u_mean": u[:, keep], "v_mean": v[:, keep],
            "fluid": fluid[:, keep], "t_start": 0.0, "t_end": 1.0, "samples": 10}
    out = analyse(mean, H, None, None, None, xs[keep], tmp_path)
    assert out["profile_stations"] == [1.33, 2.66]
    rows = (tmp_path / "profiles.csv").read_text().splitlines()[1:]
    assert {float(r.split(",")[0]) for r in rows} == {1.33, 2.66}
