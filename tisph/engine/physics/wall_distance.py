"""Distance to the nearest wall, for the closures that need it (the mixing length, k–ε), in
any dimension, from solid boxes.

A closure that models the whole Reynolds stress takes its length from the geometry: the
mixing length ℓ_m = min(κ d, λ δ) (``turbulence.py``) needs the wall distance d and the
layer thickness δ; k–ε (``k_epsilon.py``) needs d for its first row. A scene declares its
solids as axis-aligned boxes (``Scene.solids``), so d(x) is the smallest distance from x to
any box:

    d(x) = min_b |max(lo_b − x, 0, x − hi_b)|,

exact for boxes (zero inside one). δ, the thickness of each wall's layer, is the scene's
choice: half the channel height for a developed channel (Escudier's δ), half the side of a
cavity. A scene whose walls are not boxes supplies its own object with the same two
``ti.func`` (the step's ``cases/bfs/walls.py``).
"""

import taichi as ti


@ti.data_oriented
class BoxWalls:
    """d(x) to the nearest of ``boxes`` [(lo, hi), ...] and a uniform layer thickness."""

    def __init__(self, boxes: list, layer_thickness: float):
        if not boxes:
            raise ValueError("wall distance: no solid box declared")
        if not layer_thickness > 0:
            raise ValueError("wall distance: the layer thickness must be > 0")
        self.dim = len(boxes[0][0])
        self.lo = [[float(v) for v in b[0]] for b in boxes]
        self.hi = [[float(v) for v in b[1]] for b in boxes]
        self.delta = float(layer_thickness)

    @ti.func
    def wall_distance(self, x):
        d = 1e30
        for b in ti.static(range(len(self.lo))):
            g = ti.Vector.zero(float, self.dim)
            for a in ti.static(range(self.dim)):
                g[a] = ti.max(ti.max(self.lo[b][a] - x[a], x[a] - self.hi[b][a]), 0.0)
            d = ti.min(d, g.norm())
        return d

    @ti.func
    def layer_thickness(self, x):
        return self.delta

    def describe(self) -> dict:
        return {"wall_distance": f"nearest of {len(self.lo)} solid boxes",
                "layer_thickness": self.delta}
