"""Particle state (structure of arrays) and neighbour search."""
