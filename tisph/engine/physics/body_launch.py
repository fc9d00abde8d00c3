"""A pass's loops, written once as a ``ti.func`` of dt (its ``body``), in a kernel of its
own. The same body shares a launch with its neighbours' when the step runs
(``engine/physics/launch.py``), so a pass is never written twice, as a kernel and as a body.
(No ``from __future__ import annotations`` here: Taichi reads the kernel's annotation.)"""

from collections.abc import Callable

import taichi as ti


@ti.data_oriented
class BodyLaunch:
    """``body(dt)`` in one kernel."""

    def __init__(self, body: Callable):
        self.bodies = [body]

    @ti.kernel
    def run(self, dt: float):
        for body in ti.static(self.bodies):
            body(dt)
