"""3D dam break against a box: SPHERIC benchmark 2, the MARIN experiment of Kleefsman,
Fekken, Veldman, Iwanowski & Buchner 2005 (J. Comput. Phys. 206:363), as the SPHERIC
test-case 2 data sheet (Issa & Violeau 2006, release 1.1, Figs. 6-7) dimensions it.

Geometry (m; ``docs/references.md``, "3D dam break", for each figure and its source): a tank
3.22 × 1.0 × 1.0 (x along it, y across, z up; gravity −9.81 e_z), closed on five sides and
open at the top; the water column fills its reservoir end, 1.992 ≤ x ≤ 3.22, across its full
width, 0.55 deep; a box 0.161 × 0.403 × 0.161 (x × y × z) stands on the floor at
0.6635 ≤ x ≤ 0.8245, centred across (0.2985 ≤ y ≤ 0.7015: the sheet's 0.295 m side gaps and
0.403 m width add to 0.993 m, not 1, and are read as centred). The water runs towards −x and
meets the box face x = 0.8245. Gauges H1-H4 at x = 0.496, 0.992, 1.488, 2.638 on the centre
line (H4 in the reservoir); sensors P1-P4 on that face at z = 0.021 + 0.04 k, P5-P8 on the
top 0.021 + 0.04 k behind its edge, all 0.176 m from the box's low-y side (Fig. 7; not on the
centre line). Every length is rounded to whole spacings dx = 1/``resolution`` on one
cell-centred lattice (the box face nearest to 0.8245, the column length and depth, the tank
length); probes and gauges follow the as-built faces.

Walls and start: as ``dam-break`` (2D): ⌈2h/dx⌉ layers of generalised wall particles
(Adami, Hu & Adams 2012) with the hydrostatic term of their eq. 27; the box is solid wall
lattice; the column starts at rest and hydrostatic, p = ρ0 g (H − z), ρ by the inverse Tait
equation, m = ρ dx³. Effects: continuity, Tait EOS with c_s = ``cs_factor`` √(2gH), δ-SPH,
Cleary viscosity (``nu``, water's 10⁻⁶ m²/s), gravity; c_s = 20 √(2gH) by default (the
jet up the box face runs at twice √(2gH)); ρ0 = 1000 kg/m³, so pressures are in
Pa. ``obstacle=off`` removes the box; ``span_periodic=on`` (with it off) makes y periodic, no
side walls: the flow is then 2D and its surge front should follow the 2D ``dam-break``'s.

Read-outs (every ``sample_interval`` s, into ``probes.csv``): a gauge's height is the highest
z on its vertical where the kernel sum of the fluid volumes reaches ½ (the free surface of a
flat layer; spray does not count), a sensor's pressure the Shepard interpolation of the
fluid pressure ``probe_offset`` smoothing lengths in front of its face (the MeasureTool form
of DualSPHysics: the fluid alone is interpolated, so the point must lie in the fluid; at one
h the support reaches a full h into the fluid beyond the cut, and along the face, where the
hydrostatic gradient runs, the Shepard estimate has no first-order error). Metrics: P1's
peak against the experiment's 11.2 kPa = 2.08 ρgH at 0.415 s, P1's rise time, H2's RMS
error against the experiment's record (``dam_break_3d_probes``).

Limits (``docs/results.md``, "3D dam break"): the box must be two kernel supports thick
(resolution ≥ 35 at h = 1.3 dx), or its wall particles mix the pressures of opposite faces
and fluid is pushed into it (seen at resolutions 20 and 25); at 35 the run goes unstable at
t ≈ 0.51 s, when the suction of the flow separating at the box's top edges draws a particle
into it, so the default ends at 0.5 s, just past P1's peak; the sensors' SPH pressures are
spiky (no pressure filter), the peak a single-sample maximum.
"""

from __future__ import annotations

import math

import numpy as np

from tisph.base.errors import UserError
from tisph.base.params import Param
from tisph.cases.base import Scene, as_domain
from tisph.cases.dam_break_3d_probes import (
    BOX_CENTRE_X,
    BOX_SIZE,
    EXP_H,
    GAUGE_X,
    SENSOR_SIDE_OFFSET,
    SENSOR_STEPS,
    record_metrics,
    shepard_pressure,
    surface_height,
)
from tisph.cases.hydrostatic import hydrostatic_start
from tisph.cases.surge_front import front, front_metrics, history
from tisph.engine.fields.state import FLUID
from tisph.engine.physics.kernel import make_kernel
from tisph.engine.simulation import Callback, IterationInterval, TimeInterval
from tisph.services.geometry import Box, Layout, fill, lattice, walls_around, walls_inside

PROBES = [f"P{k}" for k in range(1, 9)]
GAUGES = [f"H{k}" for k in range(1, 5)]


class DamBreak3D(Scene):
    name = "dam-break-3d"
    summary = ("3D dam break against a box (SPHERIC benchmark 2, Kleefsman et al. 2005): "
               "pressures P1-P8 and heights H1-H4 vs the MARIN experiment")
    reference = ("Kleefsman et al. 2005, J. Comput. Phys. 206:363; SPHERIC test-case 2 "
                 "(Issa & Violeau 2006) and its experimental data")
    dim = 3
    parameters = {
        "resolution": Param(35, "particles across the 1 m tank width (dx = 1/resolution m; "
                            "35: the coarsest that holds the box)",
                            "int", min=4, max=400),
        "obstacle": Param(True, "the box in the tank", "onoff"),
        "span_periodic": Param(False, "y periodic, no side walls (with obstacle=off: the 2D "
                           "dam break)", "onoff"),
        "tank_length": Param(3.22, "tank length (column_length: the column fills the tank, "
                             "still water)", min=0.0, min_exclusive=True, unit="m"),
        "tank_width": Param(1.0, "tank width", min=0.0, min_exclusive=True, unit="m"),
        "tank_height": Param(1.0, "tank wall height", min=0.0, min_exclusive=True,
                             unit="m"),
        "column_length": Param(1.228, "water column length along x", min=0.0,
                               min_exclusive=True, unit="m"),
        "column_height": Param(0.55, "water depth H", min=0.0, min_exclusive=True,
                               unit="m"),
        "g": Param(9.81, "gravity", min=0.0, min_exclusive=True, unit="m/s^2"),
        "nu": Param(1e-6, "kinematic viscosity (water: 1e-6)", min=0.0, unit="m^2/s"),
        "sample_interval": Param(0.002, "time between gauge and sensor samples (the "
                                 "experiment: 0.001)", min=0.0, min_exclusive=True,
                                 unit="s"),
        "probe_offset": Param(1.0, "sensor points in front of their face, in smoothing "
                              "lengths", min=0.0, max=2.0),
        "front_every": Param(5, "surge-front sampling interval in steps (span_periodic=on)",
                             "int", min=1),
        "front_band": Param(2.0, "particles closer than this many spacings to the floor "
                            "count for the surge front", min=0.5, max=10.0),
    }
    # Cleary's term as the 2D scene; c_s = 20 √(2gH): the jet up the box face reaches
    # 6.7 m/s = 2 √(2gH) (measured at resolution 35), and at c_s = 10 √(2gH) its separation at
    # the box's top edge pulls the density below the 5 % band (−5.2 % at t = 0.45 s)
    defaults_override = {"viscosity": "cleary", "cs_factor": 20.0}
    metrics_doc = {
        "p1_peak": "largest P1 pressure sampled (Pa)",
        "p1_peak_rgh": "the same in units of rho0 g H, H = 0.55 m (experiment: 2.08)",
        "p1_peak_time": "its time (s; experiment: 0.415)",
        "p1_peak_ratio_exp": "p1_peak over the experiment's 11,239 Pa",
        "p1_rise_time": "first time P1 >= rho0 g H / 2 (s)",
        "p1_rise_error": "p1_rise_time minus the experiment's 0.395 s",
        "h2_rms_error": "RMS of H2 - H2_exp (m) at the experiment's 0.1 s table up to t_end",
        "gauges_final": "H1-H4 at t_end (m)",
        "mass_error": "relative change of the total fluid mass",
        "density_variation": "max |rho/rho0 - 1| of the fluid at t_end",
        "geometry": "the as-built tank, column and box (m)",
        "surge_front_error": "span_periodic=on, column twice as high as long (Martin & "
                             "Moyce's n^2 = 2): max relative error of z/a against Martin & "
                             "Moyce 1952 at their times up to t_end (z from the column's back "
                             "wall, a the column length)",
        "surge_front_rms": "RMS of the same relative errors",
        "surge_front_error_ko": "the same against Koshizuka & Oka 1996",
        "surge_front_rms_ko": "RMS of the same relative errors",
        "front_at_reference": "(T, z_mm/a, z_sph/a) at Martin & Moyce's times",
        "surge_front": "span_periodic=on: (T, z/a) history, T = t sqrt(2g/a)",
    }
    # the P1 impact (rise 0.395 s, peak 0.415 s). Past t = 0.51 s the default run stops
    # unstable: the suction where the flow separates at the box's top edges draws fluid
    # particles into the box (the generalised wall extrapolates the negative pressure);
    # the experiment's record runs to 6 s
    t_end_default = 0.5
    snapshot_interval = 0.5
    energy_source = True

    # ------------------------------------------------------------ geometry
    def spacing(self) -> float:
        return 1.0 / self.params["resolution"]

    def cells(self) -> dict:
        """The geometry in whole cells of dx, cell i spanning x0 + [i, i + 1] dx: the dry end
        wall at i = 0, the gate (the column's front, x = tank_length − column_length) at
        i = nG, exact, the reservoir end at nL = nG + nC; the box's wet face a whole
        number of cells in front of the gate, nearest to the 1.1675 m the water runs before
        it meets the box (the distance the impact time hangs on); the box x cells
        [bx0, bx1), y [by0, by1), nB high; the tank nW wide and nT high, the column nH
        deep."""
        p, dx = self.params, self.spacing()
        c = {k: max(1, int(round(p[v] / dx))) for k, v in
             (("nW", "tank_width"), ("nT", "tank_height"), ("nC", "column_length"),
              ("nH", "column_height"))}
        gate = p["tank_length"] - p["column_length"]
        c["nG"] = int(round(gate / dx))
        c["nL"] = c["nG"] + c["nC"]
        c["x0"] = gate - c["nG"] * dx
        bx1 = c["nG"] - int(round((gate - BOX_CENTRE_X - 0.5 * BOX_SIZE[0]) / dx))
        nbx, nby, nbz = (max(1, int(round(s / dx))) for s in BOX_SIZE)
        by0 = (c["nW"] - nby) // 2
        c.update(bx0=bx1 - nbx, bx1=bx1, by0=by0, by1=by0 + nby, nB=nbz)
        return c

    def geometry(self) -> dict:
        """The as-built lengths (m) of :meth:`cells`: x of the end walls, the column, the
        box's corners."""
        c, dx = self.cells(), self.spacing()
        x0 = c["x0"]
        g = {"dx": dx, "tank_x": [x0, x0 + c["nL"] * dx],
             "tank": [c["nL"] * dx, c["nW"] * dx, c["nT"] * dx],
             "column_x": [x0 + c["nG"] * dx, x0 + c["nL"] * dx],
             "column_height": c["nH"] * dx}
        if self.params["obstacle"]:
            g["box_lo"] = [x0 + c["bx0"] * dx, c["by0"] * dx, 0.0]
            g["box_hi"] = [x0 + c["bx1"] * dx, c["by1"] * dx, c["nB"] * dx]
        return g

    def validate(self):
        p = self.params
        if p["column_length"] > p["tank_length"] + 1e-12:
            raise UserError(f"dam-break-3d: column_length {p['column_length']:g} m is longer "
                            f"than the tank ({p['tank_length']:g} m)")
        if p["column_height"] > p["tank_height"]:
            raise UserError(f"dam-break-3d: column_height {p['column_height']:g} m is above "
                            f"the tank wall ({p['tank_height']:g} m)")
        if not p["obstacle"]:
            return
        if p["span_periodic"]:
            raise UserError("dam-break-3d: span_periodic=on is the 2D check; set "
                            "obstacle=off (a periodic span repeats the box every tank width)")
        c = self.cells()
        if c["bx1"] >= c["nG"] or c["bx0"] < 1 or c["by0"] < 1:
            raise UserError("dam-break-3d: the box (x 0.6635-0.8245 m, 0.403 m wide) does not "
                            "fit in front of the column: lengthen the tank or set obstacle=off")
        need = 4.0 * p["h_ratio"]  # two kernel supports, in spacings
        if min(c["bx1"] - c["bx0"], c["nB"]) < need:
            n_min = next(n for n in range(p["resolution"], 4 * p["resolution"] + 100)
                         if round(BOX_SIZE[0] * n) >= need)
            raise UserError(f"dam-break-3d: resolution {p['resolution']} is too coarse to "
                            f"hold the box: its 0.161 m is {c['bx1'] - c['bx0']} spacings, "
                            f"less than two kernel supports (4h = {need:g} dx), so its wall "
                            f"particles would mix the pressures of opposite faces; use "
                            f"resolution >= {n_min}, or obstacle=off")

    @property
    def reference_velocity(self) -> float:
        """√(2 g H): the speed of a fall from the column top, the scale of c_s."""
        return math.sqrt(2.0 * self.params["g"] * self.cells()["nH"] * self.spacing())

    def build(self):
        p, c, dx = self.params, self.cells(), self.spacing()
        h = p["h_ratio"] * dx
        nl = self.wall_layer_count(dx, h)
        W, per = nl * dx, p["span_periodic"]
        L, Wd, Ht, H = c["nL"] * dx, c["nW"] * dx, c["nT"] * dx, c["nH"] * dx
        ylo, yhi = (0.0, Wd) if per else (-W, Wd + W)
        x0 = c["x0"]  # the gate on x = tank_length - column_length
        # one lattice for the water, the tank's whole frame up to its rim (corner blocks
        # included; no side walls on a periodic span) and the solid box, the particles in
        # the lattice's order
        grid = lattice([-W, ylo, -W], [L + W, yhi, Ht], dx)
        grid[:, 0] += x0
        tank = Box([x0, 0.0, 0.0], [x0 + L, Wd, Ht])
        column = Box([x0 + (c["nL"] - c["nC"]) * dx, 0.0, 0.0], [x0 + L, Wd, H])
        box = (Box([x0 + c["bx0"] * dx, c["by0"] * dx, 0.0],
                   [x0 + c["bx1"] * dx, c["by1"] * dx, c["nB"] * dx])
               if p["obstacle"] else None)
        lay = Layout(dx, origin=[x0, 0.0, 0.0], order="lattice")
        lay.add_fluid(fill(column, dx, minus=[box] if box else [], grid=grid))
        lay.add_walls(walls_around(tank, dx, nl, open=["+z", "-y", "+y"] if per else ["+z"],
                                   corners="square", grid=grid))
        if box:
            lay.add_walls(walls_inside(box, dx, nl, grid=grid, solid=True))
        g = [0.0, 0.0, -p["g"]]
        eos = self.make_eos(self.reference_velocity, rho0=1000.0)
        parts = lay.particles(eos.rho0)
        self.fluid_mass0 = hydrostatic_start(parts, parts["kind"] == FLUID, eos, p["g"], H,
                                             dx)
        wall_eff = self.make_wall(dx, self.reference_velocity, g, gh=p["g"] * H)
        effects = self.fluid_effects(p["nu"], wall_eff, g)
        dom = as_domain([x0 - W, ylo, -W], [x0 + L + W, yhi, Ht], [False, per, False])
        return self.spec(dx, h, dom, parts, eos, effects, wall=wall_eff)

    def solids(self):
        big = 1e9
        g = self.geometry()
        (xa, xb), Wd = g["tank_x"], g["tank"][1]
        out = [([-big, -big, -big], [big, big, 0.0]), ([-big, -big, -big], [xa, big, big]),
               ([xb, -big, -big], [big, big, big])]
        if not self.params["span_periodic"]:
            out += [([-big, -big, -big], [big, 0.0, big]), ([-big, Wd, -big], [big, big, big])]
        if "box_lo" in g:
            out.append((g["box_lo"], g["box_hi"]))
        return out

    def fluid_region(self):
        g = self.geometry()
        big = 1e9
        (xa, xb) = g["tank_x"]
        if self.params["span_periodic"]:
            return ([xa, -big, 0.0], [xb, big, big])
        return ([xa, 0.0, 0.0], [xb, g["tank"][1], big])

    # ------------------------------------------------------------ gauges and sensors
    def probe_points(self) -> np.ndarray:
        """P1-P8 (8, 3): on the as-built box faces, moved ``probe_offset`` h out along the
        face's normal (+x for P1-P4, +z for P5-P8). Without the box, P1-P4's spots in the
        open tank (their heights at the face's x + offset, the box's place)."""
        p, dx = self.params, self.spacing()
        off = p["probe_offset"] * p["h_ratio"] * dx
        c = self.cells()
        xf, ztop = c["x0"] + c["bx1"] * dx, c["nB"] * dx
        yp = c["by0"] * dx + SENSOR_SIDE_OFFSET
        front = [(xf + off, yp, z) for z in SENSOR_STEPS]
        top = [(xf - s, yp, ztop + off) for s in SENSOR_STEPS]
        return np.array(front + top)

    def gauge_points(self) -> np.ndarray:
        """H1-H4 (4, 2): (x, y) on the tank's centre line."""
        return np.array([(gx, 0.5 * self.geometry()["tank"][1]) for gx in GAUGE_X])

    def sample(self, arrays: dict, p_background: float = 0.0) -> list[float]:
        """[P1..P8 (Pa, gauge), H1..H4 (m)] from particle arrays (x, p, rho, m, kind)."""
        fl = arrays["kind"] == FLUID
        x = arrays["x"][fl]
        vol = arrays["m"][fl] / arrays["rho"][fl]
        dx = self.spacing()
        kernel = make_kernel(self.params["kernel"], 3, self.params["h_ratio"] * dx)
        pts = self.probe_points()
        if self.params["span_periodic"]:  # nearest image across the periodic span
            Wd = self.geometry()["tank"][1]
            x = x.copy()
            x[:, 1] = pts[0, 1] + (x[:, 1] - pts[0, 1] + 0.5 * Wd) % Wd - 0.5 * Wd
        pr = shepard_pressure(pts, x, arrays["p"][fl] - p_background, vol, kernel)
        zt = self.geometry()["tank"][2]
        hs = [surface_height(gx, gy, x, vol, kernel, zt, 0.25 * dx)
              for gx, gy in self.gauge_points()]
        return [float(v) for v in pr] + hs

    def callbacks(self, sim, out_dir):
        rows = sim.records.setdefault("probes", [])
        st = sim.model.state
        pb = sim.model.eos.p_background

        def record(sim):
            rows.append([sim.time] + self.sample(st.to_numpy(["x", "p", "rho", "m", "kind"]),
                                                 pb))

        cbs = [Callback(record, TimeInterval(self.params["sample_interval"]),
                        name="probes", at_start=True)]
        if self.params["span_periodic"]:  # the 2D check: the surge front
            history = sim.records.setdefault("surge_front", [])
            ts = self.front_time_scale()

            def record_front(sim):
                history.append((sim.time * ts, self.surge_front(st.x.to_numpy(),
                                                                st.kind.to_numpy())))

            cbs.append(Callback(record_front, IterationInterval(self.params["front_every"]),
                                name="surge_front", at_start=True))
        return cbs

    # ------------------------------------------------------------ the 2D check
    def column_width(self) -> float:
        """Martin & Moyce's a: the as-built column length along the tank."""
        return self.cells()["nC"] * self.spacing()

    def front_time_scale(self) -> float:
        """T = t × this: √(2g/a)."""
        return math.sqrt(2.0 * self.params["g"] / self.column_width())

    def surge_front(self, x: np.ndarray, kind: np.ndarray) -> float:
        """z/a: how far the fluid within ``front_band`` spacings of the floor reaches from
        the column's back wall (the reservoir end, x = x0 + nL dx), over a
        (``cases/surge_front.py``)."""
        c, dx = self.cells(), self.spacing()
        back = c["x0"] + c["nL"] * dx
        return front(x, kind, 0, 2, self.params["front_band"] * dx,
                     back=back) / self.column_width()

    def front_comparable(self) -> bool:
        """Martin & Moyce's and Koshizuka & Oka's records are of a column twice as high as
        long (as built, in whole spacings)."""
        c = self.cells()
        return self.params["span_periodic"] and c["nH"] == 2 * c["nC"]

    def rho_g_h(self) -> float:
        """ρ0 g H with the experiment's H = 0.55 m: the pressure unit of the metrics."""
        return 1000.0 * self.params["g"] * EXP_H

    def record_table(self, sim) -> np.ndarray:
        return np.array(sim.records.get("probes", []), dtype=float).reshape(-1, 13)

    def metrics(self, sim) -> dict:
        st = sim.model.state
        arr = st.to_numpy(["x", "p", "rho", "m", "kind"])
        fl = arr["kind"] == FLUID
        out = {"mass_error": float(abs(arr["m"][fl].sum() / self.fluid_mass0 - 1.0)),
               "density_variation": float(np.max(np.abs(arr["rho"][fl] / sim.model.eos.rho0
                                                        - 1.0))),
               "gauges_final": self.sample(arr, sim.model.eos.p_background)[8:],
               "geometry": self.geometry()}
        rec = self.record_table(sim)
        out.update(record_metrics(rec[:, 0], rec[:, 1], rec[:, 10], self.rho_g_h()))
        if self.params["span_periodic"]:
            T_end = sim.time * self.front_time_scale()
            hist = history(sim.records, T_end, self.surge_front(arr["x"], arr["kind"]))
            out["surge_front"] = hist.tolist()
            if self.front_comparable():
                out.update(front_metrics(hist, T_end))
        return out

    def finish(self, sim, run_dir, watch=None) -> dict:
        """``probes.csv`` (t; P1-P8 in Pa; H1-H4 in m) into ``run_dir``."""
        if run_dir is None:
            return {}
        from tisph.services.io.atomic import write_csv

        cols = ["t"] + PROBES + GAUGES
        write_csv(run_dir / "probes.csv",
                  [dict(zip(cols, map(float, r))) for r in self.record_table(sim)], cols)
        return {"probes_file": "probes.csv"}

    def analyze(self, run_dir) -> dict:
        """The record metrics again from the run's ``probes.csv``."""
        from pathlib import Path

        path = Path(run_dir) / "probes.csv"
        if not path.is_file():
            raise UserError(f"{run_dir} has no probes.csv to analyse")
        rec = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
        return record_metrics(rec[:, 0], rec[:, 1], rec[:, 10], self.rho_g_h())
