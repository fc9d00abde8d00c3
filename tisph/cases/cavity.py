"""Lid-driven cavity (placeholder until its issue lands)."""

from .base import Scene


class LidDrivenCavity(Scene):
    name = "cavity"
    summary = "lid-driven cavity, Re 100/1000, vs Ghia et al. 1982 (not built yet)"

    def build(self):
        from ..errors import UserError

        raise UserError("scene cavity is not built yet")
