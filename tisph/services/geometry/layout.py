"""Lattice fills, wall layers and their assembly into the particle arrays a scene builds.

All particles of a case are nodes origin + (k + ½) dx of one square (cubic) lattice, each
coordinate computed from its integer index so that every group gets the same floats — so
that a fill, the walls around it and the walls of an obstacle meet without gaps or overlaps,
and every particle starts with the volume dx^d. A case may instead hand the fills and walls
the nodes to choose from (``grid``): the built-in scenes pass their own
:func:`~tisph.services.geometry.arrays.lattice` (``np.arange`` rows, the same nodes to within
an ulp), so that their particles keep the floats they have always had. A wall particle carries
the two quantities wall functions and the generalised wall need (the ``wall_normal`` and
``wall_depth`` fields of ``engine/physics/wall_function.py``, the convention of
``cases/bfs/``): its depth, the distance to the nearest point of the fluid region's boundary,
and its normal, the unit vector from the particle to that point (out of the wall, into the
fluid). A wall is made of the solid nodes whose depth is less than ``layers`` dx (round
corners), or, around a box, of the solid nodes within ``layers`` dx of it along every axis
(square corners: the full frame a lattice tank is usually given; the corner blocks' depths
then reach √d layers); inside a solid obstacle, of all its nodes. With layers ≥ 2h/dx (the
scenes' rule) every fluid particle near a flat wall sees a full kernel support of fluid and
wall particles, as the generalised wall needs (Adami, Hu & Adams 2012).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from tisph.engine.fields.kinds import FLUID, WALL
from tisph.services.geometry.arrays import particle_arrays
from tisph.services.geometry.shapes import Box, Shape

#: face names of a box: (axis, 0 for the low face / 1 for the high face)
FACES = {"-x": (0, 0), "+x": (0, 1), "-y": (1, 0), "+y": (1, 1), "-z": (2, 0), "+z": (2, 1)}


def nodes(lo, hi, dx: float, origin=None) -> np.ndarray:
    """Nodes origin + (k + ½) dx of the lattice in the box [lo, hi] widened to whole cells."""
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    o = np.zeros_like(lo) if origin is None else np.asarray(origin, dtype=np.float64)
    k0 = np.floor((lo - o) / dx + 1e-9).astype(np.int64)
    k1 = np.ceil((hi - o) / dx - 1e-9).astype(np.int64)
    # each coordinate from its integer index, so that a node computed for two groups is
    # the same float (an inside test then decides it once)
    dim = len(lo)
    axes = [o[a] + (np.arange(k0[a], k1[a]) + 0.5) * dx for a in range(dim)]
    # the meshgrid (indexing "ij", the last axis fastest), written in place
    out = np.empty(tuple(len(ax) for ax in axes) + (dim,))
    for a, ax in enumerate(axes):
        out[..., a] = ax.reshape([-1 if b == a else 1 for b in range(dim)])
    return out.reshape(-1, dim)


def _grid(grid, dim: int) -> np.ndarray:
    """The candidate nodes a case gave, checked: an (n, dim) float array."""
    g = np.asarray(grid, dtype=np.float64)
    if g.ndim != 2 or g.shape[1] != dim:
        raise ValueError(f"grid: give the candidate nodes as an (n, {dim}) array, "
                         f"got shape {g.shape}")
    return g


def fill(shape: Shape, dx: float, minus: Sequence[Shape] = (), origin=None,
         grid=None) -> np.ndarray:
    """The lattice nodes inside ``shape`` and inside none of ``minus`` (obstacles, other
    phases), shape (n, dim): the fluid of a box, a polygon or a closed mesh. ``grid``: the
    nodes to choose from, in their order (a case's own lattice), instead of the lattice
    nodes of the shape's bounds."""
    for m in minus:
        if m.dim != shape.dim:
            raise ValueError(f"fill: a {m.dim}D shape cannot be cut from a {shape.dim}D one")
    x = nodes(*shape.bounds(), dx, origin) if grid is None else _grid(grid, shape.dim)
    keep = shape.inside(x)
    for m in minus:
        keep &= ~m.inside(x)
    return np.compress(keep, x, axis=0)  # x[keep], without the boolean index's cost


@dataclass
class Walls:
    """Wall particles: positions ``x`` (n, dim), unit ``normal`` (n, dim) into the fluid,
    ``depth`` (n,) below the fluid region's boundary."""

    x: np.ndarray
    normal: np.ndarray
    depth: np.ndarray

    def __len__(self) -> int:
        return len(self.x)


def _check_layers(layers: int) -> int:
    if int(layers) != layers or layers < 1:
        raise ValueError(f"layers must be a positive integer, got {layers}")
    return int(layers)


def _band(x: np.ndarray, shape: Shape, width: float, solid_inside: bool,
          square: bool = False) -> Walls:
    """The nodes x on the solid side of ``shape``'s boundary within ``width`` of it: by
    their distance to it, or (``square``, a box's outside) along every axis."""
    ins = shape.inside(x)
    x = np.compress(ins if solid_inside else ~ins, x, axis=0)
    if square:  # the box's frame: the largest per-axis gap to the box below width
        gap = np.maximum(np.maximum(shape.lo - x, x - shape.hi), 0.0)
        x = x[np.max(gap, axis=1, initial=0.0) < width]
    else:
        x = x[shape.near_boundary(x, width)]
    q = shape.nearest(x)
    # np.hypot rather than the root of the summed squares: it cannot overflow or underflow
    # (the depths the built-in step's walls have always had)
    d = np.hypot.reduce(q - x, axis=1)
    keep = (d > 0) if square else (d < width) & (d > 0)
    x, q, d = x[keep], q[keep], d[keep]
    return Walls(x, (q - x) / d[:, None], d)


def walls_around(shape: Shape, dx: float, layers: int, open: Sequence[str] = (),
                 origin=None, corners: str = "round", grid=None) -> Walls:
    """``layers`` of wall particles outside ``shape`` (a container: a box, a polygon, a closed
    mesh). A box may leave faces ``open`` ("-x", "+x", "-y", "+y", "-z", "+z"): the wall
    then stops at that face's plane (an open-top tank) or, with both faces of an axis open,
    spans the box along it (the plates of a channel periodic on that axis). ``corners``:
    "round" keeps the nodes closer than ``layers`` dx to the shape; "square" (a box only)
    keeps its whole frame, the nodes within ``layers`` dx of it along every axis, corner
    blocks full. ``grid``: the nodes to choose from, in their order (a case's own lattice)."""
    width = _check_layers(layers) * dx
    if corners not in ("round", "square"):
        raise ValueError(f"walls_around: corners must be 'round' or 'square', got {corners!r}")
    if corners == "square" and not isinstance(shape, Box):
        raise ValueError("walls_around: square corners are for a Box only")
    lo, hi = shape.bounds()
    lo, hi = lo - width, hi + width
    if open:
        if not isinstance(shape, Box):
            raise ValueError("walls_around: open faces are for a Box only")
        for face in open:
            if face not in FACES or FACES[face][0] >= shape.dim:
                raise ValueError(f"walls_around: unknown face {face!r} of a {shape.dim}D box; "
                                 f"faces: {', '.join(list(FACES)[:2 * shape.dim])}")
            axis, side = FACES[face]
            if side == 0:
                lo[axis] = shape.lo[axis]
            else:
                hi[axis] = shape.hi[axis]
    x = nodes(lo, hi, dx, origin) if grid is None else _grid(grid, shape.dim)
    if open:  # the lattice rounds out to whole cells: trim to the open faces' planes
        x = x[np.all((x >= lo) & (x < hi), axis=1)]
    return _band(x, shape, width, solid_inside=False, square=corners == "square")


def walls_inside(shape: Shape, dx: float, layers: int, origin=None, grid=None,
                 solid: bool = False) -> Walls:
    """``layers`` of wall particles inside ``shape``, an obstacle in the fluid (a square or
    circular cylinder, a polygon, a closed mesh); nodes deeper than the layers are left out
    (a hollow body: they would see no fluid), or, with ``solid``, kept (every node inside,
    a body of solid wall lattice). Normals point out of the obstacle. ``grid``: the nodes to
    choose from, in their order (a case's own lattice)."""
    width = math.inf if solid else _check_layers(layers) * dx
    x = nodes(*shape.bounds(), dx, origin) if grid is None else _grid(grid, shape.dim)
    return _band(x, shape, width, solid_inside=True)


def tank_walls(box: Box, dx: float, layers: int, up: int | None = None,
               origin=None, corners: str = "round", grid=None) -> Walls:
    """Floor and side walls of an open-top tank ``box``: no wall on the high face of axis
    ``up`` (default the last axis, y in 2D and z in 3D); the side walls rise to box.hi[up].
    ``corners`` and ``grid`` as :func:`walls_around`."""
    up = box.dim - 1 if up is None else up
    return walls_around(box, dx, layers, open=[f"+{'xyz'[up]}"], origin=origin,
                        corners=corners, grid=grid)


def channel_walls(box: Box, dx: float, layers: int, axis: int = 1, origin=None,
                  grid=None) -> Walls:
    """The two plates of a channel: walls on the faces normal to ``axis`` only (default y),
    spanning the box along the other axes, which are then periodic. ``grid`` as
    :func:`walls_around` (the nodes of one plate give that plate alone)."""
    faces = [f"{s}{'xyz'[a]}" for a in range(box.dim) if a != axis for s in "-+"]
    return walls_around(box, dx, layers, open=faces, origin=origin, grid=grid)


class Layout:
    """The particles of a case, gathered group by group: fluid fills and wall groups, each
    wall group one solid body (an integer id, 0, 1, …, for
    :class:`tisph.services.analysis.body_force.BodyForces`) unless told to join an earlier one.
    ``order``: "groups" gives the particles group by group, in the order added; "lattice"
    in the order of their lattice nodes, the first axis slowest and the last fastest (the
    order of one :func:`~tisph.services.geometry.arrays.lattice` over them all, fluid and
    walls interleaved)."""

    def __init__(self, dx: float, origin=None, order: str = "groups"):
        if dx <= 0:
            raise ValueError(f"dx must be positive, got {dx}")
        if order not in ("groups", "lattice"):
            raise ValueError(f"Layout: order must be 'groups' or 'lattice', got {order!r}")
        self.dx = float(dx)
        self.origin = origin
        self.order = order
        self._perm: np.ndarray | None = None
        self._x: list[np.ndarray] = []
        self._kind: list[np.ndarray] = []
        self._normal: list[np.ndarray] = []
        self._depth: list[np.ndarray] = []
        self._body: list[np.ndarray] = []
        self.n_bodies = 0

    def _add(self, x, kind, normal, depth, body) -> None:
        x = np.asarray(x, dtype=np.float64)
        if self._x and x.shape[1] != self._x[0].shape[1]:
            raise ValueError("Layout: 2D and 3D particles cannot be mixed")
        n = len(x)
        self._perm = None
        self._x.append(x)
        self._kind.append(np.full(n, kind, dtype=np.int32))
        self._normal.append(np.zeros_like(x) if normal is None else normal)
        self._depth.append(np.zeros(n) if depth is None else depth)
        self._body.append(np.full(n, body, dtype=np.int32))

    def add_fluid(self, x: np.ndarray, kind: int = FLUID) -> None:
        """Add fluid particles (``kind`` FLUID, or INLET/OUTLET for open-boundary buffers)."""
        self._add(x, kind, None, None, -1)

    def add_walls(self, walls: Walls, body: int | None = None) -> int:
        """Add a wall group as a new body (or as part of ``body``); returns its body id."""
        if body is None:
            body = self.n_bodies
        elif not 0 <= body < self.n_bodies:
            raise ValueError(f"Layout: body {body} does not exist (0..{self.n_bodies - 1})")
        self.n_bodies = max(self.n_bodies, body + 1)
        self._add(walls.x, WALL, walls.normal, walls.depth, body)
        return body

    def _keys(self, x: np.ndarray) -> np.ndarray:
        """The integer lattice index of each node, (n, dim), from 0 on every axis."""
        o = 0.0 if self.origin is None else np.asarray(self.origin, dtype=np.float64)
        keys = np.round((x - o) / self.dx - 0.5).astype(np.int64)
        return keys - keys.min(axis=0)

    def _cat(self, parts) -> np.ndarray:
        if not parts:
            raise ValueError("Layout: no particles added")
        out = np.concatenate(parts)
        if self.order == "groups":
            return out
        if self._perm is None:  # lexsort's last key is its primary one
            self._perm = np.lexsort(self._keys(np.concatenate(self._x)).T[::-1])
        return out[self._perm]

    @property
    def x(self) -> np.ndarray:
        return self._cat(self._x)

    @property
    def kind(self) -> np.ndarray:
        return self._cat(self._kind)

    @property
    def normal(self) -> np.ndarray:
        return self._cat(self._normal)

    @property
    def depth(self) -> np.ndarray:
        return self._cat(self._depth)

    @property
    def body(self) -> np.ndarray:
        """Body id per particle (−1 for fluid), in the order of :meth:`particles`."""
        return self._cat(self._body)

    def bounds(self) -> tuple[list, list]:
        """The box of the lattice cells the particles occupy: a domain for
        :func:`tisph.cases.base.as_domain` (on a periodic axis, the fill's box)."""
        x = self.x
        return ([float(c) for c in x.min(axis=0) - 0.5 * self.dx],
                [float(c) for c in x.max(axis=0) + 0.5 * self.dx])

    def check(self) -> None:
        """Refuse two particles on one lattice node (overlapping groups)."""
        keys = self._keys(self.x)
        span = keys.max(axis=0) + 1
        if np.prod(span.astype(np.float64)) < 2.0 ** 62:  # one integer a node: a 1D sort
            flat = keys[:, 0]
            for a in range(1, keys.shape[1]):
                flat = flat * span[a] + keys[:, a]
            flat = np.sort(flat)
            dup = int(np.count_nonzero(flat[1:] == flat[:-1]))
        else:
            dup = len(keys) - len(np.unique(keys, axis=0))
        if dup:
            raise ValueError(f"Layout: {dup} particles share a lattice node with another "
                             "(a wall group overlaps the fluid or another wall group)")

    def particles(self, rho0: float, v: np.ndarray | None = None,
                  wall_geometry: bool = False) -> dict:
        """The particle arrays of a ModelSpec (x, v, rho, m, kind, p; ``wall_normal`` and
        ``wall_depth`` too with ``wall_geometry``, for the wall functions)."""
        self.check()
        out = particle_arrays(self.x, self.kind, rho0, self.dx, v)
        if wall_geometry:
            out["wall_normal"] = self.normal
            out["wall_depth"] = self.depth
        return out
