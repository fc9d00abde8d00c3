"""Colour maps as 256 x 3 ``uint8`` lookup tables, and float images to RGB with fixed limits.

Tables are sampled from matplotlib's colour maps once, at import. ``viridis`` (perceptually
uniform, sequential) and ``coolwarm`` (diverging, Moreland 2009) are the defaults; ``kinds``
is a small categorical table for the particle-kind picture.
"""

from __future__ import annotations

import cv2
import numpy as np

BACKGROUND = (255, 255, 255)  # RGB of empty pixels (no particle nearby)
SOLID_GREY = (150, 150, 150)  # RGB of walls and solid boxes

SEQUENTIAL = ("viridis", "magma", "inferno", "plasma", "cividis", "gray")
DIVERGING = ("coolwarm", "RdBu_r", "seismic", "bwr")
_KIND_COLOURS = [(40, 90, 200), (150, 150, 150), (40, 170, 70), (210, 60, 50), (240, 200, 0)]


def _sample_matplotlib(name: str) -> np.ndarray:
    """Sample matplotlib's colour map ``name`` at 256 evenly spaced points, as uint8 RGB."""
    import matplotlib

    cmap = matplotlib.colormaps[name]
    rgba = cmap(np.linspace(0.0, 1.0, 256))
    return np.clip(np.rint(rgba[:, :3] * 255.0), 0, 255).astype(np.uint8)


def _categorical(colours) -> np.ndarray:
    """A table of ``len(colours)`` equal bands (nearest class for values 0 .. len-1)."""
    k = len(colours)
    idx = np.minimum((np.arange(256) * k) // 256, k - 1)
    return np.asarray(colours, dtype=np.uint8)[idx]


COLORMAPS: dict[str, np.ndarray] = {name: _sample_matplotlib(name)
                                    for name in SEQUENTIAL + DIVERGING}
COLORMAPS["kinds"] = _categorical(_KIND_COLOURS)


def names() -> list[str]:
    """Names of the available colour maps."""
    return sorted(COLORMAPS)


def get(name: str) -> np.ndarray:
    """The 256 x 3 uint8 table of colour map ``name`` (KeyError when unknown)."""
    return COLORMAPS[name]


def normalise(img: np.ndarray, vmin: float, vmax: float) -> np.ndarray:
    """(img - vmin) / (vmax - vmin) clipped to [0, 1] (float32); NaN stays NaN."""
    if not vmax > vmin:
        raise ValueError(f"colour limits need vmax > vmin, got {vmin}, {vmax}")
    t = (np.asarray(img, dtype=np.float32) - np.float32(vmin)) * np.float32(1.0 / (vmax - vmin))
    return np.clip(t, 0.0, 1.0, out=t)


def indices(img: np.ndarray, vmin: float, vmax: float, levels: int = 256):
    """Lookup-table indices (uint8, rounded) of a float image with limits vmin..vmax, and the
    mask of its NaN pixels (index 0 there)."""
    t = normalise(img, vmin, vmax)
    nan = np.isnan(t)
    t *= np.float32(levels - 1)
    t += np.float32(0.5)
    t[nan] = 0.0
    return t.astype(np.uint8), nan


def apply(img: np.ndarray, vmin: float, vmax: float, cmap: str | np.ndarray = "viridis",
          background=BACKGROUND) -> np.ndarray:
    """Map a float image (H, W) to RGB uint8 (H, W, 3) through a 256-entry lookup table with
    the fixed limits ``vmin``..``vmax`` (values outside are clipped to the end colours); NaN
    pixels get ``background``."""
    table = get(cmap) if isinstance(cmap, str) else np.asarray(cmap, dtype=np.uint8)
    if table.shape != (256, 3):
        raise ValueError(f"colour tables are 256 x 3, got {table.shape}")
    idx, nan = indices(img, vmin, vmax)
    rgb = cv2.LUT(cv2.merge([idx, idx, idx]), table.reshape(1, 256, 3))
    paint(rgb, nan, background)
    return rgb


_SOLID_CACHE: dict = {}


def paint(rgb: np.ndarray, mask: np.ndarray, colour) -> np.ndarray:
    """Set the ``mask`` pixels of the RGB uint8 image ``rgb`` to ``colour``, in place."""
    mask = np.ascontiguousarray(mask, dtype=bool)
    if not mask.any():
        return rgb
    key = (rgb.shape, tuple(int(c) for c in colour))
    solid = _SOLID_CACHE.get(key)
    if solid is None:
        if len(_SOLID_CACHE) > 8:
            _SOLID_CACHE.clear()
        solid = np.empty(rgb.shape, np.uint8)
        solid[:] = np.asarray(colour, dtype=np.uint8)
        _SOLID_CACHE[key] = solid
    cv2.copyTo(solid, mask.view(np.uint8), rgb)
    return rgb
