"""Laminar backward-facing step: the steady 2D flow whose published solutions the turbulent
BFS cannot be checked against, run on the same geometry, buffers and analysis.

Geometry as ``bfs`` (H2 = 1, step height h = H2 − H1, x = 0 at the step), expansion ratio
H2/H1 = 2 by default (Erturk 2008; Armaly et al. 1983 and Biswas et al. 2004 use 1.94). The
inflow buffer carries the fully developed parabolic profile u = U 4η(1 − η), U = 1 its
centre-line speed, so the bulk velocity is U_b = 2U/3; the inlet channel (``inlet_length``,
5 h) lets the step's upstream pressure field relax before the buffer.

Reynolds number (``re``) as Armaly et al. 1983, Biswas et al. 2004 and Erturk 2008 define it:
Re_D = U_b D/ν, D = 2 H1 the inlet channel's hydraulic diameter; so ν = U_b 2 H1/Re_D. (On the
turbulent scene's basis U H2/ν it is 1.5 Re_D at expansion ratio 2.)

Reference: Erturk 2008 (Comput. Fluids 37:633, ER = 2, steady fine-grid finite differences):
x_R/h = 2.922, 4.982, 6.761, 8.237 at Re_D = 100, 200, 300, 400 (``REFERENCE``); Biswas et al.
read about 3.0, 5.0 and 8.3 at ER 1.94, and Armaly et al.'s experiment 3.05 at Re_D = 100.
The upper-wall eddy appears near Re_D = 400 at this expansion ratio (Biswas et al.).

The scheme: h = 1.6 dx and particle shifting with Sun et al.'s coefficient and the Taylor
correction (the levers on the dissipation, ``docs/results.md``), along the walls only and
not next to the inflow buffer (``engine/physics/shifting.py``), the Morris viscous term, the inflow
buffer's density following the fluid (``inlet_density``).
No turbulence model, no wall function, no inflow turbulence.

Metrics, besides ``bfs``'s: ``reference_reattachment`` and ``reattachment_error`` (relative,
where Erturk tabulates the Re), and the steadiness of the instantaneous reattachment over the
last quarter of the run: ``steadiness_interval``, the 95 % half-width of the batch means of
x_R (mean fields of ``batch_span`` each) over their mean (the target of a steady flow: at
most 1 %), and ``steadiness_band``, half the 2.5–97.5 % range of the instantaneous samples
over their median. ``steadiness_by_height`` repeats the interval on grid rows at fixed
heights (0.05, 0.1, 0.2 h): the first grid row sits dx/2 above the wall, where a velocity
noise that does not shrink with dx moves the zero of u by an amount that grows like 1/dx.
The same length and steadiness where the mean wall shear stress of the lower wall changes
sign (``reattachment_wall_shear``, ``steadiness_wall_shear``; ``cases/bfs/wall_shear.py``):
the references' own definition, free of the first row's O(dx) offset, and with the
upper wall's crossings (``wall_shear_crossings``), the upper-wall eddy.
``steadiness_wall_shear_fitted`` judges the steadiness by the zero of a least-squares line
through τ_w over ±0.1, 0.2 and 0.4 h (``wall_shear.fitted_zero``), which stops counting the
column-scale noise of the wall particles as motion of the bubble.
"""

from __future__ import annotations

import numpy as np

from tisph.base.params import Param
from tisph.cases.base import AccuracyLadder
from tisph.cases.bfs.scene import BackwardFacingStep

#: Erturk 2008, Table 1 (ER = 2): Re_D → primary reattachment x_R/h
REFERENCE = {100.0: 2.922, 200.0: 4.982, 300.0: 6.761, 400.0: 8.237}
#: heights above the lower wall, in step heights, of the steadiness-by-height rows
STEADINESS_HEIGHTS = (0.05, 0.1, 0.2)


class LaminarBackwardFacingStep(BackwardFacingStep):
    name = "bfs-laminar"

    @classmethod
    def accuracy_ladder(cls, quick: bool) -> AccuracyLadder | None:
        """None: the laminar step's ladder needs long windows (``benchmarks/laminar_ladder.py``),
        not the turbulent step's it would inherit."""
        return None
    summary = "laminar backward-facing step, ER 2, Re_D 100-400; x_R/h vs Erturk 2008"
    reference = "Erturk 2008: x_R/h = 2.922 / 4.982 / 8.237 at Re_D = 100 / 200 / 400"
    parameters = {
        **BackwardFacingStep.parameters,
        "re": Param(100.0, "Reynolds number U_b 2 H1 / nu (bulk velocity, inlet hydraulic "
                    "diameter: Armaly 1983, Erturk 2008)", min=0.0, min_exclusive=True),
        "expansion_ratio": Param(2.0, "H2/H1", min=1.0, min_exclusive=True, max=10.0),
        "inlet_length": Param(5.0, "inlet channel length upstream of the step, in h",
                              min=1.0),
        "outlet_length": Param(20.0, "channel length downstream of the step, in h", min=4.0),
        "inlet_profile": Param("parabolic", "inlet velocity profile", "choice",
                               ("power", "parabolic", "uniform")),
        "inflow_turbulence": Param(0.0, "RMS intensity of synthetic inflow turbulence "
                                   "(fraction of U; 0 = none)", min=0.0, max=0.5),
        "inlet_density": Param("fluid_mean", "inflow-buffer density: rho0, or the mean of the "
                               "fluid next to the inlet, time-filtered (zero-gradient "
                               "pressure; the channel's viscous pressure drop needs it)",
                               "choice", ("reference", "fluid_mean")),
        "wall_function": Param(False, "log-law wall functions (eq. 8-9)", "onoff"),
    }
    # the turbulent scene's background pressure (0.01 rho0 c_s^2): without it, at Re_D = 100
    # and 20 across, particles next to the inlet walls clumped (with shifting) or went
    # through the wall (without) by t = 5 (measured)
    defaults_override = {"transient_time": 0.0, "density_band": 0.05, "background_pressure": 0.01,
                         "shifting": True, "shifting_coefficient": 2.0, "h_ratio": 1.6,
                         "shifting_walls": "along", "viscosity": "morris"}
    metrics_doc = {
        **BackwardFacingStep.metrics_doc,
        "reference_reattachment": "Erturk 2008's x_R/h at this Re_D (null where not tabulated)",
        "reattachment_error": "relative error of x_R against the reference",
        "steadiness_band": "half the 2.5-97.5 % range of the instantaneous x_R over the last "
                           "quarter, over its median",
        "steadiness_interval": "95 % half-width of the batch-mean x_R over the last quarter, "
                               "over their mean (steady: <= 1 %)",
        "steadiness_by_height": "the same interval for the zero of the batch-mean u on the "
                                "grid rows nearest 0.05, 0.1 and 0.2 h above the lower wall",
        "reattachment_wall_shear": "x_R/h where the mean wall shear stress of the lower wall "
                                   "turns positive (the references' definition)",
        "reattachment_wall_shear_interval": "95 % half-width of its batch means, with their "
                                            "serial correlation",
        "reattachment_wall_shear_stationary": "whether its averaging window is stationary (no "
                                              "trend in the batch means, halves alike, "
                                              "each at 2.5 %, with their serial "
                                              "correlation; null: fewer than 4 batches)",
        "reattachment_wall_shear_stationarity": "the two tests behind it",
        "reattachment_wall_shear_error": "its relative error against the reference",
        "steadiness_wall_shear": "95 % half-width of the batch x_R by wall shear over the last "
                                 "quarter, over their mean (steady: <= 1 %)",
        "steadiness_wall_shear_batches": "those batch x_R/h",
        "steadiness_wall_shear_fitted": "the same steadiness and the mean x_R/h by the zero of "
                                        "a least-squares line through the wall shear stress "
                                        "over +-0.1, 0.2, 0.4 h about the crossing",
        "wall_shear_crossings": "zero crossings (x/h) of the mean wall shear stress on the "
                                "lower and upper walls: separation and reattachment points",
        "steadiness_window": "[start, end] of the last quarter the steadiness reads",
        "steadiness_batches": "the batch-mean x_R/h of that window",
    }
    t_end_default = 40.0

    def kinematic_viscosity(self) -> float:
        """ν = U_b 2 H1/Re_D."""
        h1 = 1.0 - self.h_step
        return self.bulk_velocity() * 2.0 * h1 / self.params["re"]

    def reference_reattachment(self) -> float | None:
        """Erturk 2008's x_R/h at this Re_D and expansion ratio 2 (None elsewhere)."""
        if abs(self.params["expansion_ratio"] - 2.0) > 1e-9:
            return None
        return REFERENCE.get(float(self.params["re"]))

    def relative_error(self, xr: float | None) -> float | None:
        """(x_R − reference)/reference; None where Erturk has no value or x_R is missing."""
        ref = self.reference_reattachment()
        if not ref or xr is None or not np.isfinite(xr):
            return None
        return float((xr - ref) / ref)

    def reference_error(self, metric: str, metrics: dict) -> float:
        """The size of the error ``metric`` names: this scene's ``*_error`` metrics are
        signed, (x_R − reference)/reference (a bubble too short is negative), while the
        sweep's error column and the cost model's fit error ≈ C·dx^p take its magnitude."""
        e = super().reference_error(metric, metrics)
        return abs(e) if metric.endswith("_error") else e

    def callbacks(self, sim, out_dir):
        """``bfs``'s, and the wall shear stress of both walls (``cases/bfs/wall_shear.py``):
        the lower wall's over 0 < x < x_out, the upper wall's over x_in ≤ x < x_out."""
        from tisph.cases.bfs.wall_shear import WallShearAccumulator
        from tisph.engine.fields.state import WALL
        from tisph.engine.simulation import Callback, TimeInterval

        cbs = super().callbacks(sim, out_dir)
        st = sim.scene_state
        g = st.geometry
        arr = sim.model.spec.particles
        x, kind = np.asarray(arr["x"]), np.asarray(arr["kind"])
        wall = (kind == WALL) & (x[:, 0] < g["x_out"])
        walls = {"lower_wall_shear": wall & (x[:, 1] < 0.0) & (x[:, 0] > 0.0),
                 "upper_wall_shear": wall & (x[:, 1] > 1.0) & (x[:, 0] >= g["x_in"])}
        for name, sel in walls.items():
            centres = np.unique(np.round(x[sel, 0] / g["dx"], 6)) * g["dx"]
            acc = WallShearAccumulator(sim.model, sel, centres, g["dx"],
                                       self.params["batch_span"], name=name)
            st.wall_shear[name] = acc
            cbs.append(Callback(acc, TimeInterval(self.params["sample_interval"]), name=name))
        return cbs

    def mean_field_extra(self, sim) -> dict:
        out = {}
        for acc in sim.scene_state.wall_shear.values():
            out.update(acc.arrays())
        return out

    def analyze(self, run_dir) -> dict:
        """``bfs``'s re-analysis, and the wall-shear metrics from ``mean_field.h5``."""
        from pathlib import Path

        from tisph.cases.bfs.report import read_mean_field
        from tisph.cases.bfs.wall_shear import batches_from_arrays

        out = super().analyze(run_dir)
        d = read_mean_field(Path(run_dir) / "mean_field.h5")
        records = {name: batches_from_arrays(d, name)
                   for name in ("lower_wall_shear", "upper_wall_shear")}
        if all(r is not None for r in records.values()):
            t_steady = last_quarter_start(d.get("row_t", []))
            out.update(self._wall_shear_metrics(records, out["averaging_start"], t_steady))
        return out

    def _wall_shear_metrics(self, records: dict, t0: float, t_steady) -> dict:
        from tisph.cases.bfs.wall_shear import upper_wall_crossings, wall_shear_reattachment

        lx, lower = records["lower_wall_shear"]
        ux, upper = records["upper_wall_shear"]
        r = wall_shear_reattachment(lx, lower, self.h_step, t0, t_steady)
        return {"reattachment_wall_shear": r["reattachment"],
                "reattachment_wall_shear_interval": r["interval"],
                "reattachment_wall_shear_stationary": r["stationarity"]["stationary"],
                "reattachment_wall_shear_stationarity": r["stationarity"],
                "reattachment_wall_shear_error": self.relative_error(r["reattachment"]),
                "steadiness_wall_shear": r["steadiness"],
                "steadiness_wall_shear_batches": r["batches"],
                "steadiness_wall_shear_fitted": r["fitted"],
                "wall_shear_crossings": {"lower": r["crossings"],
                                         "upper": upper_wall_crossings(ux, upper,
                                                                       self.h_step, t0)}}

    def finish(self, sim, run_dir, watch=None) -> dict:
        out = super().finish(sim, run_dir, watch)
        out["reference_reattachment"] = self.reference_reattachment()
        out["reattachment_error"] = self.relative_error(out.get("reattachment_length"))
        st = sim.scene_state
        mf = st.mean_field
        batches = [dict(b, t0=b["t0"]) for b in mf.batch_means(0.0)]
        out.update(steadiness(mf.xs, mf.ys, self.h_step, mf.row_t, mf.rows, batches))
        t_steady = out.get("steadiness_window", [None])[0]
        records = {name: (acc.centres, acc.batch_means(0.0))
                   for name, acc in st.wall_shear.items()}
        out.update(self._wall_shear_metrics(records, out["averaging_start"], t_steady))
        return out


def last_quarter_start(row_t) -> float | None:
    """The start of the last quarter of a sample record (None: fewer than 8 samples), the
    window the steadiness is judged over."""
    t = np.asarray(row_t, float)
    if len(t) < 8:
        return None
    return float(t[0] + 0.75 * (t[-1] - t[0]))


def steadiness(xs, ys, h: float, row_t, rows, batches: list) -> dict:
    """Steadiness of the primary reattachment over the last quarter of the wall-row record
    ``row_t``/``rows``: ``steadiness_interval`` from the batch mean fields ``batches`` (dicts
    with ``t0``, ``u_mean``, ``fluid``; each averages a batch span of samples, so one noisy
    sample that puts a crossing in the corner eddy does not count as motion) and
    ``steadiness_band`` from the instantaneous samples."""
    from tisph.cases.bfs.reattachment import (
        batch_means_interval,
        instantaneous_reattachment,
        mean_reattachment_length,
    )

    out = {"steadiness_band": None, "steadiness_interval": None, "steadiness_by_height": []}
    t = np.asarray(row_t)
    t_quarter = last_quarter_start(t)
    if t_quarter is None:
        return out
    out["steadiness_window"] = [float(t_quarter), float(t[-1])]
    last = np.asarray(rows)[t >= t_quarter]
    inst = np.array([instantaneous_reattachment(xs, r, h) for r in last])
    inst = inst[np.isfinite(inst)]
    if len(inst) >= 8:
        lo, hi = np.percentile(inst, [2.5, 97.5])
        out["steadiness_band"] = float(0.5 * (hi - lo) / np.median(inst))
    quarter = [b for b in batches if b["t0"] >= t_quarter - 1e-9]

    def interval(y_row):
        vals = [mean_reattachment_length(xs, ys, b["u_mean"], b["fluid"], h, y_row=y_row)
                for b in quarter]
        vals = np.asarray([v for v in vals if np.isfinite(v)])
        if len(vals) < 3:
            return None, vals
        ci = batch_means_interval(vals, n_batches=len(vals))
        return float(ci["half_width"] / ci["mean"]), vals

    out["steadiness_interval"], vals = interval(None)
    if out["steadiness_interval"] is not None:
        out["steadiness_batches"] = vals.tolist()
    # the same interval where the u = 0 line crosses fixed heights above the wall: a fixed
    # velocity noise du moves the crossing at height y by du / (y du/dxdy), so on the first
    # grid row (y = dx/2) the interval grows like 1/dx even when the bubble does not move
    ys_arr = np.asarray(ys, dtype=float)
    profile = []
    for frac in STEADINESS_HEIGHTS:
        j = int(np.argmin(np.abs(ys_arr - frac * h)))
        if ys_arr[j] <= 0.0 or any(p["y_over_h"] == ys_arr[j] / h for p in profile):
            continue
        value, _ = interval(float(ys_arr[j]))
        profile.append({"y_over_h": float(ys_arr[j] / h), "interval": value})
    out["steadiness_by_height"] = profile
    return out
