"""2D dam break: a water column of width a and height 2a collapses under gravity along the
floor of a tank (Martin & Moyce 1952, their n² = 2 column; Koshizuka & Oka 1996 with L = a).

Geometry (non-dimensional a = 1, g = 1, ρ0 = 1): the column fills [0, a] × [0, H], H = 2a,
against the left wall of a tank [0, ``tank_length``·a] × [0, ``tank_height``·a] (default 8a
long, so that the front runs through Martin & Moyce's whole table, z/a ≤ 6.7, before it meets
the far wall; no lid). Walls: ``wall_layers`` (at least ⌈2h/dx⌉) layers of generalised wall
particles (Adami, Hu & Adams 2012) whose pressure includes the hydrostatic correction
g · Σ ρ_f r_wf W (their eq. 27). The free surface needs no treatment: with the continuity
density a surface particle simply keeps ρ ≈ ρ0 and p ≈ 0. No particle shifting and no
background pressure.

Start: at rest, hydrostatic: p = ρ0 g (H − y), ρ from the inverse Tait equation, m = ρ dx² (so
every particle starts with the lattice volume dx² and in equilibrium with the walls).

Effects: continuity, Tait EOS with c_s = 10 √(2 g H) (``cs_factor`` × the reference velocity
√(2gH), the speed of a fall from the column top), δ-SPH density diffusion, symmetric
pressure gradient, Morris viscosity with ν = ``nu`` (default 6.6e-5 √(g a³): water,
10⁻⁶ m²/s, at Martin & Moyce's a = 1.125 in = 28.6 mm; the collapse is inertial and the
no-slip floor only drags the thin tip of the surge), gravity.

Metric: the surge front z(t) = the largest x of the fluid particles within
``front_band`` spacings of the floor, recorded every ``front_every`` steps, against Martin &
Moyce 1952 (T = t √(2g/a), Z = z/a) at their tabulated times T ≤ t_end √(2g/a):
- ``surge_front_error``: max over those points of |Z_sph − Z_mm| / Z_mm;
- ``surge_front_rms``: the RMS of the same relative errors;
- ``surge_front_error_ko``, ``surge_front_rms_ko``: the same against Koshizuka & Oka 1996.
The recorded history (``surge_front``: (T, Z) pairs) and the values at the tabulated times
(``front_at_reference``: (T, Z_mm, Z_sph)) are returned too.
"""

from __future__ import annotations

import math

import numpy as np

from tisph.base.errors import UserError
from tisph.base.params import Param
from tisph.cases.base import Scene, as_domain
from tisph.cases.hydrostatic import hydrostatic_start
from tisph.cases.surge_front import front, front_metrics, history
from tisph.engine.fields.state import FLUID
from tisph.engine.simulation import Callback, IterationInterval
from tisph.services.geometry import Box, Layout, fill, lattice, tank_walls


class DamBreak(Scene):
    name = "dam-break"
    summary = "2D dam break (column a x 2a), surge front vs Martin & Moyce 1952"
    reference = ("Martin & Moyce 1952, Phil. Trans. R. Soc. A 244:312 (surge front); "
                 "Koshizuka & Oka 1996")
    parameters = {
        "resolution": Param(40, "particles across the column width a", "int", min=4,
                            max=4000),
        "column_height": Param(2.0, "column height H / a (Martin & Moyce: 2)", min=0.25,
                               max=10.0),
        "tank_length": Param(8.0, "tank length / a (1: the column fills the tank, still "
                             "water: a hydrostatic check of the walls)", min=1.0, max=100.0),
        "tank_height": Param(4.0, "tank wall height / a", min=0.5, max=100.0),
        "g": Param(1.0, "gravity (non-dimensional)", min=0.0, min_exclusive=True),
        "nu": Param(6.6e-5, "kinematic viscosity in units of sqrt(g a^3) (6.6e-5: water, "
                    "1e-6 m^2/s, in Martin & Moyce's a = 1.125 in column)", min=0.0),
        "front_every": Param(5, "surge-front sampling interval in steps", "int", min=1),
        "front_band": Param(2.0, "particles closer than this many spacings to the floor "
                            "count for the surge front", min=0.5, max=10.0),
    }
    # Cleary's term (paper eq. 3), the form the surge-front validation was measured with
    defaults_override = {"viscosity": "cleary"}
    metrics_doc = {
        "surge_front_error": "max relative error of z/a vs Martin & Moyce 1952 at their "
                             "tabulated times up to t_end",
        "surge_front_rms": "RMS of the same relative errors",
        "surge_front_error_ko": "max relative error of z/a vs Koshizuka & Oka 1996",
        "surge_front_rms_ko": "RMS of the same relative errors",
        "front_final": "z/a at t_end",
        "mass_error": "relative change of the total fluid mass",
        "density_variation": "max |rho/rho0 - 1| of the fluid at t_end",
        "surge_front": "(T, z/a) history, T = t sqrt(2g/a)",
        "front_at_reference": "(T, z_mm/a, z_sph/a) at Martin & Moyce's times",
    }
    # T = 3.905 (Martin & Moyce: z/a = 5.0), with g = a = 1
    t_end_default = 3.905 / math.sqrt(2.0)
    snapshot_interval = 0.25
    energy_source = True  # potential energy turns into kinetic energy

    def validate(self):
        p = self.params
        if p["tank_height"] < p["column_height"]:
            raise UserError(f"dam-break: tank_height {p['tank_height']:g} is lower than the "
                            f"column ({p['column_height']:g})")

    @property
    def reference_velocity(self) -> float:
        p = self.params
        return math.sqrt(2.0 * p["g"] * p["column_height"])

    def time_scale(self) -> float:
        """T = t × this: √(2g/a) with a = 1."""
        return math.sqrt(2.0 * self.params["g"])

    def tank(self) -> tuple[float, float, float, float]:
        """(dx, H, L, Ht): the spacing, and the column height, tank length and tank height
        rounded to whole spacings, as the particles fill them."""
        p = self.params
        dx = 1.0 / p["resolution"]
        return (dx, round(p["column_height"] / dx) * dx, round(p["tank_length"] / dx) * dx,
                round(p["tank_height"] / dx) * dx)

    def build(self):
        p = self.params
        dx, h = self.spacing_and_h(1.0, p["resolution"])
        nl = self.wall_layer_count(dx, h)
        W = nl * dx
        _, H, L, Ht = self.tank()
        column, tank = Box([0.0, 0.0], [1.0, H]), Box([0.0, 0.0], [L, Ht])
        # the column and the walls each on their own lattice, from its low corner; the
        # walls the tank's whole frame, up to its rim (corner blocks included)
        lay = Layout(dx)
        lay.add_fluid(fill(column, dx, grid=lattice([0.0, 0.0], [1.0, H], dx)))
        lay.add_walls(tank_walls(tank, dx, nl, corners="square",
                                 grid=lattice([-W, -W], [L + W, Ht], dx)))
        g = [0.0, -p["g"]]
        eos = self.make_eos(self.reference_velocity)
        parts = lay.particles(eos.rho0)
        self.fluid_mass0 = hydrostatic_start(parts, parts["kind"] == FLUID, eos, p["g"], H,
                                             dx)
        wall_eff = self.make_wall(dx, self.reference_velocity, g, gh=p["g"] * H)
        effects = self.fluid_effects(p["nu"] * math.sqrt(p["g"]), wall_eff, g)
        dom = as_domain([-W, -W], [L + W, Ht], [False, False])
        return self.spec(dx, h, dom, parts, eos, effects, wall=wall_eff)

    def solids(self):
        big = 1e9
        L = self.tank()[2]
        return [([-big, -big], [big, 0.0]), ([-big, -big], [0.0, big]),
                ([L, -big], [big, big])]

    def fluid_region(self):
        return ([0.0, 0.0], [self.tank()[2], 1e9])

    # ------------------------------------------------------------------ surge front
    def front(self, x: np.ndarray, kind: np.ndarray) -> float:
        """Largest x (in units of a) of the fluid particles within front_band spacings of
        the floor y = 0 (``cases/surge_front.py``)."""
        return front(x, kind, 0, 1, self.params["front_band"] * self.tank()[0])

    def callbacks(self, sim, out_dir):
        history = sim.records.setdefault("surge_front", [])
        st = sim.model.state
        ts = self.time_scale()

        def record(sim):
            history.append((sim.time * ts, self.front(st.x.to_numpy(),
                                                          st.kind.to_numpy())))

        return [Callback(record, IterationInterval(self.params["front_every"]),
                         name="surge_front", at_start=True)]

    def metrics(self, sim) -> dict:
        st = sim.model.state
        arr = st.to_numpy(["x", "rho", "m", "kind"])
        fl = arr["kind"] == FLUID
        out = {"front_final": self.front(arr["x"], arr["kind"]),
               "mass_error": float(abs(arr["m"][fl].sum() / self.fluid_mass0 - 1.0)),
               "density_variation": float(np.max(np.abs(arr["rho"][fl] / sim.model.eos.rho0
                                                        - 1.0)))}
        T_end = sim.time * self.time_scale()
        hist = history(sim.records, T_end, out["front_final"])
        out.update(front_metrics(hist, T_end))
        out["surge_front"] = hist.tolist()
        return out
