"""SPH interpolation of particle quantities onto a pixel grid, with the engine's kernel and
cell grid.

For every pixel centre x the picture shows the Shepard-normalised SPH interpolant

    q(x) = sum_b V_b q_b W(|x - x_b|, h) / sum_b V_b W(|x - x_b|, h),   V_b = m_b / rho_b,

with the engine's smoothing kernel W (``tisph.engine.physics.kernel``, Wendland C2 unless
asked otherwise) in the particles' dimension, summed over fluid, inlet and outlet particles.
Wall particles add only to a separate weight sum, which marks pixels where walls dominate;
spare (parked) particles are ignored. A 2D run is drawn in its own plane; a 3D particle set
on a slice plane x[axis] = at (:class:`SlicePlane`), each pixel centre then being a point
of that plane in 3D, which sees the particles within a support on both sides of it.

The sums run on the engine's cell grid (``tisph.engine.fields.cell_grid``, the neighbour
search's counting sort) so that each pixel visits only the particles of the cells around
it: the cost is O(pixels x neighbours), not O(pixels x N). ``sampler.py`` holds that Taichi
half; this module checks the input, normalises the sums, resizes them and draws the masks.

Each :class:`Rasteriser` owns its Taichi fields, sized once for its particle count, view and
evaluation grid, and compiles its kernels (the cell grid's among them) for them at its first
render, about a second on the CPU (less from Taichi's offline cache); later render calls
reuse both, so one rasteriser per picture size serves a whole run.
"""

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from tisph.engine.physics.kernel import KERNELS, make_kernel
from tisph.services.render.sampler import SlicePlane, SliceSampler

__all__ = ["Raster", "Rasteriser", "SlicePlane", "solid_mask"]

Box = tuple[Sequence[float], Sequence[float]]  # an axis-aligned box (lo, hi)


@dataclass
class Raster:
    """One interpolated picture. Arrays are (height, width), row 0 at the top (y = hi).

    ``sums`` (height, width, 4): sum_f V W, sum_f V W q0, sum_f V W q1, sum_w V W;
    ``fluid``, ``wall`` (wall-dominated or inside a solid box), ``empty``: boolean masks;
    ``channels``: 2 interpolated channels, or 1 derived channel. :meth:`channel` gives the
    Shepard-normalised values, NaN where not fluid.
    """

    sums: np.ndarray
    fluid: np.ndarray
    wall: np.ndarray
    empty: np.ndarray
    lo: tuple
    hi: tuple
    channels: int = 2

    @property
    def shape(self) -> tuple[int, int]:
        return self.fluid.shape

    @property
    def fluid_weight(self) -> np.ndarray:
        """sum V W over fluid, inlet and outlet particles."""
        return self.sums[..., 0]

    @property
    def wall_weight(self) -> np.ndarray:
        """sum V W over wall particles."""
        return self.sums[..., 3]

    @property
    def pixel_size(self) -> tuple[float, float]:
        """(dx, dy) of one pixel in world units."""
        h, w = self.shape
        return ((self.hi[0] - self.lo[0]) / w, (self.hi[1] - self.lo[1]) / h)

    def channel(self, k: int = 0) -> np.ndarray:
        """Channel ``k``: sum_f V W q_k / sum_f V W (float32), NaN outside the fluid."""
        if not 0 <= k < self.channels:
            raise IndexError(f"channel {k} of a {self.channels}-channel raster")
        wf = self.sums[..., 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            v = self.sums[..., 1 + k] / wf
        return np.where(self.fluid, v, np.float32(np.nan))

    @property
    def value(self) -> np.ndarray:
        """All channels, (height, width, channels)."""
        return np.stack([self.channel(k) for k in range(self.channels)], axis=-1)


def solid_mask(solids: Sequence[Box], lo: Sequence[float], hi: Sequence[float], width: int,
               height: int, plane: SlicePlane | None = None) -> np.ndarray:
    """Boolean (height, width) mask of the pixel centres inside any axis-aligned box
    ``(lo, hi)`` of ``solids`` (boxes may reach far outside the view; they are clipped).

    On a 3D slice the boxes are 3D: a box that the plane crosses masks its cross-section,
    in the plane's image axes; the others mask nothing."""
    mask = np.zeros((height, width), dtype=bool)
    if not solids:
        return mask
    u, v = (0, 1) if plane is None else plane.axes
    xc = lo[0] + (np.arange(width) + 0.5) * (hi[0] - lo[0]) / width
    yc = hi[1] - (np.arange(height) + 0.5) * (hi[1] - lo[1]) / height
    for blo, bhi in solids:
        if plane is not None and not blo[plane.axis] <= plane.at <= bhi[plane.axis]:
            continue
        inx = (xc >= blo[u]) & (xc <= bhi[u])
        iny = (yc >= blo[v]) & (yc <= bhi[v])
        mask |= iny[:, None] & inx[None, :]
    return mask


class Rasteriser:
    """Renders particle quantities onto a ``width`` x ``height`` image of the world rectangle
    ``lo``..``hi`` with smoothing length ``h``.

    Buffers are sized once for ``max_particles`` (fewer particles are padded as spare) and for
    the cell grid; render calls reuse them. ``periodic[a]`` wraps image axis a with period
    ``hi[a] - lo[a]`` (the view must then be the periodic domain on that axis). Pixels whose
    total weight sum V W is below ``threshold`` are empty; pixels where the wall weight exceeds
    the fluid weight, or whose centre lies in one of the ``solids`` boxes, are walls.

    ``plane``: None for 2D particles (positions (N, 2)); a :class:`SlicePlane` to draw a 3D
    set (positions (N, 3)) on the plane x[plane.axis] = plane.at, ``lo``/``hi``/``periodic``
    then being those of the image's two axes (``plane.axes``) and the solids 3D boxes.
    ``kernel``: the engine's kernel name (``tisph.engine.physics.kernel.KERNELS``).
    ``reach``: cells are support/reach wide. ``binning``: the cell grid's counting sort,
    ``"serial"`` or ``"parallel"`` (None: the neighbour search's choice for the arch); both
    give the same pictures, bit for bit.

    The interpolant has no detail finer than h, so the sums are evaluated on a grid of at most
    ``pixels_per_h`` pixels per smoothing length and resized bilinearly (sums first, ratios
    after) to the requested size; ``pixels_per_h=None`` evaluates every output pixel.
    """

    def __init__(self, max_particles: int, lo: Sequence[float], hi: Sequence[float],
                 width: int, height: int, h: float,
                 periodic: Sequence[bool] = (False, False), solids: Sequence[Box] = (),
                 threshold: float = 0.3,
                 pixels_per_h: float | None = 3.0, reach: int = 2, *,
                 plane: SlicePlane | None = None, kernel: str = "wendland",
                 binning: str | None = None):
        if max_particles < 1:
            raise ValueError("max_particles must be positive")
        if width < 1 or height < 1:
            raise ValueError(f"image size must be positive, got {width}x{height}")
        if not h > 0:
            raise ValueError("smoothing length h must be positive")
        if reach < 1:
            raise ValueError("reach must be >= 1")
        if kernel not in KERNELS:
            raise ValueError(f"unknown kernel {kernel!r}: choose one of {', '.join(KERNELS)}")
        lo = [float(v) for v in lo]
        hi = [float(v) for v in hi]
        if len(lo) != 2 or len(hi) != 2 or not (hi[0] > lo[0] and hi[1] > lo[1]):
            raise ValueError(f"the view needs 2D lo < hi, got {lo}, {hi}")
        periodic = tuple(periodic)[:2]
        if len(periodic) != 2:
            raise ValueError(f"periodic needs a flag per image axis, got {periodic}")
        self.max_particles = int(max_particles)
        self.lo, self.hi = tuple(lo), tuple(hi)
        self.width, self.height = int(width), int(height)
        self.h = float(h)
        self.threshold = float(threshold)
        self.plane = plane
        self.dim = 2 if plane is None else 3
        self.solids = [(list(a), list(b)) for a, b in (solids or [])]
        iw, ih = self.width, self.height
        if pixels_per_h is not None:
            iw = min(iw, max(8, int(math.ceil((hi[0] - lo[0]) / self.h * pixels_per_h))))
            ih = min(ih, max(8, int(math.ceil((hi[1] - lo[1]) / self.h * pixels_per_h))))
        self.eval_size = (iw, ih)
        self.kernel = make_kernel(kernel, self.dim, self.h)
        self.reach = int(reach)
        self.sampler = SliceSampler(self.max_particles, self.kernel, self.lo, self.hi, iw, ih,
                                    periodic=periodic, plane=plane, reach=self.reach,
                                    binning=binning)
        self.periodic = [self.sampler.periodic[a] for a in self.sampler.image_axes]
        self._solid = solid_mask(self.solids, self.lo, self.hi, self.width, self.height,
                                 plane)
        self._solid_eval = solid_mask(self.solids, self.lo, self.hi, iw, ih, plane)

    def _upload(self, x, values, volumes, kind) -> None:
        """Check the particle arrays and hand them to the sampler (non-finite values and
        volumes count as 0, as a particle that adds nothing)."""
        x = np.asarray(x)
        n = len(x)
        if n > self.max_particles:
            raise ValueError(f"{n} particles exceed the rasteriser's max_particles "
                             f"{self.max_particles}")
        if x.ndim != 2 or x.shape[1] < self.dim:
            raise ValueError(f"positions must be (N, {self.dim}), got {x.shape}")
        q = np.asarray(values, dtype=np.float32)
        if q.ndim == 1:
            q = q[:, None]
        if len(q) != n or q.shape[1] > 2:
            raise ValueError(f"values must be (N,) or (N, 1|2), got {q.shape}")
        vol = np.asarray(volumes, dtype=np.float32).reshape(-1)
        kd = np.asarray(kind).reshape(-1)
        if len(vol) != n or len(kd) != n:
            raise ValueError("x, values, volumes and kind need the same particle count")
        q2 = np.zeros((n, 2), np.float32)
        q2[:, :q.shape[1]] = np.nan_to_num(q, nan=0.0, posinf=0.0, neginf=0.0)
        vol = np.nan_to_num(vol, nan=0.0, posinf=0.0, neginf=0.0)
        self.sampler.upload(x, q2, vol, kd)

    def evaluate(self, x: np.ndarray, values: np.ndarray, volumes: np.ndarray,
                 kind: np.ndarray) -> np.ndarray:
        """The raw sums on the evaluation grid (``eval_size``), shape (rows, cols, 4):
        sum_f V W, sum_f V W q0, sum_f V W q1, sum_w V W."""
        self._upload(x, values, volumes, kind)
        return self.sampler.sums()

    def _masks(self, wf, wa, solid):
        empty = (wf + wa) < self.threshold
        wall = (~empty & (wa > wf)) | solid
        fluid = ~empty & ~wall
        return fluid, wall, empty & ~wall

    def render(self, x: np.ndarray, values: np.ndarray, volumes: np.ndarray,
               kind: np.ndarray, derive: Callable | None = None) -> Raster:
        """Interpolate ``values`` ((N,) or (N, 2)) carried by particles at ``x`` (N, dim) with
        volumes m/rho and kinds ``kind``; returns a :class:`Raster` of the requested size.

        ``derive(value, (dx, dy)) -> field``, when given, turns the normalised channels on the
        evaluation grid (NaN outside the fluid; row 0 at the top) into one derived channel
        (e.g. vorticity by finite differences) before the resize to the output size.
        """
        s = self.evaluate(x, values, volumes, kind)
        iw, ih = self.eval_size
        if derive is not None:
            wf = s[..., 0]
            fluid, _, _ = self._masks(wf, s[..., 3], self._solid_eval)
            with np.errstate(divide="ignore", invalid="ignore"):
                val = s[..., 1:3] / wf[..., None]
            val = np.where(fluid[..., None], val, np.float32(np.nan))
            px = ((self.hi[0] - self.lo[0]) / iw, (self.hi[1] - self.lo[1]) / ih)
            d = np.asarray(derive(val, px), dtype=np.float32)
            d = np.where(np.isfinite(d), d, np.float32(0.0))
            s = np.stack([wf, d * wf, np.zeros_like(wf), s[..., 3]], axis=-1)
        if (iw, ih) != (self.width, self.height):
            s = cv2.resize(s, (self.width, self.height), interpolation=cv2.INTER_LINEAR)
        fluid, wall, empty = self._masks(s[..., 0], s[..., 3], self._solid)
        return Raster(sums=s, fluid=fluid, wall=wall, empty=empty, lo=self.lo, hi=self.hi,
                      channels=1 if derive is not None else 2)
