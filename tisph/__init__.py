"""tisph: Smoothed Particle Hydrodynamics on Taichi, built around Ting et al. (2006)'s
backward-facing step."""

__version__ = "0.1.0"
