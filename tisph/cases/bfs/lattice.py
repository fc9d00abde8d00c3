"""The backward-facing step's particles: the fluid lattice with its inflow and outflow buffers,
and the wall layers with each wall particle's inward normal and depth.

Geometry as ``cases/bfs/scene.py``: H2 = 1, the step of height h_s occupies x < 0, y < h_s;
the fluid fills x ≥ 0, 0 ≤ y ≤ 1 and x < 0, h_s ≤ y ≤ 1. The normals and depths are those of the
nearest point of that closed fluid region, which the wall functions (eq. 8–9) use to place each wall
particle's log law.
"""

import math

import numpy as np

from tisph.engine.fields.state import FLUID, INLET, OUTLET, WALL


def nearest_fluid_point(h_step: float, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Nearest point of the closed fluid region to each solid point (x, y): the nearer of
    its projections on the downstream channel (x ≥ 0, 0 ≤ y ≤ 1) and on the inlet channel
    (any x, h_s ≤ y ≤ 1)."""
    down = np.stack([np.maximum(x, 0.0), np.clip(y, 0.0, 1.0)], 1)
    inlet = np.stack([x, np.clip(y, h_step, 1.0)], 1)
    d_down = np.hypot(down[:, 0] - x, down[:, 1] - y)
    d_inlet = np.hypot(inlet[:, 0] - x, inlet[:, 1] - y)
    return np.where((d_down <= d_inlet)[:, None], down, inlet)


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
    gx, gy = np.meshgrid(xa + (np.arange(nx) + 0.5) * dx, (np.arange(ny) + 0.5) * dx,
                         indexing="ij")
    gx, gy = gx.ravel(), gy.ravel()
    inside = (gx >= 0) | (gy >= h_step)
    fx, fy = gx[inside], gy[inside]
    kind = np.full(len(fx), FLUID)
    kind[fx < x_in] = INLET
    kind[fx >= x_out] = OUTLET
    wx, wy = np.meshgrid(xa - layers * dx + (np.arange(nx + 2 * layers) + 0.5) * dx,
                         -layers * dx + (np.arange(ny + 2 * layers) + 0.5) * dx, indexing="ij")
    wx, wy = wx.ravel(), wy.ravel()
    solid = (wy > 1.0) | (wy < 0.0) | ((wx < 0.0) & (wy < h_step))
    wx, wy = wx[solid], wy[solid]
    nearest = nearest_fluid_point(h_step, wx, wy)
    dist = np.hypot(nearest[:, 0] - wx, nearest[:, 1] - wy)
    near = dist < layers * dx
    wx, wy, nearest, dist = wx[near], wy[near], nearest[near], dist[near]
    normal = np.stack([nearest[:, 0] - wx, nearest[:, 1] - wy], 1) / dist[:, None]
    x = np.concatenate([np.stack([fx, fy], 1), np.stack([wx, wy], 1)])
    kinds = np.concatenate([kind, np.full(len(wx), WALL)])
    geo = {"dx": dx, "h": h, "layers": layers, "x_in": x_in, "x_out": x_out,
           "buffer": buffer, "xa": xa, "xb": xb,
           "normal": np.concatenate([np.zeros((len(fx), 2)), normal]),
           "depth": np.concatenate([np.zeros(len(fx)), dist])}
    return x, kinds, geo
