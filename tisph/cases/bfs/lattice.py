"""The backward-facing step's particles: the fluid lattice with its inflow and outflow buffers,
and the wall layers with each wall particle's inward normal and depth, built through the
geometry service (:func:`~tisph.services.geometry.fill`,
:func:`~tisph.services.geometry.walls_around`, :class:`~tisph.services.geometry.Layout`).

Geometry as ``cases/bfs/scene.py``: H2 = 1, the step of height h_s occupies x < 0, y < h_s;
the fluid fills x ≥ 0, 0 ≤ y ≤ 1 and x < 0, h_s ≤ y ≤ 1 (:class:`StepChannel`). The normals
and depths are those of the nearest point of that closed fluid region, which the wall
functions (eq. 8–9) use to place each wall particle's log law.
"""

import math

import numpy as np

from tisph.engine.fields.state import FLUID, INLET, OUTLET
from tisph.services.geometry import Box, Layout, Shape, fill, walls_around


def nearest_fluid_point(h_step: float, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Nearest point of the closed fluid region to each solid point (x, y): the nearer of
    its projections on the downstream channel (x ≥ 0, 0 ≤ y ≤ 1) and on the inlet channel
    (any x, h_s ≤ y ≤ 1)."""
    down = np.stack([np.maximum(x, 0.0), np.clip(y, 0.0, 1.0)], 1)
    inlet = np.stack([x, np.clip(y, h_step, 1.0)], 1)
    d_down = np.hypot(down[:, 0] - x, down[:, 1] - y)
    d_inlet = np.hypot(inlet[:, 0] - x, inlet[:, 1] - y)
    return np.where((d_down <= d_inlet)[:, None], down, inlet)


class StepChannel(Shape):
    """The step's closed fluid region as a shape for :func:`walls_around`: 0 ≤ y ≤ 1 without
    the step x < 0, y < h_s, unbounded along x (its ends are the open boundaries, where no
    wall stands). ``bounds`` is the box of the fluid lattice, ``lo`` to ``hi``; the walls
    around it are the solid nodes of that box widened by the layers."""

    dim = 2

    def __init__(self, h_step: float, lo, hi):
        self.h_step = float(h_step)
        self.lo = np.asarray(lo, dtype=np.float64)
        self.hi = np.asarray(hi, dtype=np.float64)

    def inside(self, x):
        y = x[:, 1]
        return (y >= 0.0) & (y <= 1.0) & ((x[:, 0] >= 0.0) | (y >= self.h_step))

    def nearest(self, x):
        """The nearest point of the region (:func:`nearest_fluid_point`), for points outside
        it, the only ones a wall layer asks about."""
        x = np.asarray(x, dtype=np.float64)
        if np.any(self.inside(x)):
            raise ValueError("StepChannel.nearest: for points outside the fluid region only")
        return nearest_fluid_point(self.h_step, x[:, 0], x[:, 1])

    def bounds(self):
        return self.lo.copy(), self.hi.copy()

    def measure(self):
        """Its area over the lattice's x range: the channel minus the step."""
        return float((self.hi[0] - self.lo[0]) - max(0.0, -self.lo[0]) * self.h_step)

    def describe(self):
        return {"shape": "step channel", "step_height": self.h_step,
                "lo": self.lo.tolist(), "hi": self.hi.tolist()}


def buffer_length(dx: float, h: float) -> float:
    """Length of each open-boundary buffer: at least 1.2 kernel supports (2h), a whole
    number of spacings, so a fluid particle next to the boundary has a full support."""
    return math.ceil(1.2 * 2 * h / dx) * dx


def step_lattice(h_step: float, dx: float, h: float, layers: int, x_in: float,
                 x_out: float) -> tuple[np.ndarray, np.ndarray, dict]:
    """Particle positions, kinds and the geometry record of the step channel.

    The fluid lattice (spacing ``dx``, cell-centred, so the walls lie half a spacing from the
    first rows) spans [x_in, x_out] with a buffer of at least 1.2 kernel supports (2h) beyond
    each end: INLET particles upstream of ``x_in``, OUTLET ones downstream of ``x_out``, both
    full at the start (no free surface at either end). The walls are the solid lattice
    within ``layers`` spacings of the fluid. ``geo`` holds dx, h, the layer count, the fluid
    box, the buffer length, the lattice's ends (xa, xb) and the per-particle ``normal`` and
    ``depth`` (zero for the fluid)."""
    buffer = buffer_length(dx, h)
    xa = x_in - buffer
    nx = round((x_out + buffer - xa) / dx)
    xb = xa + nx * dx
    ny = round(1.0 / dx)
    # the fluid: the lattice from (xa, 0), ny rows, without the step; x runs slowest, so
    # its inlet, fluid and outlet columns come in that order
    box = Box([xa, 0.0], [xb, ny * dx])
    x = fill(box, dx, minus=[Box([xa, 0.0], [0.0, h_step])], origin=[xa, 0.0])
    lay = Layout(dx, origin=[xa, 0.0])
    i_in, i_out = np.searchsorted(x[:, 0], [x_in, x_out])  # x < x_in, < x_out
    lay.add_fluid(x[:i_in], INLET)
    lay.add_fluid(x[i_in:i_out], FLUID)
    lay.add_fluid(x[i_out:], OUTLET)
    # the walls: on the lattice from the widened box's corner (xa − layers dx, −layers dx)
    lay.add_walls(walls_around(StepChannel(h_step, box.lo, box.hi), dx, layers,
                               origin=[xa - layers * dx, -layers * dx]))
    geo = {"dx": dx, "h": h, "layers": layers, "x_in": x_in, "x_out": x_out,
           "buffer": buffer, "xa": xa, "xb": xb, "normal": lay.normal, "depth": lay.depth}
    return lay.x, lay.kind.astype(int), geo
