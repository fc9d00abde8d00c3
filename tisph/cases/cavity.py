"""Lid-driven cavity: the unit square, the lid y = 1 sliding at U = 1, no-slip elsewhere.

Geometry (non-dimensional, L = U = 1, ρ0 = 1, ν = U L/Re): fluid on a square lattice filling
[0, 1]², surrounded by ``wall_layers`` (at least ⌈2h/dx⌉) layers of generalised wall particles
(Adami, Hu & Adams 2012). The lid is every wall particle above y = 1, the two corner blocks
included; the lid particles stay in place but carry the prescribed velocity v = (U, 0), which
enters the continuity equation and the no-slip ghost velocity 2 v_w − ṽ_f of the viscous term.
Why the corner blocks move with the lid: with a lid only over 0 < x < 1 the wall velocity
jumps from 0 to U along the lid line at x = 0 and x = 1, and the continuity sum sees that jump
as a sink (top-left) and a source (top-right) of fluid; the top-left corner then decompresses
by ~2 % within 0.1 lid times and sucks its particles through the lid (measured: a particle
past the first lid row by t = 0.16 at 20 particles per side, by t = 0.3 at 40; a background
pressure of 0.01 or 0.05 ρ0 c_s² does not prevent it). Moving the corner blocks puts
the velocity jump on the side walls, tangential to them, where it only shears.

Effects: continuity, Tait EOS with c_s = 10 U (``cs_factor``), δ-SPH density diffusion,
symmetric pressure gradient, Morris viscosity (``viscosity=cleary`` for the paper's form),
and the accurate scheme of ``docs/results.md``: h = 1.6 dx, particle shifting (Sun et al.
2017, C = 2, Taylor-corrected) with the volume constraint of a closed box. No body force, no
background pressure. Without shifting the cavity at Re = 1000 goes unstable at 80 per side;
with it the centre-line error is 0.020 U there (``docs/results.md`` §2).

Reference: Ghia, Ghia & Shin 1982, J. Comput. Phys. 48:387-411, Tables I and II
(u on the vertical centre-line x = 0.5, v on the horizontal centre-line y = 0.5, at
Re = 100 and 1000; ``docs/references.md``).

Metrics, of the centre-line profiles sampled every ``history_every`` lid times and averaged
over the last ``average_window`` lid times of the run (the steady state; the average removes
the particle noise of a single snapshot, which moves the error by ±0.01 from sample to sample
at 40 particles per side):
- ``u_centreline_error``: max over Ghia's interior points (0 < y < 1) of |u_sph − u_ghia|/U
  on x = 0.5;
- ``v_centreline_error``: the same for v on y = 0.5 (0 < x < 1);
- ``max_centreline_error``: the larger of the two (``max_centreline_error_instant``: the same
  of the profile at t_end alone; ``error_history``: (t, error) of every sample).
The end points of Ghia's tables lie on the walls, where the velocity is the boundary condition;
they are left out. The SPH velocity at a point is the Shepard-normalised kernel interpolation
Σ_b V_b v_b W(x − x_b)/Σ_b V_b W(x − x_b), V_b = m_b/ρ_b, over fluid particles and wall particles,
a wall particle carrying its no-slip ghost velocity (the velocity the fluid sees in the
viscous term; its prescribed velocity under ``wall=repulsive``). The sampled (averaged)
profiles are returned too (``u_centreline``, ``v_centreline``). A resumed run averages only
the samples taken after the resume.
"""

from __future__ import annotations

import numpy as np

from tisph.base.errors import UserError
from tisph.base.params import Param
from tisph.cases.base import AccuracyLadder, Scene, as_domain
from tisph.engine.fields.state import FLUID, WALL
from tisph.engine.physics.volume import VolumeConstraint
from tisph.engine.simulation import Callback, TimeInterval
from tisph.services.analysis.interpolation import shepard_average
from tisph.services.geometry import Box, Layout, fill, lattice, walls_around

# Ghia, Ghia & Shin 1982, Table I: u(y) on the vertical centre-line x = 0.5.
GHIA_Y = np.array([1.0000, 0.9766, 0.9688, 0.9609, 0.9531, 0.8516, 0.7344, 0.6172, 0.5000,
                   0.4531, 0.2813, 0.1719, 0.1016, 0.0703, 0.0625, 0.0547, 0.0000])
GHIA_U = {
    100: np.array([1.00000, 0.84123, 0.78871, 0.73722, 0.68717, 0.23151, 0.00332, -0.13641,
                   -0.20581, -0.21090, -0.15662, -0.10150, -0.06434, -0.04775, -0.04192,
                   -0.03717, 0.0]),
    1000: np.array([1.00000, 0.65928, 0.57492, 0.51117, 0.46604, 0.33304, 0.18719, 0.05702,
                    -0.06080, -0.10648, -0.27805, -0.38289, -0.29730, -0.22220, -0.20196,
                    -0.18109, 0.0]),
}
# Ghia, Ghia & Shin 1982, Table II: v(x) on the horizontal centre-line y = 0.5.
GHIA_X = np.array([1.0000, 0.9688, 0.9609, 0.9531, 0.9453, 0.9063, 0.8594, 0.8047, 0.5000,
                   0.2344, 0.2266, 0.1563, 0.0938, 0.0781, 0.0703, 0.0625, 0.0000])
GHIA_V = {
    100: np.array([0.0, -0.05906, -0.07391, -0.08864, -0.10313, -0.16914, -0.22445, -0.24533,
                   0.05454, 0.17527, 0.17507, 0.16077, 0.12317, 0.10890, 0.10091, 0.09233,
                   0.0]),
    1000: np.array([0.0, -0.21388, -0.27669, -0.33714, -0.39188, -0.51550, -0.42665, -0.31966,
                    0.02526, 0.32235, 0.33075, 0.37095, 0.32627, 0.30353, 0.29012, 0.27485,
                    0.0]),
}


# Ghia's end points lie on the walls (the boundary condition): only the interior ones count
_UI = (GHIA_Y > 0) & (GHIA_Y < 1)
_VI = (GHIA_X > 0) & (GHIA_X < 1)


class LidDrivenCavity(Scene):
    name = "cavity"

    @classmethod
    def accuracy_ladder(cls, quick: bool) -> AccuracyLadder:
        """Largest centreline velocity error against Ghia et al. (1982)."""
        return AccuracyLadder("max_centreline_error",
                              (12, 16, 20, 24) if quick else (20, 30, 40, 60),
                              2.0 if quick else 20.0, ({"wall": "repulsive"},))
    summary = "lid-driven cavity, Re 100 (or 1000), centre-line velocities vs Ghia et al. 1982"
    reference = "Ghia, Ghia & Shin 1982, J. Comput. Phys. 48:387, Tables I-II"
    parameters = {
        "re": Param(100.0, "Reynolds number U L / nu (Ghia's tables: 100 and 1000)", min=0.0,
                    min_exclusive=True),
        "resolution": Param(40, "particles along the cavity side", "int", min=8, max=4000),
        "lid_speed": Param(1.0, "lid speed U (the reference velocity)", min=0.0,
                           min_exclusive=True),
        "history_every": Param(0.5, "sim time between centre-line velocity samples (0 = off)",
                               min=0.0),
        "average_window": Param(5.0, "the errors are of the centre-line profiles averaged "
                                "over the samples of the last this many lid times (0 = the "
                                "instantaneous profile at t_end)", min=0.0),
    }
    # Morris's viscous form is the more accurate one on lattice-like shear flows
    defaults_override = {"viscosity": "morris", "shifting": True, "h_ratio": 1.6}
    metrics_doc = {
        "max_centreline_error": "max of u_ and v_centreline_error (/ lid speed), of the "
                                "profiles averaged over the last average_window lid times",
        "u_centreline_error": "max |u - u_ghia| / U over Ghia's interior points on x = 0.5",
        "v_centreline_error": "max |v - v_ghia| / U over Ghia's interior points on y = 0.5",
        "u_centreline_rms": "RMS of u - u_ghia over the same points / U",
        "v_centreline_rms": "RMS of v - v_ghia over the same points / U",
        "max_centreline_error_instant": "max_centreline_error of the profile at t_end alone",
        "density_variation": "max |rho/rho0 - 1| of the fluid at t_end",
        "error_history": "(t, max_centreline_error) of every sample (steadiness check)",
        "averaged_samples": "number of centre-line samples averaged",
        "averaged_from": "time of the first of them",
        "u_centreline": "(y, averaged u / U) at Ghia's points on x = 0.5",
        "v_centreline": "(x, averaged v / U) at Ghia's points on y = 0.5",
        "note": "why no error is reported (a Re that Ghia et al. do not tabulate)",
    }
    t_end_default = 20.0
    snapshot_interval = 2.0
    energy_source = True  # the lid drives the flow

    def validate(self):
        pass

    @property
    def reference_velocity(self) -> float:
        return self.params["lid_speed"]

    def ghia_re(self) -> int | None:
        re = self.params["re"]
        for k in GHIA_U:
            if abs(re - k) < 1e-9 * k:
                return k
        return None

    def check_t_end(self, t_end: float) -> None:
        if t_end < 0.5:
            raise UserError(f"t_end {t_end:g} is far too short for a steady state "
                            f"(default {self.t_end_default:g} lid times)", param="t_end")

    def build(self):
        p = self.params
        n = p["resolution"]
        U = self.reference_velocity
        dx, h = self.spacing_and_h(1.0, n)
        nl = self.wall_layer_count(dx, h)
        W = nl * dx
        box = Box([0.0, 0.0], [1.0, 1.0])
        # one lattice for the fluid and its walls, the whole frame (corner blocks included:
        # the lid's two move with it)
        grid = lattice([-W, -W], [1.0 + W, 1.0 + W], dx)
        lay = Layout(dx)
        lay.add_fluid(fill(box, dx, grid=grid))
        walls = walls_around(box, dx, nl, corners="square", grid=grid)
        lay.add_walls(walls)
        n_all = len(lay.x)
        v = np.zeros((n_all, 2))
        v[n_all - len(walls):][walls.x[:, 1] > 1.0, 0] = U
        eos = self.make_eos(U)
        parts = lay.particles(eos.rho0, v)
        nu = U * 1.0 / p["re"]
        wall_eff = self.make_wall(dx, U)
        # a closed box: the fluid volume is fixed, so the total particle volume may be held
        # (``engine/physics/volume.py``); shifting rearranges the particles and, without it, the
        # continuity density creeps up (4.4 % by t = 6 at Re = 1000, 40 across, measured)
        extra = [VolumeConstraint()] if p["shifting"] else []
        effects = self.fluid_effects(nu, wall_eff, extra=extra)
        dom = as_domain([-W, -W], [1.0 + W, 1.0 + W], [False, False])
        return self.spec(dx, h, dom, parts, eos, effects, wall=wall_eff)

    def solids(self):
        big = 1e9
        return [([-big, -big], [big, 0.0]), ([-big, 1.0], [big, big]),
                ([-big, -big], [0.0, big]), ([1.0, -big], [big, big])]

    def fluid_region(self):
        return ([0.0, 0.0], [1.0, 1.0])

    # ------------------------------------------------------------------ metrics
    def sample(self, arrays: dict, kernel) -> tuple[np.ndarray, np.ndarray]:
        """(u/U at Ghia's interior y on x = 0.5, v/U at Ghia's interior x on y = 0.5) from
        host arrays x, v, rho, m, kind (and the wall ghost velocity when present)."""
        U = self.reference_velocity
        kind = arrays["kind"]
        use = (kind == FLUID) | (kind == WALL)
        x = arrays["x"][use].astype(float)
        vel = arrays["v"].astype(float).copy()
        if "wall_ghost_velocity" in arrays:
            w = kind == WALL
            vel[w] = arrays["wall_ghost_velocity"][w]
        vel = vel[use]
        vol = (arrays["m"] / arrays["rho"])[use].astype(float)
        pu = np.stack([np.full(_UI.sum(), 0.5), GHIA_Y[_UI]], axis=1)
        pv = np.stack([GHIA_X[_VI], np.full(_VI.sum(), 0.5)], axis=1)
        u_s = shepard_average(pu, x, vel, vol, kernel)[:, 0] / U
        v_s = shepard_average(pv, x, vel, vol, kernel)[:, 1] / U
        return u_s, v_s

    def errors(self, u_s: np.ndarray, v_s: np.ndarray) -> dict:
        """Errors of sampled profiles against Ghia's tables (empty for another Re)."""
        re = self.ghia_re()
        if re is None:
            return {}
        du = u_s - GHIA_U[re][_UI]
        dv = v_s - GHIA_V[re][_VI]
        out = {"u_centreline_error": float(np.max(np.abs(du))),
               "v_centreline_error": float(np.max(np.abs(dv))),
               "u_centreline_rms": float(np.sqrt(np.mean(du ** 2))),
               "v_centreline_rms": float(np.sqrt(np.mean(dv ** 2)))}
        out["max_centreline_error"] = max(out["u_centreline_error"],
                                          out["v_centreline_error"])
        return out

    def _arrays(self, sim) -> dict:
        st = sim.model.state
        names = ["x", "v", "rho", "m", "kind"]
        if st.has("wall_ghost_velocity"):
            names.append("wall_ghost_velocity")
        return st.to_numpy(names)

    def callbacks(self, sim, out_dir):
        samples = sim.records.setdefault("centreline_samples", [])
        every = self.params["history_every"]
        if every <= 0:
            return []
        model = sim.model

        def record(sim):
            u_s, v_s = self.sample(self._arrays(sim), model.kernel)
            samples.append((sim.time, u_s, v_s))

        return [Callback(record, TimeInterval(every), name="centreline_samples")]

    def metrics(self, sim) -> dict:
        arrays = self._arrays(sim)
        u_now, v_now = self.sample(arrays, sim.model.kernel)
        samples = list(sim.records.get("centreline_samples", []))
        if not samples or samples[-1][0] < sim.time - 1e-9:
            samples.append((sim.time, u_now, v_now))
        window = self.params["average_window"]
        recent = [s for s in samples if s[0] >= sim.time - window - 1e-9]
        u_s = np.mean([s[1] for s in recent], axis=0)
        v_s = np.mean([s[2] for s in recent], axis=0)
        out = self.errors(u_s, v_s)
        out["averaged_samples"] = len(recent)
        out["averaged_from"] = float(recent[0][0])
        now = self.errors(u_now, v_now)
        if now:
            out["max_centreline_error_instant"] = now["max_centreline_error"]
            out["error_history"] = [[float(t), self.errors(u, v)["max_centreline_error"]]
                                    for t, u, v in samples]
        else:
            out["note"] = (f"Re = {self.params['re']:g}: Ghia et al. tabulate Re 100 and 1000 "
                           "only; no error reported")
        out["u_centreline"] = [[float(a), float(b)] for a, b in zip(GHIA_Y[_UI], u_s)]
        out["v_centreline"] = [[float(a), float(b)] for a, b in zip(GHIA_X[_VI], v_s)]
        fl = arrays["kind"] == FLUID
        out["density_variation"] = float(np.max(np.abs(arrays["rho"][fl] / sim.model.eos.rho0
                                                       - 1.0)))
        return out
