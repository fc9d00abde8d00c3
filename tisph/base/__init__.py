"""The base layer: errors, typed parameters, the Taichi backend and the version. It imports
nothing else of tisph; every other layer may import it."""
