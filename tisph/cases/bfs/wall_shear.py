"""The wall shear stress along a wall, binned in x and averaged in time batches.

Where the mean wall shear stress τ_w changes sign the near-wall flow separates or
reattaches: that is the definition the steady reference solutions use (Erturk 2008 and
Biswas et al. 2004 place reattachment where the wall vorticity, −τ_w/μ, vanishes). The zero
of the mean u on the first grid row above the wall, the estimate of
:func:`~tisph.cases.bfs.reattachment.mean_reattachment_length`, differs from it at first
order in the spacing: near reattachment u ≈ α (x − x_R) y + β y², with α = ∂²u/∂x∂y and
β = (∂p/∂x)/(2μ) > 0 in the adverse pressure gradient there, so u(y1) = 0 at
x − x_R = −β y1/α, upstream of x_R by an amount proportional to y1 = dx/2 (and more, since
the Shepard interpolation of the fluid alone next to the wall reads u above y1).

τ_w here is what the scheme itself applies: the force of the fluid on the wall particles of
each bin through the model's own wall-shear terms (the viscous term and, where a scene has
one, the wall function), by :class:`~tisph.services.analysis.body_force.BodyForces`, divided by the
bin's length (per unit depth in 2D). Positive τ_w: the near-wall flow drags the wall
towards +x.
"""

from __future__ import annotations

import numpy as np

from tisph.services.analysis.body_force import BodyForces

#: the force terms through which a fluid shears a wall (``term_label`` names)
SHEAR_TERMS = ("viscosity", "wall_function")


class WallShearAccumulator:
    """Batched time sums of τ_w(x) on one wall, sampled as a callback (``func(sim)``).

    ``wall``: a boolean per particle (the order of the ModelSpec's particle arrays) choosing
    the wall particles of that wall; ``centres``: the x of its particle columns (bins of
    one lattice spacing each, edges half-way between columns, the end ones ``spacing``/2
    outside); ``name`` prefixes the keys of its record (:meth:`arrays`). Batches are the
    sim-time spans of :class:`~tisph.services.analysis.averaging.MeanFieldAccumulator` (index
    ``t // batch_span``)."""

    def __init__(self, model, wall: np.ndarray, centres: np.ndarray, spacing: float,
                 batch_span: float, axis: int = 0, name: str = "wall_shear"):
        centres = np.asarray(centres, dtype=float)
        if centres.ndim != 1 or centres.size < 2 or not np.all(np.diff(centres) > 0):
            raise ValueError("centres must be at least 2 increasing column positions")
        if batch_span <= 0 or spacing <= 0:
            raise ValueError("spacing and batch_span must be positive")
        self.centres = centres
        self.axis = int(axis)
        edges = np.concatenate([[centres[0] - 0.5 * spacing],
                                0.5 * (centres[1:] + centres[:-1]),
                                [centres[-1] + 0.5 * spacing]])
        self.widths = np.diff(edges)
        x = np.asarray(model.spec.particles["x"])[:, self.axis]
        wall = np.asarray(wall, dtype=bool)
        inside = wall & (x >= edges[0]) & (x < edges[-1])
        body = np.full(len(x), -1, dtype=np.int64)
        body[inside] = np.searchsorted(edges, x[inside], side="right") - 1
        if not inside.any():
            raise ValueError("no wall particle lies within the bins")
        self.forces = BodyForces(model, body)
        self.labels = [lb for lb in dict.fromkeys(self.forces.labels) if lb in SHEAR_TERMS]
        if not self.labels:
            raise ValueError(f"the model has no wall-shear term ({', '.join(SHEAR_TERMS)})")
        self.batch_span = float(batch_span)
        self.batches: list[dict] = []
        self.name = self.__name__ = name

    def sample(self) -> np.ndarray:
        """τ_w of each bin now (the state must be that of a completed step)."""
        f = self.forces.compute()
        fx = np.zeros(len(self.centres))
        for lb in self.labels:
            per = f[lb][:, self.axis]
            fx[:len(per)] += per
        return fx / self.widths

    def __call__(self, sim) -> None:
        tau = self.sample()
        k = int(sim.time // self.batch_span)
        if not self.batches or self.batches[-1]["index"] != k:
            self.batches.append({"index": k, "t0": sim.time, "t1": sim.time, "samples": 0,
                                 "sum": np.zeros(len(self.centres))})
        b = self.batches[-1]
        b["sum"] += tau
        b["samples"] += 1
        b["t1"] = sim.time

    def batch_means(self, t_start: float = 0.0) -> list[dict]:
        """``{"t0", "t1", "tau", "samples"}`` of each batch from ``t_start``."""
        return _batch_means(self.batches, t_start)

    def arrays(self) -> dict:
        """The record as arrays, keys prefixed by ``name`` (for ``mean_field.h5``)."""
        return {f"{self.name}_{k}": v for k, v in self.state_dict().items()}

    def state_dict(self) -> dict:
        b = self.batches
        return {"x": self.centres,
                "t0": np.array([q["t0"] for q in b], float),
                "t1": np.array([q["t1"] for q in b], float),
                "index": np.array([q["index"] for q in b], np.int64),
                "samples": np.array([q["samples"] for q in b], np.int64),
                "sum": (np.array([q["sum"] for q in b], float) if b
                        else np.zeros((0, len(self.centres))))}

    def load_state_dict(self, d: dict) -> None:
        self.batches = _load_batches(d)


def _load_batches(d: dict) -> list[dict]:
    """The batch sums from the arrays of :meth:`WallShearAccumulator.state_dict`."""
    return [{"index": int(i), "t0": float(a), "t1": float(b), "samples": int(n),
             "sum": np.asarray(s, float)}
            for i, a, b, n, s in zip(d["index"], d["t0"], d["t1"], d["samples"], d["sum"])]


def _batch_means(batches: list[dict], t_start: float) -> list[dict]:
    return [{"t0": b["t0"], "t1": b["t1"], "tau": b["sum"] / b["samples"],
             "samples": b["samples"]}
            for b in batches if b["t0"] >= t_start - 1e-9 and b["samples"]]


def _mean_tau(batches: list[dict], t_start: float) -> np.ndarray | None:
    """The sample-weighted mean τ_w of the batch means from ``t_start`` (None: none)."""
    use = [b for b in batches if b["t0"] >= t_start - 1e-9]
    if not use:
        return None
    return sum(b["tau"] * b["samples"] for b in use) / sum(b["samples"] for b in use)


def batches_from_arrays(d: dict, name: str, t_start: float = 0.0
                        ) -> tuple[np.ndarray, list[dict]] | None:
    """(bin centres, batch means from ``t_start``) of the record ``name`` in the arrays of
    :meth:`WallShearAccumulator.arrays` (as read back from ``mean_field.h5``); None when the
    arrays hold no such record."""
    if f"{name}_x" not in d:
        return None
    batches = _load_batches({k: d[f"{name}_{k}"]
                             for k in ("t0", "t1", "index", "samples", "sum")})
    return np.asarray(d[f"{name}_x"], float), _batch_means(batches, t_start)


#: half-widths, in step heights, of the least-squares lines through τ_w(x) whose zeros the
#: fitted steadiness is judged by (:func:`fitted_zero`)
FIT_HALF_WIDTHS = (0.1, 0.2, 0.4)


def fitted_zero(x, tau, x0: float, half_width: float, passes: int = 2) -> float:
    """The zero of the least-squares line through ``tau`` over the columns within
    ±``half_width`` of ``x0``, re-centred on that zero ``passes`` times (NaN when fewer than
    3 columns fall in the window or the line does not rise).

    Why: each column's batch-mean τ_w carries the noise of the particles next to it,
    uncorrelated from column to column at the lattice scale. The zero of the line through
    the two columns that bracket the crossing moves by that noise over the local slope
    α = dτ_w/dx; the line through n columns moves by 1/√n of it (the intercept of a
    least-squares line at the window's centroid has variance σ²/n), while a shift of the
    whole profile, the motion of a bubble that is not steady, moves it in full. The price is
    a bias from the curvature: for τ_w = α ξ + γ ξ² about the zero, the line's zero lies at
    −γ ⟨ξ²⟩/α, with ⟨ξ²⟩ ≈ half_width²/3, the same in every batch."""
    x = np.asarray(x, float)
    tau = np.asarray(tau, float)
    centre = float(x0)
    for _ in range(max(1, passes)):
        sel = np.abs(x - centre) <= half_width
        if sel.sum() < 3:
            return float("nan")
        xi = x[sel] - centre
        slope, intercept = np.polyfit(xi, tau[sel], 1)
        if not slope > 0:
            return float("nan")
        centre = centre - intercept / slope
    return centre


def wall_shear_reattachment(centres, batches: list[dict], h: float, t_start: float,
                            t_steady: float | None = None,
                            fit_half_widths: tuple = FIT_HALF_WIDTHS) -> dict:
    """The lower wall's primary reattachment x_R/h where the mean τ_w turns positive (the
    detection of :func:`~tisph.cases.bfs.reattachment.instantaneous_reattachment`: the end of
    the longest reversed run that starts near the step), from the batch means ``batches``
    that start at or after ``t_start`` (weighted by their samples); its 95 % half-width from
    the batch x_R with their serial correlation (``correlated_mean_interval``);
    every zero crossing of that mean τ_w (``crossings``, x/h); and, over the
    batches from ``t_steady`` (the last quarter of the run), the 95 % half-width of the
    batch x_R over their mean (``steadiness``; the target of a steady flow: at most 1 %);
    the stationarity test of the averaging window's batch x_R (``stationarity``,
    ``services/analysis/stats.py``).

    ``fitted``: for each half-width w (step heights) in ``fit_half_widths``, the zero of the
    line through the mean τ_w over ±w (``x_over_h``: its offset from ``reattachment`` is the
    curvature bias of :func:`fitted_zero`) and the steadiness of the batch zeros found the
    same way, which no longer counts the column-scale noise of the wall particles as motion
    of the bubble."""
    from tisph.cases.bfs.reattachment import (
        batch_means_interval,
        instantaneous_reattachment,
        wall_zero_crossings,
    )

    x = np.asarray(centres, float)
    from tisph.services.analysis.stats import correlated_mean_interval, stationarity

    out = {"reattachment": None, "interval": None, "crossings": [], "steadiness": None,
           "batches": [], "fitted": [], "stationarity": stationarity([])}
    mean = _mean_tau(batches, t_start)
    if mean is None:
        return out
    use = [b for b in batches if b["t0"] >= t_start - 1e-9]
    out["reattachment"] = float(instantaneous_reattachment(x, mean, h))
    out["crossings"] = [{"x_over_h": c["x"] / h, "type": c["type"]}
                        for c in wall_zero_crossings(x, mean)]

    def locate(tau, w):
        xr = instantaneous_reattachment(x, tau, h)
        if w is None or not (np.isfinite(xr) and xr > 0):
            return xr
        return fitted_zero(x, tau, xr * h, w * h) / h

    def interval(sel, w=None, correlated=False):
        vals = np.array([locate(b["tau"], w) for b in sel])
        vals = vals[np.isfinite(vals)]
        if len(vals) < 3:
            return None, vals
        if correlated:
            return correlated_mean_interval(vals), vals
        return batch_means_interval(vals, n_batches=len(vals)), vals

    # the mean's interval counts correlated batches as the independent ones they amount to
    # (services/analysis/stats.correlated_mean_interval); the steadiness measure below keeps
    # the plain batch-means half-width of the last quarter's batches
    ci, vals = interval(use, correlated=True)
    if ci is not None:
        out["interval"] = float(ci["half_width"])
    out["stationarity"] = stationarity(vals.tolist())  # of the averaging window
    if t_steady is None:
        return out
    last = [b for b in use if b["t0"] >= t_steady - 1e-9]
    ci, vals = interval(last)
    if ci is not None:
        out["steadiness"] = float(ci["half_width"] / ci["mean"])
        out["batches"] = vals.tolist()
    for w in fit_half_widths:
        ci, vals = interval(last, w)
        xf = locate(mean, w)
        out["fitted"].append({"half_width_over_h": float(w),
                              "x_over_h": float(xf) if np.isfinite(xf) else None,
                              "steadiness": (None if ci is None
                                             else float(ci["half_width"] / ci["mean"])),
                              "batches": vals.tolist()})
    return out


def upper_wall_crossings(centres, batches: list[dict], h: float, t_start: float) -> list:
    """Zero crossings (x/h, "separation" where τ_w turns negative) of the mean τ_w of the
    upper wall over the batches from ``t_start``: the upper-wall eddy's ends."""
    from tisph.cases.bfs.reattachment import wall_zero_crossings

    mean = _mean_tau(batches, t_start)
    if mean is None:
        return []
    return [{"x_over_h": c["x"] / h, "type": c["type"]}
            for c in wall_zero_crossings(np.asarray(centres, float), mean)]
