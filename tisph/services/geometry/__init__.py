"""Geometry helpers for writing a case: lattice fills, wall layers with their normals and
depths, and the particle arrays a scene's ``build()`` hands to the engine.

A case is a fluid region and the solids around and inside it. Shapes (:class:`Box` and
:class:`Ball` in 2D and 3D, :class:`Polygon` in 2D, :class:`Mesh` — a closed STL surface read
through trimesh — in 3D) answer which lattice nodes they contain and where their boundary is
nearest; from that, :func:`fill` places fluid particles on the lattice nodes of a region
minus its obstacles, and :func:`walls_around` (containers; :func:`tank_walls` for an open top,
:func:`channel_walls` for two plates with periodic ends) and :func:`walls_inside` (obstacles)
place ``layers`` of wall particles on the same lattice, each with its depth below the fluid
boundary and its unit normal into the fluid — the conventions of the built-in scenes
(``cases/bfs/``), so that the generalised wall, wall functions and the body-force metric
(:mod:`tisph.services.analysis.body_force`) work on a new case unchanged.
:class:`Layout` gathers the groups, tags each wall group as a body and returns the arrays of a
:class:`~tisph.engine.model.ModelSpec`. The fills and walls may instead choose from nodes the
case gives (``grid``), such as :func:`lattice`'s, the lattice the built-in scenes have always
used. Everything is numpy and runs before Taichi starts.
"""

from tisph.services.geometry.arrays import lattice
from tisph.services.geometry.layout import (
    FACES,
    Layout,
    Walls,
    channel_walls,
    fill,
    nodes,
    tank_walls,
    walls_around,
    walls_inside,
)
from tisph.services.geometry.mesh import Mesh
from tisph.services.geometry.shapes import Ball, Box, Polygon, Shape

__all__ = [
    "FACES",
    "Ball",
    "Box",
    "Layout",
    "Mesh",
    "Polygon",
    "Shape",
    "Walls",
    "channel_walls",
    "fill",
    "lattice",
    "nodes",
    "tank_walls",
    "walls_around",
    "walls_inside",
]
