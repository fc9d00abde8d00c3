"""Backward-facing step (placeholder until its issue lands)."""

from .base import Scene


class BackwardFacingStep(Scene):
    name = "bfs"
    summary = "backward-facing step, Re 132,000 (Ting et al. 2006) (not built yet)"

    def build(self):
        from ..errors import UserError

        raise UserError("scene bfs is not built yet")
