"""Solid and fluid regions as shapes: an inside test and the nearest boundary point, in numpy.

Every helper of :mod:`tisph.services.geometry` needs two things of a region: which lattice nodes lie
inside it (the fluid fill, the solid of an obstacle) and, for a node near it, the nearest
point of its boundary (a wall particle's depth is the distance to that point and its normal
the direction to it). A shape provides exactly these, plus its bounding box and its measure
(area in 2D, volume in 3D), for boxes and balls in 2D and 3D and simple polygons in 2D;
:class:`~tisph.services.geometry.mesh.Mesh` adds closed triangle surfaces in 3D.
"""

from __future__ import annotations

import math

import numpy as np

#: points handled per block by the pairwise (points × edges) computations, to bound memory
BLOCK = 4096


class Shape:
    """A closed region of the plane or of space."""

    dim = 2

    def inside(self, x: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        """Boolean array: which of the points x (n, dim) lie inside."""
        raise NotImplementedError

    def nearest(self, x: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        """The nearest boundary point (n, dim) to each of the points x (n, dim)."""
        raise NotImplementedError

    def near_boundary(self, x: np.ndarray, dist: float) -> np.ndarray:
        """Which points may lie within ``dist`` of the boundary (a superset is fine: it only
        spares :meth:`nearest` the points that surely do not)."""
        return np.ones(len(x), dtype=bool)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - abstract
        """The bounding box (lo, hi)."""
        raise NotImplementedError

    def measure(self) -> float:  # pragma: no cover - abstract
        """Area (2D) or volume (3D)."""
        raise NotImplementedError

    def describe(self) -> dict:  # pragma: no cover - abstract
        """What the shape is, as JSON (a run's ``scene.json`` records its solids, and
        ``--init-from`` compares two runs' geometry by it)."""
        raise NotImplementedError

    def inside_by(self, x: np.ndarray, margin: float) -> np.ndarray:
        """Which points lie inside by more than ``margin`` (their distance to the nearest
        boundary point): the instability watch's test of a particle through a wall, with
        the margin putting the line on the first row of wall particles."""
        x = _points(x, self.dim)
        out = self.inside(x)
        if out.any() and margin > 0:
            xi = x[out]
            out[np.flatnonzero(out)] = np.linalg.norm(xi - self.nearest(xi), axis=1) > margin
        return out


def _points(x, dim: int) -> np.ndarray:
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != dim:
        raise ValueError(f"points must be an (n, {dim}) array, got shape {x.shape}")
    return x


class Box(Shape):
    """The axis-aligned box lo ≤ x < hi (2D or 3D). Half-open like
    :func:`tisph.cases.base.lattice`, so that a box and its lattice agree on every node."""

    def __init__(self, lo, hi):
        self.lo = np.asarray(lo, dtype=np.float64)
        self.hi = np.asarray(hi, dtype=np.float64)
        if self.lo.shape != self.hi.shape or self.lo.ndim != 1 or len(self.lo) not in (2, 3):
            raise ValueError(f"Box: lo and hi must both have 2 or 3 components, got {lo}, {hi}")
        if np.any(self.hi <= self.lo):
            raise ValueError(f"Box: hi {list(hi)} must exceed lo {list(lo)} on every axis")
        self.dim = len(self.lo)

    def inside(self, x):
        x = _points(x, self.dim)
        out = (x[:, 0] >= self.lo[0]) & (x[:, 0] < self.hi[0])
        for a in range(1, self.dim):  # axis by axis: no (n, dim) temporaries
            out &= (x[:, a] >= self.lo[a]) & (x[:, a] < self.hi[a])
        return out

    def nearest(self, x):
        """Outside: the clamped point (a face, an edge or a corner). Inside: the projection
        onto the nearest face (the first axis wins a tie, e.g. on a diagonal)."""
        x = _points(x, self.dim)
        q = np.clip(x, self.lo, self.hi)
        ins = self.inside(x)
        if ins.any():
            xi = x[ins]
            gaps = np.concatenate([xi - self.lo, self.hi - xi], axis=1)  # (n, 2 dim)
            k = np.argmin(gaps, axis=1)
            axis, upper = k % self.dim, k >= self.dim
            qi = xi.copy()
            rows = np.arange(len(xi))
            qi[rows, axis] = np.where(upper, self.hi[axis], self.lo[axis])
            q[ins] = qi
        return q

    def bounds(self):
        return self.lo.copy(), self.hi.copy()

    def measure(self):
        return float(np.prod(self.hi - self.lo))

    def describe(self):
        return {"shape": "box", "lo": self.lo.tolist(), "hi": self.hi.tolist()}


class Ball(Shape):
    """|x − centre| < radius: a circle in 2D, a sphere in 3D."""

    def __init__(self, centre, radius: float):
        self.centre = np.asarray(centre, dtype=np.float64)
        if self.centre.ndim != 1 or len(self.centre) not in (2, 3):
            raise ValueError(f"Ball: the centre must have 2 or 3 components, got {centre}")
        if radius <= 0:
            raise ValueError(f"Ball: radius must be positive, got {radius}")
        self.radius = float(radius)
        self.dim = len(self.centre)

    def inside(self, x):
        x = _points(x, self.dim)
        return np.linalg.norm(x - self.centre, axis=1) < self.radius

    def nearest(self, x):
        x = _points(x, self.dim)
        d = x - self.centre
        r = np.linalg.norm(d, axis=1)
        e = np.zeros_like(d)
        e[:, 0] = 1.0  # the centre itself: any boundary point is nearest
        e = np.where(r[:, None] > 0, d / np.where(r > 0, r, 1.0)[:, None], e)
        return self.centre + self.radius * e

    def bounds(self):
        return self.centre - self.radius, self.centre + self.radius

    def measure(self):
        return math.pi * self.radius ** 2 if self.dim == 2 else (
            4.0 / 3.0 * math.pi * self.radius ** 3)

    def describe(self):
        return {"shape": "ball", "centre": self.centre.tolist(), "radius": self.radius}


def nearest_on_segments(x: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The nearest point to each of the points x (n, d) on the union of the segments
    [a_k, b_k] (m, d): brute force over the segments, by blocks of points."""
    ab = b - a
    ll = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
    out = np.empty_like(x)
    for s in range(0, len(x), BLOCK):
        p = x[s:s + BLOCK, None, :]  # (n, 1, d)
        t = np.clip(np.einsum("nmd,md->nm", p - a, ab) / ll, 0.0, 1.0)
        q = a + t[..., None] * ab  # (n, m, d)
        k = np.argmin(np.einsum("nmd,nmd->nm", q - p, q - p), axis=1)
        out[s:s + BLOCK] = q[np.arange(len(k)), k]
    return out


class Polygon(Shape):
    """A simple polygon (2D) given by its vertices in order, either orientation; the last
    vertex joins the first. Inside by the even–odd crossing rule on a ray along +x."""

    dim = 2

    def __init__(self, vertices):
        v = np.asarray(vertices, dtype=np.float64)
        if v.ndim != 2 or v.shape[1] != 2 or len(v) < 3:
            raise ValueError(f"Polygon: give at least 3 vertices (x, y), got shape {v.shape}")
        if np.allclose(v[0], v[-1]):
            v = v[:-1]
        self.vertices = v
        self.a = v
        self.b = np.roll(v, -1, axis=0)
        if abs(self.signed_area()) <= 0:
            raise ValueError("Polygon: the vertices enclose no area")

    def signed_area(self) -> float:
        """Shoelace formula: positive for counter-clockwise vertices."""
        a, b = self.a, self.b
        return 0.5 * float(np.sum(a[:, 0] * b[:, 1] - b[:, 0] * a[:, 1]))

    def inside(self, x):
        x = _points(x, 2)
        out = np.empty(len(x), dtype=bool)
        ax, ay, bx, by = self.a[:, 0], self.a[:, 1], self.b[:, 0], self.b[:, 1]
        for s in range(0, len(x), BLOCK):
            px = x[s:s + BLOCK, 0:1]
            py = x[s:s + BLOCK, 1:2]
            spans = (ay > py) != (by > py)  # the edge crosses the horizontal through p
            with np.errstate(divide="ignore", invalid="ignore"):
                xc = ax + (py - ay) * (bx - ax) / (by - ay)
            crossings = np.sum(spans & (px < xc), axis=1)
            out[s:s + BLOCK] = crossings % 2 == 1
        return out

    def nearest(self, x):
        return nearest_on_segments(_points(x, 2), self.a, self.b)

    def bounds(self):
        return self.vertices.min(axis=0), self.vertices.max(axis=0)

    def measure(self):
        return abs(self.signed_area())

    def describe(self):
        return {"shape": "polygon", "vertices": self.vertices.tolist()}
