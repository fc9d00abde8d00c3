"""Backward-facing step of Ting, Prakash, Cleary & Thompson (2006), after Kim, Kline &
Johnston (1980) and Speziale & Ngo (1988).

Geometry (non-dimensional, H2 = 1, U = 1): expansion ratio H2/H1 (default 3/2), step height
h = H2 − H1 = 1/3. The step corner is at x = 0; downstream the channel is 0 ≤ y ≤ 1, upstream
h ≤ y ≤ 1. The inlet channel is ``inlet_length`` step heights long (default 4 h: the
developed profile is imposed there, and the step's pressure field reaches about one channel
height upstream), the downstream channel ``outlet_length`` step heights (default 30 h, more
than four times the expected reattachment length 7 h, so that the pressure outlet does not
pull on the bubble and the secondary bubbles behind it fit). Lengths are reported in step
heights x/h, as Kim et al. and the paper's Table 1 do.

Re = U H2/ν = 132,000 by default, U the mean inlet centre-line velocity. The inlet profile
is the 1/7 power law of a fully developed turbulent channel (``inlet_profile=power``),
optionally parabolic (laminar) or uniform, with 5 % synthetic inflow turbulence (random
Fourier modes, ``inflow_turbulence``; Kim et al.'s inflow was a turbulent channel). Without
it the shear layer leaves the step laminar and the bubble is too long: at the default
resolution x_R/h = 8.40 ± 0.61 without, 7.07 ± 1.46 with (measured, t = 40). The modes'
wavelengths are physical lengths (``turbulence_min_length``–``turbulence_length`` × H1), so
every resolution sees the same inflow.

The SPS filter width is Δ = h as in the paper (``filter_width`` in smoothing lengths), or a
fixed physical length with ``filter_length`` (in step heights), so that the modelled stresses
do not vanish as dx → 0. Measured (README, Table 1): the bubble still lengthens with
resolution at fixed Δ (+17 % from 13k to 43k at Δ = 0.35 h), and with the neighbour count
(h = 1.6 dx: +33 % at 13k).

Effects: continuity (eq. 2), Tait EOS (eq. 4–5, c_s = 10 U), momentum with Cleary's
viscosity (eq. 3), the Smagorinsky SPS eddy viscosity (eq. 6–7, ``closure=sps``) and the log-law
wall functions (eq. 8–9, ``wall_function``), δ-SPH, walls
(generalised by default, ``wall=repulsive`` for the paper's Lennard-Jones boundary force).

Metrics: ``reattachment_length`` (x/h, mean field), ``reattachment_interval`` (95 % batch
means), ``instantaneous_reattachment`` (range of the time series), ``separation_points``
(per wall, x/h), ``density_variation`` = max |ρ/ρ0 − 1| of the fluid, ``mass_flux_balance``
(relative difference of mass in and out over the averaging window), ``averaging_start``.
"""

import math
from dataclasses import dataclass, field

import numpy as np

from tisph.base.errors import UserError
from tisph.cases.base import AccuracyLadder, Scene, as_domain
from tisph.cases.bfs.cost import run_estimate, step_time_step
from tisph.cases.bfs.lattice import buffer_length, step_lattice
from tisph.cases.bfs.parameters import STEP_METRICS, STEP_PARAMETERS
from tisph.cases.bfs.walls import StepWalls
from tisph.engine.fields.state import FLUID, INLET, OUTLET, SPARE, WALL
from tisph.engine.physics.k_epsilon import hydraulic_diameter, inflow_length, inflow_turbulence
from tisph.engine.physics.open_boundary import OpenBoundary, ParabolicDamping, PowerLawDamping
from tisph.engine.physics.wall_function import WallFunction
from tisph.engine.simulation import Callback, TimeInterval

PRESETS = {"40k": 40062, "160k": 160122, "360k": 360482}


@dataclass
class StepRunState:
    """What one run of the step keeps (``Simulation.scene_state``): its geometry, its open
    boundary (the mass fluxes), the accumulators its callbacks fill and its ``finish``
    reads, and the record of fluxes. On the run, so that one scene object can be run twice."""

    geometry: dict
    open_boundary: OpenBoundary
    mean_field: object
    density_stats: object
    flux_history: list = field(default_factory=list)
    #: the laminar step's wall-shear accumulators, by wall
    wall_shear: dict = field(default_factory=dict)


class BackwardFacingStep(Scene):
    name = "bfs"

    @classmethod
    def accuracy_ladder(cls, quick: bool) -> AccuracyLadder | None:
        """Reattachment length against the scene's reference (Kim et al.: 7.0 step
        heights), averaged over the second half of each run: a ladder run is too short
        for the step's own averaging start."""
        t_end = 4.0 if quick else 30.0
        return AccuracyLadder(
            "reattachment_error", (9, 12, 15, 18) if quick else (12, 18, 24, 30), t_end,
            ({"closure": "none", "wall_function": False}, {"closure": "none"},
             {"wall_function": False},
             {"wall": "repulsive"}, {"cs": 0.12}),
            {"averaging_start": t_end / 2})
    #: the end time of the run, known once check_t_end has seen it (validate reads it)
    _t_end: float | None = None
    summary = "turbulent backward-facing step, Re 132,000 (Ting et al. 2006; Kim et al. 1980)"
    reference = "Kim, Kline & Johnston 1980: mean reattachment 7.0 +- 1 h"
    parameters = STEP_PARAMETERS
    # a background pressure of rho0 c_s^2/100 (twice the jet's dynamic pressure) keeps the
    # pressure positive in vortex cores: without it, voids opened in the shear layer (seen at
    # t ~ 8 at the default resolution)
    # the paper's scheme: Cleary's viscous term (eq. 3) and the Smagorinsky SPS closure
    # (eq. 6-7) with Delta = h
    defaults_override = {"density_band": 0.05, "background_pressure": 0.01, "closure": "sps",
                         "viscosity": "cleary"}
    metrics_doc = STEP_METRICS
    # from the developed state at t = 200 (initial_state=auto, cases/bfs/developed.py), a
    # window of 95 time units after its relaxation; from rest, the same end time
    t_end_default = 300.0
    reference_velocity = 1.0
    energy_source = True
    panel_interval = 8.0
    snapshot_interval = 4.0

    # ------------------------------------------------------------ geometry
    @property
    def h_step(self) -> float:
        return 1.0 - 1.0 / self.params["expansion_ratio"]

    def spacing(self) -> float:
        r = self.params["resolution"]
        hs = self.h_step
        k = max(2, round(hs * r))  # particles across the step: an integer, walls aligned
        return hs / k

    def validate(self) -> None:
        hs = self.h_step
        if self.params["closure"] == "k_epsilon" and not self.params["wall_function"]:
            raise UserError("closure=k_epsilon takes its wall values from the log-law wall "
                            "functions: set wall_function=on", param="params")
        if self.params["closure"] == "k_epsilon" and not self.params["inflow_turbulence"] > 0:
            raise UserError("closure=k_epsilon takes its inflow k from inflow_turbulence: set "
                            "it above 0", param="params")
        if hs * self.params["resolution"] < 2:
            raise UserError(f"resolution {self.params['resolution']} leaves fewer than 2 "
                            f"particles across the step (h = {hs:.3g}); raise it",
                            param="resolution")
        rows = (1.0 - hs) / self.spacing()
        if rows < 4 - 1e-9:
            raise UserError(f"resolution {self.params['resolution']} leaves {rows:.1f} "
                            f"particles across the inlet channel (H1 = {1 - hs:.3g}); at least "
                            "4 carry an inflow profile: raise the resolution or lower "
                            "expansion_ratio", param="resolution")
        st = self.params["averaging_start"]
        t_end = self._t_end  # set by check_t_end, None at construction
        if st >= 0 and t_end is not None and st >= t_end:
            raise UserError("averaging_start must come before t_end")

    def check_t_end(self, t_end: float) -> None:
        self._t_end = t_end
        st = self.params["averaging_start"]
        if st >= 0 and st >= t_end:
            raise UserError(f"--set averaging_start={st} is not before --t-end {t_end}; "
                            "average over a window that ends after it starts")

    def initial_state_source(self, t_end: float) -> str | None:
        """The shipped developed state, under ``initial_state`` (``cases/bfs/developed.py``)."""
        from tisph.cases.bfs.developed import developed_source

        return developed_source(self.name, self.params, t_end)

    def set_resolution(self, resolution, particles) -> None:
        """``--particles 40k|160k|360k`` are the paper's N = 40,062 / 160,122 / 360,482."""
        if particles is not None and str(particles).lower() in PRESETS:
            self.target_particles = PRESETS[str(particles).lower()]
            self.params["resolution"] = self.resolution_for(self.target_particles)
            self.validate()
            return
        super().set_resolution(resolution, particles)

    def particle_count(self) -> int:
        return len(self.geometry()[0])

    def fluid_boxes(self):
        p = self.params
        hs = self.h_step
        x0 = -p["inlet_length"] * hs
        x1 = p["outlet_length"] * hs
        return x0, x1

    def geometry(self):
        """Particle positions and kinds: inlet buffer, fluid, outlet buffer, walls
        (``cases/bfs/lattice.py``); the spares are added by :meth:`build`."""
        dx = self.spacing()
        h = self.params["h_ratio"] * dx
        x_in, x_out = self.fluid_boxes()
        return step_lattice(self.h_step, dx, h, self.wall_layer_count(dx, h), x_in, x_out)

    def inlet_velocity(self, y: np.ndarray) -> np.ndarray:
        """u(y) in the inlet channel h <= y <= 1: U (2d/H1)^(1/n) with d the wall distance
        (the 1/7 power law for n = 7), U 4η(1−η) (parabolic) or U (uniform)."""
        hs = self.h_step
        h1 = 1.0 - hs
        eta = np.clip((y - hs) / h1, 0.0, 1.0)
        prof = self.params["inlet_profile"]
        if prof == "power":
            d = np.minimum(eta, 1.0 - eta)
            return (2.0 * d) ** (1.0 / self.params["power_law"])
        if prof == "parabolic":
            return 4.0 * eta * (1.0 - eta)
        return np.ones_like(y)

    def turbulence_damping(self):
        """How the inflow turbulence falls to zero at the inlet walls: linearly in the wall
        distance, written in the target velocity of the inlet profile (none for a uniform
        one, which has no wall layer)."""
        prof = self.params["inlet_profile"]
        if prof == "power":
            return PowerLawDamping(self.params["power_law"], self.reference_velocity)
        if prof == "parabolic":
            return ParabolicDamping(self.reference_velocity)
        return None

    def kinematic_viscosity(self) -> float:
        """ν = U H2/Re (U the inlet centre-line velocity, H2 = 1)."""
        return self.reference_velocity / self.params["re"]

    def bulk_velocity(self) -> float:
        y = np.linspace(self.h_step, 1.0, 2001)
        return float(np.trapezoid(self.inlet_velocity(y), y) / (1.0 - self.h_step))

    # ------------------------------------------------------------ model
    def build(self):
        p = self.params
        x, kind, geo = self.geometry()
        dx, h = geo["dx"], geo["h"]
        nf = int(np.sum(kind != WALL))
        nspare = max(int(p["spare_fraction"] * nf), self.spare_minimum(dx))
        park = self.park_point(geo)
        x = np.concatenate([x, np.tile(park, (nspare, 1))])
        kind = np.concatenate([kind, np.full(nspare, SPARE)])
        n = len(x)
        d = self.dim
        eos = self.make_eos(self.reference_velocity)
        v = np.zeros((n, d))
        fl = (kind == FLUID) | (kind == INLET) | (kind == OUTLET)
        # initial field: the inlet profile continues over the step as a jet, still fluid
        # below it (mass-consistent, no suction at the step face)
        v[fl, 0] = np.where(x[fl, 1] >= self.h_step, self.inlet_velocity(x[fl, 1]), 0.0)
        if p["ramp_time"] > 0:
            v[:] = 0.0  # start from rest and ramp the inflow
        target = np.zeros((n, d))
        target[kind == INLET, 0] = self.inlet_velocity(x[kind == INLET, 1])
        normal = np.concatenate([geo["normal"], np.zeros((nspare, d))])
        depth = np.concatenate([geo["depth"], np.zeros(nspare)])
        parts = {"x": x, "v": v, "rho": np.full(n, eos.rho0), "p": np.zeros(n),
                 "m": np.full(n, eos.rho0 * dx ** d), "kind": kind.astype(np.int32),
                 "inlet_target_velocity": target}
        if p["wall_function"]:  # the wall function's fields
            parts.update(wall_normal=normal, wall_depth=depth)
        nu = self.kinematic_viscosity()
        wall = self.make_wall(dx, self.reference_velocity)
        extra = []
        if p["wall_function"]:
            extra.append(WallFunction(nu, eos.rho0, geo["layers"], p["wall_function_mode"],
                                      p["wall_function_iterations"]))
        open_boundary = OpenBoundary(geo["x_in"], geo["x_out"], geo["buffer"], eos.rho0,
                                     ramp_time=p["ramp_time"],
                                     min_outflow_speed=p["min_outflow_speed"],
                                     park=park, outlet_density=p["outlet_density"],
                                     sponge_length=p["sponge_length"] * self.h_step,
                                     sponge_rate=p["sponge_rate"],
                                     inflow_turbulence=p["inflow_turbulence"],
                                     turbulence_scales=self.turbulence_scales(dx),
                                     u_ref=self.reference_velocity, seed=p["seed"],
                                     turbulence_damping=self.turbulence_damping(),
                                     inlet_density=p["inlet_density"])
        extra.append(open_boundary)
        if p["volume_relaxation"] > 0:
            from tisph.engine.physics.volume import VolumeConstraint

            extra.append(VolumeConstraint(p["volume_relaxation"]))
        effects = self.fluid_effects(nu, wall, None, extra,
                                     viscous_walls=not p["wall_function"])
        spec = self.spec(dx, h, self.domain(geo), parts, eos, effects, wall=wall)
        spec.scene_data["geometry"] = geo
        return spec

    def spare_minimum(self, dx: float) -> int:
        """The fewest parked spares: twelve inflow columns' worth (a column is 1/dx
        particles across H2)."""
        return 12 * round(1.0 / dx)

    def park_point(self, geo: dict) -> list[float]:
        """Where spares wait: inside the walls' lattice below the inflow buffer's start, in
        no fluid particle's support."""
        dx = geo["dx"]
        return [geo["xa"] - 0.5 * geo["layers"] * dx, -0.5 * geo["layers"] * dx]

    def domain(self, geo: dict):
        """The neighbour search's box: the lattice and its walls, two smoothing lengths
        beyond; no periodic axis."""
        dx, h, lay = geo["dx"], geo["h"], geo["layers"]
        lo = [geo["xa"] - lay * dx - 2 * h, -lay * dx - 2 * h]
        hi = [geo["xb"] + lay * dx + 2 * h, 1.0 + lay * dx + 2 * h]
        return as_domain(lo, hi, [False, False])

    def turbulence_scales(self, dx: float) -> tuple:
        """Wavelengths of the inflow modes: from ``turbulence_min_length`` × H1 to
        ``turbulence_length`` × H1, physical lengths, so that the inflow the step sees is the
        same at every resolution (with a band tied to dx, a finer run spreads the same RMS
        over more small modes, which decay before the step, and its shear layer is forced
        less). Never below 4 dx (the smallest the particles carry without acoustic noise: at
        12 across H2, modes of 2 dx pumped the inlet density out of its band at t ≈ 13); the
        top at least 8 dx. The default 0.2 H1 is 4 dx at the default 30 across H2."""
        h1 = 1.0 - self.h_step
        small = max(self.params["turbulence_min_length"] * h1, 4.0 * dx)
        big = max(self.params["turbulence_length"] * h1, 8.0 * dx, 2.0 * small)
        return (small, big)

    def solids(self):
        hs = self.h_step
        big = 1e6
        return [([-big, 1.0], [big, big]), ([-big, -big], [big, 0.0]),
                ([-big, -big], [0.0, hs])]

    def fluid_region(self):
        x_in, x_out = self.fluid_boxes()
        dx = self.spacing()
        lb = buffer_length(dx, self.params["h_ratio"] * dx)
        return ([x_in - lb - dx, 0.0], [x_out + lb + dx, 1.0])

    def wall_geometry(self) -> StepWalls:
        """The step's walls for the mixing length and k–ε (``cases/bfs/walls.py``)."""
        return StepWalls(self.h_step)

    def turbulence_reference(self) -> tuple[float, float]:
        """k–ε's inflow (and initial) k and ε: ``inflow_turbulence`` of U, length 0.07 D_h of
        the inlet channel (D_h = 2 H1)."""
        return inflow_turbulence(self.params["inflow_turbulence"], self.reference_velocity,
                                 inflow_length(hydraulic_diameter(1.0 - self.h_step, None)))

    def filter_delta(self, h: float) -> float:
        """The SPS filter width Δ (paper eq. 7): ``filter_length`` step heights when set, else
        ``filter_width`` smoothing lengths (the paper's Δ = h)."""
        p = self.params
        if p["filter_length"] > 0:
            return p["filter_length"] * self.h_step
        return p["filter_width"] * h

    def estimated_dt(self) -> tuple[float, str]:
        """The time step the run will mostly take, and the criterion that sets it
        (``cases/bfs/cost.py``)."""
        dx = self.spacing()
        return step_time_step(self.params, dx, self.reference_velocity,
                              self.kinematic_viscosity(),
                              self.filter_delta(self.params["h_ratio"] * dx))

    def estimate(self, t_end: float) -> str:
        return run_estimate(len(self.geometry()[0]), *self.estimated_dt(), t_end,
                            self.name)

    # ------------------------------------------------------------ outputs
    def mean_grid(self, g: dict):
        """The mean field's grid over the fluid between the buffers of geometry ``g``."""
        hs = self.h_step
        dxg = g["dx"] * self.params["grid_spacing"]
        nx = int(round((g["x_out"] - g["x_in"]) / dxg))
        ny = int(round(1.0 / dxg))
        xs = g["x_in"] + (np.arange(nx) + 0.5) * (g["x_out"] - g["x_in"]) / nx
        ys = (np.arange(ny) + 0.5) / ny
        gx, gy = np.meshgrid(xs, ys)
        mask = (gx >= 0) | (gy >= hs)
        return xs, ys, mask

    def mean_grid_extra(self, geo: dict) -> dict:
        """More of the mean field's grid than :meth:`mean_grid` gives (a 3D step's
        spanwise nodes); none in 2D."""
        return {}

    def probe_points(self) -> np.ndarray:
        hs = self.h_step
        return np.array([[2 * hs, 0.5 * hs], [4 * hs, 0.5 * hs], [6 * hs, 0.5 * hs],
                         [8 * hs, 0.5 * hs], [4 * hs, 1.5 * hs]])

    def callbacks(self, sim, out_dir):
        """The run's accumulators, in a :class:`StepRunState` on ``sim.scene_state``: the
        mean field, the density statistics and the mass fluxes through the buffers."""
        from tisph.services.analysis.averaging import MeanFieldAccumulator
        from tisph.services.analysis.density import DensityStatistics

        geo = sim.model.spec.scene_data["geometry"]
        ob = next(e for e in sim.model.effects if isinstance(e, OpenBoundary))
        xs, ys, mask = self.mean_grid(geo)
        st = StepRunState(geo, ob,
                          MeanFieldAccumulator(sim.model, xs, ys, mask, self.probe_points(),
                                               self.params["batch_span"],
                                               **self.mean_grid_extra(geo)),
                          DensityStatistics(sim.model, sim.model.eos.rho0))
        sim.scene_state = st

        def record_flux(sim):
            st.flux_history.append((sim.time, ob.total_in, ob.total_out))

        return [Callback(st.mean_field, TimeInterval(self.params["sample_interval"]),
                         name="mean_field"),
                Callback(st.density_stats, TimeInterval(0.5), name="density_statistics"),
                Callback(record_flux, TimeInterval(self.params["sample_interval"]),
                         name="mass_flux")]

    def metrics(self, sim) -> dict:
        return {}

    def averaging_start(self, sim) -> float:
        st = self.params["averaging_start"]
        if st >= 0:
            return st
        from tisph.services.analysis.stats import statistically_steady

        mf = sim.scene_state.mean_field
        if len(mf.probe_t) < 20:  # too short to judge: all of it, less a relaxation
            late = self.relaxed_after(sim)
            return late if mf.probe_t and mf.probe_t[-1] > late else self.started_at(sim)
        t = np.asarray(mf.probe_t)
        u = np.asarray(mf.probe_u)
        origin = self.started_at(sim)  # the record's origin
        starts = []
        for k in range(u.shape[1]):
            try:
                res = statistically_steady(t, u[:, k])
            except ValueError:  # too short a record to judge: average the second half
                res = {}
            starts.append(res["t_start"] if res.get("steady")
                          else origin + 0.5 * (t[-1] - origin))
        start = max(float(max(starts)), self.params["transient_time"],
                    self.relaxed_after(sim))
        return min(start, origin + 0.75 * (float(t[-1]) - origin))

    @staticmethod
    def started_at(sim) -> float:
        """The time the run started at: 0, or the time of the state it started from."""
        start = sim.records.get("init_from")
        return float(start[0]["source_time"]) if start else 0.0

    def relaxed_after(self, sim) -> float:
        """The earliest averaging start of a run started from another state: that state's
        time plus ``relaxation_time`` (0 for a run from the scene's own initial state)."""
        if not sim.records.get("init_from"):
            return 0.0
        return self.started_at(sim) + self.params["relaxation_time"]

    def finish(self, sim, run_dir, watch=None) -> dict:
        """Reattachment, separation points, profiles, streamlines; files into ``run_dir``."""
        from tisph.cases.bfs.report import analyse_mean_field

        st = sim.scene_state
        t0 = self.averaging_start(sim)
        out = analyse_mean_field(self, self.analysed_mean_field(st.mean_field), t0, run_dir,
                                 st.flux_history, self.mean_field_extra(sim))
        ob = st.open_boundary
        out["mass_in"] = ob.total_in
        out["mass_out"] = ob.total_out
        out["averaging_start"] = t0
        for e in sim.model.effects:
            out.update(e.diagnostics())
        if watch is not None:
            out["density_variation"] = watch.max_density_variation
        out.update(st.density_stats.summary(t0, self.h_step))
        out["length_unit"] = "step height h (x/h); x = 0 at the step, y = 0 lower wall"
        return out

    def analysed_mean_field(self, mean_field):
        """The (x, y) mean field the step's analysis reads: the accumulator itself in 2D."""
        return mean_field

    def mean_field_extra(self, sim) -> dict:
        """Arrays a scene adds to ``mean_field.h5`` for its own re-analysis (none here)."""
        return {}

    def analyze(self, run_dir) -> dict:
        """Reattachment, separation points, profiles and streamlines again from the run's
        ``mean_field.h5`` (the batched accumulators, probes, wall rows and mass fluxes)."""
        from tisph.cases.bfs.report import reanalyse_run

        return reanalyse_run(self.h_step, run_dir)

    def reference_reattachment(self) -> float | None:
        """The published mean reattachment length x_R/h this case is compared against:
        Kim, Kline & Johnston 1980's 7.0 for the turbulent step."""
        return 7.0

    def reference_error(self, metric: str, metrics: dict) -> float:
        """``reattachment_error``: |x_R − reference|/reference (:meth:`reference_reattachment`),
        from ``reattachment_length`` when the metrics do not carry it already."""
        if metric != "reattachment_error" or metrics.get(metric) is not None:
            return super().reference_error(metric, metrics)
        xr, ref = metrics.get("reattachment_length"), self.reference_reattachment()
        if xr is None or ref is None or not math.isfinite(xr):
            return float("nan")
        return abs(xr - ref) / ref
