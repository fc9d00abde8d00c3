"""Dam break (placeholder until its issue lands)."""

from .base import Scene


class DamBreak(Scene):
    name = "dam-break"
    summary = "2D dam break with free surface, vs Martin & Moyce 1952 (not built yet)"

    def build(self):
        from ..errors import UserError

        raise UserError("scene dam-break is not built yet")
