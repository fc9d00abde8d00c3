"""Flow past a square cylinder in a plane channel at Re = 100 (2D): drag, lift, Strouhal.

A case written only with tisph's public API (:class:`tisph.Scene`, :mod:`tisph.geometry`,
:mod:`tisph.services.analysis.body_force`,
:class:`~tisph.engine.physics.open_boundary.OpenBoundary`)::

    python -m tisph examples/square_cylinder.py --threads 1 --out runs/square_cylinder
    python -m tisph examples/square_cylinder.py --resolution 6 --t-end 20   # a quick look

Set-up, as Breuer, Bernsdorf, Zeiser & Durst 2000 (Int. J. Heat Fluid Flow 21:186, "Accurate
computations of the laminar flow past a square cylinder based on two different methods:
lattice-Boltzmann and finite-volume"): a square cylinder of side D centred in a channel of
height H = D/B with blockage B = 1/8, no-slip channel walls, a fully developed parabolic
inflow u(y) = U_max (1 − (2y/H)²), and Re = U_max D/ν (the *maximum* inflow speed, their
definition). Coefficients as theirs: C_D = F_x/(½ ρ U_max² D), C_L = F_y/(½ ρ U_max² D), and
St = f D/U_max with f the lift's shedding frequency (the peak of its spectrum). The paper
gives St(Re) and C_D(Re) as figures only, with no table; at Re = 100 they read St ≈ 0.139 and
a mean C_D ≈ 1.40 (``REFERENCE``). Those two numbers were not re-read from the figures for
this example (the paper was not at hand), so they carry a reading uncertainty of about 5 %
besides the 15 % tolerance below.

Inflow and outflow through open boundaries (``OpenBoundary``: a velocity inflow buffer that
carries the parabolic profile, a pressure outflow buffer behind a sponge layer), not a
periodic channel driven by a body force: a periodic channel would feed the wake back into the
inflow unless it were several times longer (the wake of a shedding cylinder decays over tens
of D), and the reference is an inflow-outflow channel. The channel is shorter than Breuer et
al.'s (``upstream`` 5 D instead of 12.5 D before the cylinder, ``downstream`` 15 D instead of
37.5 D after it) to keep the run within an hour on a CPU; the outflow pressure sits 14.5 D
behind the cylinder, where the near wake that sets the shedding has closed.

The scheme is that of the laminar backward-facing step (``tisph/cases/bfs/laminar.py``): the
Morris viscous term, δ-SPH, the generalised wall, h = 1.6 dx, particle shifting along the
walls and a background pressure (which keeps the pressure positive in the low-pressure
wake); the inflow buffer's density follows the fluid (a zero-gradient inlet pressure).
The run starts with the inflow profile everywhere, as the backward-facing step does: from
rest, the whole 20 D column must be accelerated, which in a weakly compressible fluid at c_s =
10 U needs density differences of L a/c_s² (4 % over a ramp of 5 time units) and tripped the
watch's 5 % band at the inlet. At h = 1.3 dx, fluid particles were pushed through the
cylinder's front face at 10 across (t ≈ 7); at h = 1.6 dx they were not.

Metrics over the window from ``averaging_start`` (default: the second half of the run, after
the shedding has set in): ``cd_mean``, ``cl_rms``, ``cl_amplitude`` and ``strouhal`` (the peak
of the lift's spectrum, :func:`shedding_frequency`), and their relative errors against
``REFERENCE``; per shedding cycle, the drag's mean and the frequency, whose stationarity over
the window (``cd_mean_stationary``, ``strouhal_stationary``) says whether the shedding has
settled, and the mean drag's interval from them (:func:`cycle_statistics`);
``python -m tisph analyze RUN`` recomputes them from ``RUN/forces.csv``. The
expected agreement at the default 10 particles across D is 15 % for St and C_D: the particle
spacing is D/10 (Breuer et al.'s finest grids resolve D by tens of cells more), and the
shortened channel shifts St by a few per cent."""

from __future__ import annotations

import math

import numpy as np

import tisph
from tisph.engine.physics.open_boundary import OpenBoundary
from tisph.services.analysis.body_force import BodyForces, force_coefficients
from tisph.services.geometry import Box, Layout, channel_walls, fill, walls_inside

#: Breuer et al. 2000, blockage 1/8, parabolic inflow, Re = U_max D/nu = 100
REFERENCE = {"strouhal": 0.139, "cd_mean": 1.40}


class ForceHistory:
    """Drag and lift coefficients of the cylinder, sampled on a schedule; checkpointed."""

    def __init__(self, forces: BodyForces, body: int, rho0: float):
        self.forces, self.body, self.rho0 = forces, body, rho0
        self.t, self.cd, self.cl = [], [], []

    def __call__(self, sim) -> None:
        # D = U_max = 1: C = F / (rho0 U_max^2 D / 2)
        c = force_coefficients(self.forces.total()[self.body], self.rho0, 1.0, 1.0)
        self.t.append(sim.time)
        self.cd.append(float(c[0]))
        self.cl.append(float(c[1]))

    def state_dict(self) -> dict:
        return {"t": self.t, "cd": self.cd, "cl": self.cl}

    def load_state_dict(self, d: dict) -> None:
        self.t, self.cd, self.cl = list(d["t"]), list(d["cd"]), list(d["cl"])


def shedding_frequency(t: np.ndarray, c: np.ndarray, lowest: float = 0.05) -> float | None:
    """The frequency of the highest peak above ``lowest`` in the spectrum of c (samples at
    the uniform times t; Hann window, zero-padded eightfold, the peak refined by a parabola
    through its three bins); None unless the record spans three periods of it. The lift of
    weakly compressible SPH carries particle noise and acoustic waves of periods under one
    time unit on top of the shedding (about seven): a spectrum separates them, where
    counting crossings of the mean does not."""
    if len(t) < 16:
        return None
    dt = float(np.median(np.diff(t)))
    c = (c - c.mean()) * np.hanning(len(c))
    f = np.fft.rfftfreq(8 * len(c), dt)
    power = np.abs(np.fft.rfft(c, 8 * len(c))) ** 2
    band = np.nonzero(f > lowest)[0]
    k = int(band[np.argmax(power[band])])
    if 0 < k < len(f) - 1:
        a, b, g = np.log(power[k - 1:k + 2] + 1e-300)
        k = k + 0.5 * (a - g) / (a - 2 * b + g)
    freq = float(k * (f[1] - f[0]))
    return freq if freq * (t[-1] - t[0]) >= 3.0 else None


def shedding_cycles(t: np.ndarray, c: np.ndarray, smoothing: float = 1.0) -> np.ndarray:
    """The times where the lift c, smoothed by a centred moving average over ``smoothing``
    time units, crosses its mean upwards (linear interpolation between samples): the start
    of each shedding cycle. The average removes the particle noise and acoustic waves of
    periods under one time unit and keeps the shedding (period about seven: a centred
    average of width w scales a period-P wave by sinc(w/P) = 0.97 and shifts no phase)."""
    dt = float(np.median(np.diff(t)))
    k = max(1, int(round(smoothing / dt)) | 1)  # odd, so that the average is centred
    if len(c) < k + 2:
        return np.empty(0)
    s = np.convolve(c - c.mean(), np.ones(k) / k, mode="valid")
    ts = t[k // 2: len(t) - k // 2]
    up = np.nonzero((s[:-1] < 0.0) & (s[1:] >= 0.0))[0]
    return ts[up] - s[up] * (ts[up + 1] - ts[up]) / (s[up + 1] - s[up])


def cycle_statistics(t: np.ndarray, cd: np.ndarray, cl: np.ndarray) -> dict:
    """Per shedding cycle of the window (:func:`shedding_cycles`): the frequency 1/T_k and the
    mean drag over the cycle (a whole cycle, so the drag's own oscillation at twice the
    shedding frequency averages out). Their stationarity (a trend, and first half against
    second half, with their serial correlation: ``services/analysis/stats.py``) says whether
    the mean drag and the Strouhal number are results of a developed shedding, and the
    drag's interval is that of the per-cycle means. Fewer than 4 cycles: not judged."""
    from tisph.services.analysis.stats import correlated_mean_interval, stationarity

    starts = shedding_cycles(t, cl)
    freq = 1.0 / np.diff(starts) if len(starts) > 1 else np.empty(0)
    cd_cycles = [float(cd[(t >= a) & (t < b)].mean()) for a, b in zip(starts[:-1], starts[1:])]
    out = {"cycles": len(freq), "cycle_frequencies": freq.tolist(),
           "cycle_cd_means": cd_cycles,
           "strouhal_stationary": stationarity(freq)["stationary"],
           "cd_mean_stationary": stationarity(cd_cycles)["stationary"],
           "cd_mean_interval": None}
    if len(cd_cycles) >= 2:
        out["cd_mean_interval"] = float(correlated_mean_interval(cd_cycles)["half_width"])
    return out


class SquareCylinder(tisph.Scene):
    name = "square-cylinder"
    summary = "2D channel flow past a square cylinder, Re 100, blockage 1/8 (Breuer et al. 2000)"
    reference = "Breuer et al. 2000: St = 0.139, mean C_D = 1.40 at Re = U_max D/nu = 100"
    parameters = {
        "re": tisph.Param(100.0, "Reynolds number U_max D / nu", min=0.0, min_exclusive=True),
        "resolution": tisph.Param(10, "particles across the cylinder side D", "int", min=4,
                                  max=400),
        "blockage": tisph.Param(0.125, "D / H, the channel height H", min=0.05, max=0.5),
        "upstream": tisph.Param(5.0, "inflow boundary to the cylinder centre, in D", min=2.0),
        "downstream": tisph.Param(15.0, "cylinder centre to the outflow boundary, in D",
                                  min=4.0),
        "ramp_time": tisph.Param(0.0, "time over which the inflow speeds up from rest (0: "
                                 "start with the inflow profile everywhere)", min=0.0),
        "sponge_length": tisph.Param(2.0, "outlet sponge layer, in D", min=0.0),
        "averaging_start": tisph.Param(-1.0, "start of the averaging window (-1: t_end/2)",
                                       min=-1.0),
        "sample_interval": tisph.Param(0.05, "sim time between force samples", min=0.0,
                                       min_exclusive=True),
    }
    defaults_override = {"viscosity": "morris", "shifting": True, "shifting_walls": "along",
                         "background_pressure": 0.01, "h_ratio": 1.6}
    metrics_doc = {
        "cd_mean": "mean drag coefficient F_x / (rho U_max^2 D / 2) over the window",
        "cl_rms": "RMS of the lift coefficient about its mean over the window",
        "cl_amplitude": "half the lift coefficient's range over the window",
        "strouhal": "St = f D / U_max, f the lift's shedding frequency",
        "strouhal_error": "relative error of St against Breuer et al. 2000",
        "cd_error": "relative error of the mean C_D against Breuer et al. 2000",
        "averaging_window": "[first, last] force sample of the window (sim time)",
        "cd_mean_stationary": "whether the per-cycle mean drag is stationary over the window "
                              "(null: fewer than 4 shedding cycles)",
        "cd_mean_interval": "95 % half-width of the mean drag from its per-cycle means",
        "strouhal_stationary": "whether the per-cycle shedding frequency is stationary",
        "cycles": "whole shedding cycles in the window",
    }
    t_end_default = 100.0
    cylinder_body_id = 1  # the channel walls are body 0
    snapshot_interval = 5.0
    panel_interval = 20.0

    def half_height(self) -> float:
        return 0.5 / self.params["blockage"]

    def inflow(self, y: np.ndarray) -> np.ndarray:
        return np.clip(1.0 - (y / self.half_height()) ** 2, 0.0, None)

    def build(self):
        p, hh = self.params, self.half_height()
        dx, h = self.spacing_and_h(1.0, p["resolution"])
        layers = self.wall_layer_count(dx, h)
        buffer = math.ceil(2.4 * h / dx) * dx
        x_in, x_out = -p["upstream"], p["downstream"]
        xa, xb = x_in - buffer, x_out + buffer
        cylinder = Box([-0.5, -0.5], [0.5, 0.5])
        lay = Layout(dx)
        fluid = fill(Box([xa, -hh], [xb, hh]), dx, minus=[cylinder])
        for part, kind in ((fluid[:, 0] < x_in, tisph.INLET), (fluid[:, 0] >= x_out,
                           tisph.OUTLET), ((fluid[:, 0] >= x_in) & (fluid[:, 0] < x_out),
                                           tisph.FLUID)):
            lay.add_fluid(fluid[part], kind)
        lay.add_walls(channel_walls(Box([xa, -hh], [xb, hh]), dx, layers))
        self.cylinder_body = lay.add_walls(walls_inside(cylinder, dx, layers))
        assert self.cylinder_body == self.cylinder_body_id
        eos = self.make_eos(self.reference_velocity)
        v = np.zeros_like(lay.x)
        if p["ramp_time"] == 0:  # the inflow profile everywhere (else from rest, ramped up)
            moving = lay.kind != tisph.WALL
            v[moving, 0] = self.inflow(lay.x[moving, 1])
        parts = lay.particles(eos.rho0, v)
        # parked spare particles for the inflow buffer to recycle (in the lower-left wall)
        park = [xa - 0.5 * layers * dx, -hh - 0.5 * layers * dx]
        nspare = max(len(fluid) // 10, 12 * round(2 * hh / dx))
        for k, extra in (("x", np.tile(park, (nspare, 1))), ("v", np.zeros((nspare, 2))),
                         ("rho", np.full(nspare, eos.rho0)), ("p", np.zeros(nspare)),
                         ("m", np.full(nspare, eos.rho0 * dx * dx)),
                         ("kind", np.full(nspare, tisph.SPARE, dtype=np.int32))):
            parts[k] = np.concatenate([parts[k], extra])
        target = np.zeros_like(parts["x"])
        inlet = parts["kind"] == tisph.INLET
        target[inlet, 0] = self.inflow(parts["x"][inlet, 1])
        parts["inlet_target_velocity"] = target
        self.body = np.concatenate([lay.body, np.full(nspare, -1, dtype=np.int32)])
        boundary = OpenBoundary(x_in, x_out, buffer, eos.rho0, ramp_time=p["ramp_time"],
                                min_outflow_speed=0.2,
                                park=park, outlet_density="reference",
                                sponge_length=p["sponge_length"], sponge_rate=20.0,
                                inlet_density="fluid_mean")
        wall = self.make_wall(dx, self.reference_velocity)
        effects = self.fluid_effects(1.0 / p["re"], wall, None, [boundary])
        pad = layers * dx + 2 * h
        domain = tisph.Domain([xa - pad, -hh - pad], [xb + pad, hh + pad], [False, False])
        self.region = ([xa - dx, -hh], [xb + dx, hh])
        return self.spec(dx, h, domain, parts, eos, effects, wall=wall)

    def solids(self):
        hh, big = self.half_height(), 1e6
        return [([-0.5, -0.5], [0.5, 0.5]), ([-big, hh], [big, big]),
                ([-big, -big], [big, -hh])]

    def fluid_region(self):
        return self.region

    def callbacks(self, sim, out_dir):
        self.history = ForceHistory(BodyForces(sim.model, self.body), self.cylinder_body,
                                    sim.model.eos.rho0)
        return [tisph.Callback(self.history, tisph.TimeInterval(self.params["sample_interval"]),
                               name="forces")]

    def metrics(self, sim) -> dict:
        return self.coefficients(sim.t_end)

    def coefficients(self, t_end: float) -> dict:
        """The metrics from the force history, over the window from ``averaging_start``."""
        start = self.params["averaging_start"]
        start = 0.5 * t_end if start < 0 else start
        t = np.asarray(self.history.t)
        use = t >= start - 1e-9
        if use.sum() < 2:
            raise tisph.TooShortError(f"fewer than 2 force samples after t = {start:g}")
        t, cd, cl = t[use], np.asarray(self.history.cd)[use], np.asarray(self.history.cl)[use]
        f = shedding_frequency(t, cl)
        out = {"cd_mean": float(cd.mean()), "cl_rms": float(np.sqrt(np.mean((cl - cl.mean())
                                                                          ** 2))),
               "cl_amplitude": float(0.5 * (cl.max() - cl.min())),
               "strouhal": None if f is None else float(f),  # D = U_max = 1
               "averaging_window": [float(t[0]), float(t[-1])]}
        cyc = cycle_statistics(t, cd, cl)
        out.update({k: cyc[k] for k in ("cycles", "cd_mean_stationary", "cd_mean_interval",
                                        "strouhal_stationary")})
        out["cd_error"] = (out["cd_mean"] - REFERENCE["cd_mean"]) / REFERENCE["cd_mean"]
        out["strouhal_error"] = (None if f is None else
                                 (out["strouhal"] - REFERENCE["strouhal"]) / REFERENCE["strouhal"])
        if f is None:
            why = f"no 3 shedding cycles in the window t = {t[0]:.4g}..{t[-1]:.4g}"
            out["metrics_null"] = {"strouhal": why, "strouhal_error": why}
        return out

    def finish(self, sim, run_dir, watch=None) -> dict:
        if run_dir is not None:
            rows = zip(self.history.t, self.history.cd, self.history.cl)
            with open(f"{run_dir}/forces.csv", "w") as f:
                f.write("t,cd,cl\n" + "".join(f"{a:.6g},{b:.6g},{c:.6g}\n" for a, b, c in rows))
        return {}

    def analyze(self, run_dir) -> dict:
        """The metrics again from ``RUN/forces.csv`` (``python -m tisph analyze RUN``)."""
        import json

        d = np.loadtxt(f"{run_dir}/forces.csv", delimiter=",", skiprows=1, ndmin=2)
        self.history = ForceHistory(None, self.cylinder_body_id, 1.0)
        self.history.t, self.history.cd, self.history.cl = (list(col) for col in d.T)
        with open(f"{run_dir}/scene.json") as f:
            return self.coefficients(float(json.load(f)["t_end"]))


if __name__ == "__main__":
    r = tisph.run(SquareCylinder, out="runs/square_cylinder", quiet=False)
    print({k: r.metrics[k] for k in SquareCylinder.metrics_doc})
