"""Particle kinds: the integer tag every particle carries in ``ParticleState.kind``.

Plain constants with no Taichi import, so that numpy-only code (geometry, analysis of saved
output) can name the kinds without starting the backend."""

FLUID = 0
WALL = 1
INLET = 2
OUTLET = 3
SPARE = 4  # parked: excluded from the neighbour search and from every pass
KIND_NAMES = {FLUID: "fluid", WALL: "wall", INLET: "inlet", OUTLET: "outlet", SPARE: "spare"}
