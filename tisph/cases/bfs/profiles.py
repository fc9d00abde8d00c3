"""Mean streamwise velocity profiles behind the step, as in Ting et al. (2006), Figs 2 and 4
(u/U against y at selected stations downstream of the step, compared there with the
measurements of Kim, Kline & Johnston 1980).

Profiles are kept as a dict ``{station_x_over_h: {"y_over_h": (m,), "u_over_U": (m,)}}``.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from tisph.cases.bfs.reattachment import _check_field
from tisph.services.io.atomic import atomic_path

__all__ = [
    "DEFAULT_STATIONS",
    "velocity_profiles",
    "write_profiles_csv",
    "read_profiles_csv",
    "plot_profiles",
]

#: stations x/h behind the step, close to the streamwise positions of Kim et al. (1980)
DEFAULT_STATIONS = (1.33, 2.66, 5.33, 6.22, 8.0, 10.67)

CSV_COLUMNS = ("station_x_over_h", "y_over_h", "u_over_U")


def velocity_profiles(
    xs, ys, u_mean, fluid, h: float, stations=DEFAULT_STATIONS, U: float = 1.0
) -> dict:
    """u/U against y/h at each station x/h, interpolated linearly between the two grid columns
    that bracket x = station * h.

    A node row contributes only where both bracketing columns are fluid (or the station falls
    on a column and that node is fluid), so the profile never mixes in masked values; it runs
    over the grid rows y >= 0 in increasing y. Stations outside the grid's x range raise
    ValueError.

    Returns
    -------
    ``{station: {"y_over_h": ndarray, "u_over_U": ndarray}}`` in the order of ``stations``.
    """
    xs, ys, u, fluid = _check_field(xs, ys, u_mean, fluid)
    if not h > 0 or not U > 0:
        raise ValueError("h and U must be positive")
    out: dict = {}
    for s in stations:
        s = float(s)
        x = s * h
        if x < xs[0] or x > xs[-1]:
            raise ValueError(f"station x/h = {s:g} lies outside the grid [{xs[0] / h:g}, "
                             f"{xs[-1] / h:g}]")
        i = int(np.clip(np.searchsorted(xs, x, side="right") - 1, 0, xs.size - 2))
        w = (x - xs[i]) / (xs[i + 1] - xs[i])
        if w == 0.0:
            col, ok = u[:, i], fluid[:, i]
        elif w == 1.0:
            col, ok = u[:, i + 1], fluid[:, i + 1]
        else:
            col = (1.0 - w) * u[:, i] + w * u[:, i + 1]
            ok = fluid[:, i] & fluid[:, i + 1]
        ok = ok & (ys >= 0)
        out[s] = {"y_over_h": ys[ok] / h, "u_over_U": col[ok] / U}
    return out


def write_profiles_csv(path, profiles: dict) -> Path:
    """Write profiles as CSV with columns ``station_x_over_h, y_over_h, u_over_U`` (one row per
    point, stations in dict order), atomically. Returns the path."""
    with atomic_path(path) as tmp:
        with open(tmp, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(CSV_COLUMNS)
            for s, p in profiles.items():
                for y, uu in zip(np.asarray(p["y_over_h"]), np.asarray(p["u_over_U"])):
                    w.writerow((repr(float(s)), repr(float(y)), repr(float(uu))))
    return Path(path)


def read_profiles_csv(path) -> dict:
    """Read a file written by :func:`write_profiles_csv` back into the profiles dict."""
    rows: dict[float, tuple[list, list]] = {}
    with open(path, newline="") as f:
        r = csv.DictReader(f)
        missing = set(CSV_COLUMNS) - set(r.fieldnames or ())
        if missing:
            raise ValueError(f"{path}: missing columns {sorted(missing)}")
        for row in r:
            ys_, us_ = rows.setdefault(float(row["station_x_over_h"]), ([], []))
            ys_.append(float(row["y_over_h"]))
            us_.append(float(row["u_over_U"]))
    return {s: {"y_over_h": np.array(a), "u_over_U": np.array(b)} for s, (a, b) in rows.items()}


def plot_profiles(
    path, profiles: dict, reference: dict | None = None, *, title: str = "", spacing: float = 1.5
) -> Path:
    """u/U profiles at the stations side by side, in the style of Ting et al. (2006), Figs 2
    and 4: station k is drawn as ``k * spacing + u/U`` against y/h, with a dashed line at its
    u = 0 and its x/h written above it.

    ``reference`` (same dict layout, e.g. digitised measurements of Kim et al. 1980) is drawn as
    open circles at the station of ``profiles`` nearest to each reference station (within
    0.05 h). No reference profile data are shipped with the package
    (:mod:`tisph.cases.bfs.references`), so it is usually None. The PNG is written atomically.
    Returns the path.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    stations = list(profiles)
    if not stations:
        raise ValueError("no profiles to plot")
    fig = Figure(figsize=(max(6.0, 1.6 * len(stations) + 1.5), 4.2), dpi=110)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    y_hi, x_hi = 0.0, (len(stations) - 1) * spacing + 1.2
    for k, s in enumerate(stations):
        base = k * spacing
        p = profiles[s]
        y = np.asarray(p["y_over_h"], dtype=float)
        uu = np.asarray(p["u_over_U"], dtype=float)
        if y.size:
            y_hi = max(y_hi, float(np.nanmax(y)))
            x_hi = max(x_hi, base + float(np.nanmax(uu)) + 0.2)
        ax.axvline(base, color="0.7", ls="--", lw=0.8)
        ax.plot(base + uu, y, "-", color="tab:blue", lw=1.3, label="SPH" if k == 0 else None)
        ax.text(base, 1.0, f"x/h={float(s):g}", transform=ax.get_xaxis_transform(),
                ha="left", va="bottom", fontsize=8)
    if reference:
        first = True
        for rs, rp in reference.items():
            near = [k for k, s in enumerate(stations) if abs(float(s) - float(rs)) <= 0.05]
            if not near:
                continue
            base = near[0] * spacing
            ax.plot(base + np.asarray(rp["u_over_U"], dtype=float),
                    np.asarray(rp["y_over_h"], dtype=float), "o", mfc="none", color="k", ms=4,
                    label="reference" if first else None)
            first = False
    ax.set_xlim(-0.6, x_hi)
    ax.set_ylim(0.0, y_hi if y_hi > 0 else 3.0)
    ax.set_xlabel(f"station offset ({spacing:g} per station) + u/U")
    ax.set_ylabel("y/h")
    ax.legend(loc="upper left", fontsize=8, framealpha=0.8)
    if title:
        ax.set_title(title, pad=18)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", bbox_inches="tight")
    return Path(path)
