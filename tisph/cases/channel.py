"""Plane channel flows between walls y = 0 and y = L, periodic in x.

- ``poiseuille``: driven by a body force F = 8 ν U/L² (steady centre-line speed U = 1);
  start-up solution (Morris, Fox & Zhu 1997, eq. 21; ``docs/references.md``)
  u = (F/2ν) y(L − y) − Σ_{n odd} 4FL²/(νπ³n³) sin(nπy/L) e^{−n²π²νt/L²}.
- ``couette``: the wall y = L moves at V = 1; u = V y/L + Σ_{n≥1} 2V(−1)^n/(nπ) sin(nπy/L)
  e^{−n²π²νt/L²}.
Metric ``l2_error``: RMS over fluid particles of u − u_exact at t_end, over the analytic
peak speed at t_end. Also ``v_rms`` (should be ~0).
"""

from __future__ import annotations

import math

import numpy as np

from tisph.base.params import Param
from tisph.cases.base import AccuracyLadder, Scene, as_domain
from tisph.engine.fields.state import FLUID
from tisph.services.geometry import Box, Layout, channel_walls, fill, lattice


class _Channel(Scene):
    parameters = {
        "re": Param(5.0, "Reynolds number U L / nu", min=0.0, min_exclusive=True),
        "resolution": Param(20, "particles across the channel", "int", min=4, max=2000),
        "length": Param(0.6, "periodic channel length / L", min=0.05),
        "terms": Param(200, "terms of the analytic series", "int", min=1),
    }
    # Morris's viscous form is the more accurate on lattice-like shear flows (test_viscosity)
    defaults_override = {"viscosity": "morris"}
    t_end_default = 1.0
    reference_velocity = 1.0
    moving_wall_speed = 0.0
    energy_source = True

    def validate(self):
        pass

    def body_force(self, nu: float) -> list:
        return [0.0, 0.0]

    def channel_length(self) -> float:
        """The periodic length: ``length``, or enough for 12 list cells at the default h/dx
        (the neighbour search needs several cells along a periodic axis), in whole
        spacings."""
        p = self.params
        dx = 1.0 / p["resolution"]
        lx = max(p["length"], 12.0 * dx * (1 + p["skin"]) * p["h_ratio"] / 1.3)
        return round(lx / dx) * dx

    def build(self):
        p = self.params
        n = p["resolution"]
        dx, h = self.spacing_and_h(1.0, n)
        nl = self.wall_layer_count(dx, h)
        lx = self.channel_length()
        W = nl * dx
        box = Box([0.0, 0.0], [lx, 1.0])
        # the fluid and each plate on their own lattice, from the plate's inner face
        lay = Layout(dx)
        lay.add_fluid(fill(box, dx, grid=lattice([0.0, 0.0], [lx, 1.0], dx)))
        lay.add_walls(channel_walls(box, dx, nl, grid=lattice([0.0, -W], [lx, 0.0], dx)))
        upper = channel_walls(box, dx, nl, grid=lattice([0.0, 1.0], [lx, 1.0 + W], dx))
        lay.add_walls(upper)
        n = len(lay.x)
        v = np.zeros((n, 2))
        v[n - len(upper):, 0] = self.moving_wall_speed
        eos = self.make_eos(self.reference_velocity)
        parts = lay.particles(eos.rho0, v)
        nu = 1.0 / p["re"]
        g = self.body_force(nu)
        wall = self.make_wall(dx, self.reference_velocity, g)
        effects = self.fluid_effects(nu, wall, g)
        dom = as_domain([0.0, -nl * dx], [lx, 1.0 + nl * dx], [True, False])
        return self.spec(dx, h, dom, parts, eos, effects, wall=wall)

    def exact_u(self, y: np.ndarray, t: float) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError

    def metrics(self, sim) -> dict:
        st = sim.model.state
        return self.metrics_from_arrays(st.to_numpy(["x", "v", "kind"]), sim.time)

    def metrics_from_arrays(self, arrays: dict, t: float) -> dict:
        fl = arrays["kind"] == FLUID
        x = arrays["x"][fl]
        v = arrays["v"][fl]
        ue = self.exact_u(x[:, 1], t)
        peak = max(np.max(np.abs(self.exact_u(np.linspace(0, 1, 201), t))), 1e-12)
        return {"l2_error": float(np.sqrt(np.mean((v[:, 0] - ue) ** 2)) / peak),
                "v_rms": float(np.sqrt(np.mean(v[:, 1] ** 2))),
                "u_max": float(v[:, 0].max()), "u_max_exact": float(peak)}

    def solids(self):
        return [([-1e9, -1e9], [1e9, 0.0]), ([-1e9, 1.0], [1e9, 1e9])]

    def fluid_region(self):
        return ([-1e9, 0.0], [1e9, 1.0])


class Poiseuille(_Channel):
    name = "poiseuille"

    @classmethod
    def accuracy_ladder(cls, quick: bool) -> AccuracyLadder:
        """L2 error of the developed profile against the analytic parabola."""
        return AccuracyLadder(
            "l2_error", (8, 12, 16, 24) if quick else (10, 20, 30, 40, 60),
            0.5 if quick else 1.0,
            ({"kernel": "cubic", "h_ratio": 1.2}, {"h_ratio": 1.6}, {"wall": "repulsive"},
             {"density_diffusion": False}, {"viscosity": "cleary"}, {"precision": "f64"},
             {"integrator": "verlet"}))
    summary = "start-up plane Poiseuille flow driven by a body force; vs analytic series"
    reference = "Morris, Fox & Zhu 1997 eq. 21 (analytic)"
    metrics_doc = {"l2_error": "RMS error of u(y) at t_end / analytic u_max(t_end)",
                   "v_rms": "RMS of the wall-normal velocity",
                   "u_max": "largest u of the fluid particles at t_end",
                   "u_max_exact": "the analytic profile's peak |u| at t_end (the error's scale)"}

    def body_force(self, nu):
        return [8.0 * nu * self.reference_velocity, 0.0]

    def exact_u(self, y, t):
        nu = 1.0 / self.params["re"]
        f = 8.0 * nu * self.reference_velocity
        u = f / (2 * nu) * y * (1 - y)
        for k in range(self.params["terms"]):
            n = 2 * k + 1
            u -= (4 * f / (nu * math.pi ** 3 * n ** 3) * np.sin(n * math.pi * y)
                  * math.exp(-n * n * math.pi ** 2 * nu * t))
        return u


class Couette(_Channel):
    name = "couette"

    @classmethod
    def accuracy_ladder(cls, quick: bool) -> AccuracyLadder:
        """L2 error of the start-up profile against the analytic series."""
        return AccuracyLadder("l2_error", (8, 12, 16, 24) if quick else (10, 20, 30, 40),
                              0.5 if quick else 1.0, ({"wall": "repulsive"},))
    summary = "start-up plane Couette flow (moving upper wall); vs analytic series"
    reference = "analytic series (e.g. Morris, Fox & Zhu 1997)"
    metrics_doc = {"l2_error": "RMS error of u(y) at t_end / wall speed",
                   "v_rms": "RMS of the wall-normal velocity",
                   "u_max": "largest u of the fluid particles at t_end",
                   "u_max_exact": "the analytic profile's peak |u| at t_end (the error's scale)"}
    moving_wall_speed = 1.0

    def exact_u(self, y, t):
        nu = 1.0 / self.params["re"]
        V = self.moving_wall_speed
        u = V * y
        for n in range(1, self.params["terms"] + 1):
            u += (2 * V * (-1) ** n / (n * math.pi) * np.sin(n * math.pi * y)
                  * math.exp(-n * n * math.pi ** 2 * nu * t))
        return u
