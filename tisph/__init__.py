"""tisph: Smoothed Particle Hydrodynamics on Taichi, built around Ting et al. (2006)'s
backward-facing step."""

import os as _os

# keep stdout for results (e.g. --explain JSON): no Taichi banner
_os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "False")

__version__ = "0.1.0"
