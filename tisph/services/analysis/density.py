"""Distribution of the density variation |ρ/ρ0 − 1| over the fluid particles and over time.

Weakly compressible SPH replaces incompressibility by a density variation of order Ma²
(Monaghan 1994; the paper's eq. 5 chooses c_s = 10 U for about 1 %). The maximum over every
particle and step, which the instability watch keeps, is set by the few particles of the
worst moment (a buffer's edge, a vortex core); this sampler keeps, at each sample, the
median, the 99th percentile, the maximum and where it is, and the fraction of the fluid
beyond 1 %, so a run reports where and how often the 1 % is exceeded."""

from __future__ import annotations

import numpy as np

from tisph.engine.fields.state import FLUID

#: columns of a sample: time, median, 99th percentile, maximum, fraction above 1 %, x, y of
#: the maximum
COLUMNS = ("t", "p50", "p99", "max", "above_1pct", "x_max", "y_max")


class DensityStatistics:
    """A callback (``sim -> None``) that samples the fluid's |ρ/ρ0 − 1|."""

    def __init__(self, model, rho0: float):
        self.model = model
        self.rho0 = float(rho0)
        self.rows: list[list[float]] = []
        self.__name__ = "density_statistics"

    def __call__(self, sim) -> None:
        st = self.model.state
        kind = st.kind.to_numpy()
        fl = kind == FLUID
        if not fl.any():
            return
        dev = np.abs(st.rho.to_numpy()[fl] / self.rho0 - 1.0)
        k = int(np.argmax(dev))
        x = st.x.to_numpy()[fl][k]
        self.rows.append([float(sim.time), float(np.median(dev)),
                          float(np.percentile(dev, 99)), float(dev[k]),
                          float(np.mean(dev > 0.01)), float(x[0]), float(x[1])])

    def summary(self, t_start: float, length_unit: float) -> dict:
        """Over the samples from ``t_start``: the largest 99th percentile, the mean fraction
        above 1 %, and the worst sample's time and place (in ``length_unit``)."""
        a = np.asarray(self.rows, float).reshape(-1, len(COLUMNS))
        a = a[a[:, 0] >= t_start - 1e-9]
        if not len(a):
            return {"density_variation_p99": None, "density_above_1pct": None,
                    "density_variation_worst": None,
                    "density_variation_reason": "no density sample in the averaging window"}
        w = int(np.argmax(a[:, 3]))
        return {"density_variation_p50": float(a[:, 1].max()),
                "density_variation_p99": float(a[:, 2].max()),
                "density_above_1pct": float(a[:, 4].mean()),
                "density_variation_worst": {"t": float(a[w, 0]), "max": float(a[w, 3]),
                                            "x": float(a[w, 5] / length_unit),
                                            "y": float(a[w, 6] / length_unit)}}

    def state_dict(self) -> dict:
        return {"rows": np.asarray(self.rows, float).reshape(-1, len(COLUMNS))}

    def load_state_dict(self, d: dict) -> None:
        self.rows = [list(map(float, r)) for r in np.asarray(d["rows"], float)]
