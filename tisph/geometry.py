"""The public name of the case-geometry service, :mod:`tisph.services.geometry`: shapes, lattice
fills, wall layers with their normals, and the :class:`Layout` that gathers them into a
scene's particle arrays (``from tisph.geometry import Box, Layout, fill``). Plain numpy: no
Taichi."""

from tisph.services.geometry import *  # noqa: F403  (the same names)
from tisph.services.geometry import __all__  # noqa: F401
