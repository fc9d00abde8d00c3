"""The backward-facing step's walls as functions of position, for closures that need the
distance to the nearest wall (``engine/physics/turbulence.py``'s mixing length).

Geometry as ``cases/bfs/scene.py``: H2 = 1, the step of height h_s occupies x < 0, y < h_s; the
walls are y = 1 (upper), y = 0 for x ≥ 0 (lower), y = h_s for x < 0 (step top) and the step
face x = 0, 0 ≤ y ≤ h_s.
"""

import taichi as ti


@ti.data_oriented
class StepWalls:
    """Wall distance d(x) and layer thickness δ(x) of the step channel. δ is the local
    channel's half-height (H1/2 upstream of the step, H2/2 downstream): the thickness of each
    wall's layer in a fully developed channel, Escudier's δ."""

    def __init__(self, step_height: float):
        self.hs = float(step_height)

    @ti.func
    def wall_distance(self, x):
        hs = self.hs
        d = 1.0 - x[1]  # upper wall
        if x[0] < 0.0:
            d = ti.min(d, x[1] - hs)  # step top
        else:
            d = ti.min(d, x[1])  # lower wall
            dy = ti.max(x[1] - hs, 0.0)  # the step face and its corner
            d = ti.min(d, ti.sqrt(x[0] * x[0] + dy * dy))
        return ti.max(d, 0.0)

    @ti.func
    def layer_thickness(self, x):
        delta = 0.5
        if x[0] < 0.0:
            delta = 0.5 * (1.0 - self.hs)
        return delta

    def describe(self) -> dict:
        return {"wall_distance": "nearest of the upper, lower, step-top walls and the step face",
                "layer_thickness": "half the local channel height (H1/2 for x < 0, H2/2 after)",
                "step_height": self.hs}
