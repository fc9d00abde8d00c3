"""Time-averaged Eulerian field on a grid, accumulated during the run.

At each sample the particle velocities are interpolated to the grid nodes (and to probe
points) by SPH interpolation with Shepard normalisation,

    u(x) = Σ_b V_b u_b W(x − x_b, h) / Σ_b V_b W(x − x_b, h),   V_b = m_b/ρ_b,

using the engine's cell grid of the last list build: the (2k+1)^d cells around a node, with
k = ``NeighbourSearch.cell_reach`` (1, or 2 once particles have moved more than a skin since
binning), hold every particle within the kernel support. A node with Σ V W below
``min_weight`` is not fluid at that sample.

Sums of u, v, uu, vv, uv and the sample count are kept per *batch* (a fixed span of sim
time), so the averaging start can be chosen after the run by a steadiness check, and batch
means give a confidence interval.
"""

import numpy as np
import taichi as ti

from tisph.base.errors import TooShortError
from tisph.engine.fields.state import FLUID, INLET, OUTLET


@ti.data_oriented
class GridInterpolator:
    def __init__(self, model, points: np.ndarray, min_weight: float = 0.5):
        self.model = model
        self.state = model.state
        self.nbrs = model.nbrs
        self.kernel = model.kernel
        self.dim = model.dim
        self.npts = len(points)
        self.points = ti.Vector.field(self.dim, model.state.dtype, shape=self.npts)
        self.points.from_numpy(points.astype(np.float32 if model.state.dtype == ti.f32
                                             else np.float64))
        self.values = ti.Vector.field(self.dim, model.state.dtype, shape=self.npts)
        self.weight = ti.field(model.state.dtype, shape=self.npts)
        self.min_weight = float(min_weight)

    @ti.kernel
    def _interpolate(self, reach: ti.i32):
        s = self.state
        nb = self.nbrs
        # cells a side per axis; a periodic axis of fewer cells is covered once, not twice
        span = ti.Vector.zero(ti.i32, self.dim)
        total = 1
        for a in ti.static(range(self.dim)):
            span[a] = 2 * reach + 1
            if ti.static(nb.periodic[a]):
                span[a] = ti.min(span[a], nb.ncell[a])
            total *= span[a]
        for p in range(self.npts):
            xp = self.points[p]
            cp = nb.cell_of(xp)
            sw = 0.0
            su = ti.Vector.zero(float, s.dim)
            for q in range(total):
                cj = cp
                o = q
                for a in ti.static(range(self.dim)):
                    cj[a] += o % span[a] - reach
                    o //= span[a]
                lin = nb.cell_index(cj)
                if lin >= 0:
                    s0 = nb.cell_start[lin]
                    for slot in range(s0, s0 + nb.cell_count[lin]):
                        j = nb.order[slot]
                        k = s.kind[j]
                        if k == FLUID or k == INLET or k == OUTLET:
                            r = nb.delta(xp, s.x[j]).norm()
                            w = self.kernel.w(r) * s.mass(j) / s.rho[j]
                            sw += w
                            su += w * s.v[j]
            self.weight[p] = sw
            u = ti.Vector.zero(float, s.dim)
            if sw > 0.0:
                u = su / sw
            self.values[p] = u

    def sample(self) -> tuple[np.ndarray, np.ndarray]:
        """(velocities (npts, dim), valid mask)."""
        self._interpolate(self.nbrs.cell_reach(self.kernel.support))
        w = self.weight.to_numpy()
        return self.values.to_numpy().astype(np.float64), w >= self.min_weight


class MeanFieldAccumulator:
    """Batched sums of the interpolated velocity on a 2D grid (plus probe histories)."""

    def __init__(self, model, xs: np.ndarray, ys: np.ndarray, geometry_mask: np.ndarray,
                 probes: np.ndarray | None = None, batch_span: float = 5.0):
        self.xs = np.asarray(xs, dtype=float)
        self.ys = np.asarray(ys, dtype=float)
        self.geometry_mask = np.asarray(geometry_mask, dtype=bool)
        gx, gy = np.meshgrid(self.xs, self.ys)  # (ny, nx)
        pts = np.stack([gx.ravel(), gy.ravel()], axis=1)
        self.probes = np.zeros((0, 2)) if probes is None else np.asarray(probes, float)
        self.nprobe = len(self.probes)
        allpts = np.concatenate([pts, self.probes]) if self.nprobe else pts
        self.interp = GridInterpolator(model, allpts)
        self.shape = gx.shape
        self.batch_span = float(batch_span)
        self.batches: list[dict] = []
        self.probe_t: list[float] = []
        self.probe_u: list[np.ndarray] = []
        self.row_t: list[float] = []
        self.rows: list[np.ndarray] = []
        self.wall_row = 0
        self.__name__ = "mean_field"

    def _new_batch(self, t: float) -> dict:
        z = np.zeros(self.shape)
        return {"t0": t, "t1": t, "n": np.zeros(self.shape), "u": z.copy(), "v": z.copy(),
                "uu": z.copy(), "vv": z.copy(), "uv": z.copy(), "samples": 0}

    def __call__(self, sim) -> None:
        vel, ok = self.interp.sample()
        ng = self.shape[0] * self.shape[1]
        u = vel[:ng, 0].reshape(self.shape)
        v = vel[:ng, 1].reshape(self.shape)
        ok_g = ok[:ng].reshape(self.shape) & self.geometry_mask
        t = sim.time
        k = int(t // self.batch_span)
        if not self.batches or self.batches[-1]["index"] != k:
            b = self._new_batch(t)
            b["index"] = k
            self.batches.append(b)
        b = self.batches[-1]
        w = ok_g.astype(float)
        b["n"] += w
        b["u"] += w * u
        b["v"] += w * v
        b["uu"] += w * u * u
        b["vv"] += w * v * v
        b["uv"] += w * u * v
        b["samples"] += 1
        b["t1"] = t
        if self.nprobe:
            self.probe_t.append(t)
            self.probe_u.append(vel[ng:, 0].copy())
        self.row_t.append(t)
        self.rows.append(np.where(ok_g[self.wall_row], u[self.wall_row], np.nan))

    def mean(self, t_start: float = 0.0) -> dict:
        """Mean u, v and Reynolds stresses over the batches that start at or after t_start
        (the last batch when none does). A run that ended before the first sample has no
        mean: TooShortError, which the run reports as null metrics with this reason."""
        if not self.batches:
            raise TooShortError("the run ended before the first sample of the mean field: "
                                "run past the sample interval (--set sample_interval) for "
                                "this metric")
        use = [b for b in self.batches if b["t0"] >= t_start - 1e-9]
        if not use:
            use = self.batches[-1:]
        n = sum(b["n"] for b in use)
        out = {"xs": self.xs, "ys": self.ys, "samples": int(sum(b["samples"] for b in use)),
               "t_start": use[0]["t0"], "t_end": use[-1]["t1"]}
        with np.errstate(invalid="ignore", divide="ignore"):
            for q in ("u", "v", "uu", "vv", "uv"):
                out[q] = sum(b[q] for b in use) / n
        out["uu"] = out["uu"] - out["u"] ** 2
        out["vv"] = out["vv"] - out["v"] ** 2
        out["uv"] = out["uv"] - out["u"] * out["v"]
        frac = n / max(1, out["samples"])
        out["fluid"] = self.geometry_mask & (frac > 0.5)
        out["u_mean"] = out.pop("u")
        out["v_mean"] = out.pop("v")
        return out

    def batch_means(self, t_start: float = 0.0) -> list[dict]:
        res = []
        for b in self.batches:
            if b["t0"] >= t_start - 1e-9 and b["samples"]:
                with np.errstate(invalid="ignore", divide="ignore"):
                    res.append({"t0": b["t0"], "t1": b["t1"], "u_mean": b["u"] / b["n"],
                                "fluid": self.geometry_mask & (b["n"] > 0.5 * b["samples"])})
        return res

    def state_dict(self) -> dict:
        d = {"nbatch": len(self.batches),
             "meta": [{k: b[k] for k in ("t0", "t1", "samples", "index")}
                      for b in self.batches],
             "probe_t": np.asarray(self.probe_t, float),
             "probe_u": (np.asarray(self.probe_u, float) if self.probe_u
                         else np.zeros((0, self.nprobe))),
             "row_t": np.asarray(self.row_t, float),
             "rows": (np.asarray(self.rows, float) if self.rows
                      else np.zeros((0, self.shape[1])))}
        for i, b in enumerate(self.batches):
            for q in ("n", "u", "v", "uu", "vv", "uv"):
                d[f"b{i}_{q}"] = b[q]
        return d

    def load_state_dict(self, d: dict) -> None:
        self.batches = []
        for i, meta in enumerate(d["meta"]):
            b = dict(meta)
            for q in ("n", "u", "v", "uu", "vv", "uv"):
                b[q] = np.asarray(d[f"b{i}_{q}"], float)
            self.batches.append(b)
        self.probe_t = list(np.asarray(d["probe_t"]))
        self.probe_u = [np.asarray(r) for r in np.asarray(d["probe_u"])]
        self.row_t = list(np.asarray(d["row_t"]))
        self.rows = [np.asarray(r) for r in np.asarray(d["rows"])]
