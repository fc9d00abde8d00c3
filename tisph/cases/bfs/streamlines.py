"""Stream function of the mean field and streamline figures like Ting et al. (2006), Figs 3 and 5.

In 2D incompressible flow ``u = d psi / dy``, ``v = -d psi / dx``; along a wall psi is constant.
Here psi is obtained column by column as ``psi(x, y) = int_{y_w(x)}^{y} u dy'`` from the lower
wall y_w (psi = 0 there), which is the stream function of the mean field as long as the lower
boundary of every column is a wall (v = 0 there) or itself a streamline.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tisph.cases.bfs.reattachment import _check_field
from tisph.services.io.atomic import atomic_path

__all__ = ["stream_function", "plot_streamlines"]


def stream_function(xs, ys, u_mean, v_mean, fluid, *, h: float | None = None) -> np.ndarray:
    """psi(x, y) = int_{y_w(x)}^{y} u dy' on the grid (trapezoidal rule), psi = 0 on the lower
    wall.

    Lower wall y_w(x): with ``h`` given (the backward-facing step), y_w = 0 for x >= 0 and the
    inlet channel's lower wall y_w = h for x < 0. Without ``h`` the lowest fluid node of each
    column is taken as lying on the boundary streamline (psi = 0 there) -- exact for a closed
    domain whose boundary nodes are fluid.

    Masked cells: the integration of a column starts at its first fluid node at or above y_w;
    the strip between y_w and that node is integrated with the node's u held constant (exact for
    uniform flow, first order otherwise). Non-fluid nodes further up the column are bridged by
    linear interpolation of u between the fluid nodes on either side, and psi is NaN there and
    above the last fluid node. ``v_mean`` is not needed by this integration (psi = 0 on a wall
    where v = 0); it is accepted to check shapes and so that a caller can compare
    ``-d psi/dx`` with it.

    Returns
    -------
    (ny, nx) array of psi, NaN outside the fluid.
    """
    xs, ys, u, fluid = _check_field(xs, ys, u_mean, fluid)
    v = np.asarray(v_mean, dtype=float)
    if v.shape != u.shape:
        raise ValueError(f"v_mean has shape {v.shape}, expected {u.shape}")
    psi = np.full(u.shape, np.nan)
    eps = 1e-9 * (ys[-1] - ys[0])
    for i, x in enumerate(xs):
        col = fluid[:, i]
        if h is not None:
            y_w = float(h) if x < 0 else 0.0
            idx = np.flatnonzero(col & (ys >= y_w - eps))
        else:
            idx = np.flatnonzero(col)
            y_w = float(ys[idx[0]]) if idx.size else 0.0
        if idx.size == 0:
            continue
        j0, j1 = idx[0], idx[-1]
        # u over the span j0..j1 with interior holes filled linearly in y
        span = np.arange(j0, j1 + 1)
        uc = np.interp(ys[span], ys[idx], u[idx, i])
        p = np.empty(span.size)
        p[0] = uc[0] * max(ys[j0] - y_w, 0.0)
        if span.size > 1:
            p[1:] = p[0] + np.cumsum(0.5 * (uc[1:] + uc[:-1]) * np.diff(ys[span]))
        psi[span, i] = p
    psi[~fluid] = np.nan
    return psi


def _levels(psi: np.ndarray, q: float, n_main: int = 12, n_bubble: int = 6) -> np.ndarray:
    """Contour levels: evenly between 0 and the flow rate q, plus finer levels for the
    recirculation bubbles below 0 (lower wall) and above q (upper wall)."""
    lv = list(np.linspace(0.0, q, n_main + 1))
    lo, hi = float(np.nanmin(psi)), float(np.nanmax(psi))
    span = abs(q) if q != 0 else max(abs(lo), abs(hi), 1.0)
    if lo < -1e-6 * span:
        lv += list(np.linspace(lo, 0.0, n_bubble + 1)[1:-1])
        lv.append(lo + 0.02 * (0.0 - lo))
    if hi > q + 1e-6 * span:
        lv += list(np.linspace(q, hi, n_bubble + 1)[1:-1])
        lv.append(hi - 0.02 * (hi - q))
    return np.unique(np.asarray(lv))


def plot_streamlines(
    path,
    xs,
    ys,
    u_mean,
    v_mean,
    fluid,
    h: float,
    reattachment_x_over_h: float | None = None,
    separation: dict | None = None,
    title: str = "",
    *,
    upper_wall_y: float | None = None,
) -> Path:
    """Streamlines of the mean flow behind the step in the style of Ting et al. (2006),
    Figs 3 and 5: contours of psi (:func:`stream_function`) in step-height units, including the
    zero contour (drawn heavier: the dividing streamline that bounds the recirculation at the
    lower wall) and levels below 0 and above the flow rate, so that closed recirculation
    bubbles on both walls show; the step is drawn in grey.

    ``reattachment_x_over_h`` (e.g. from :func:`~tisph.cases.bfs.reattachment.
    mean_reattachment_length`) is marked on the lower wall and labelled "x_R/h = ...";
    ``separation`` (the dict of :func:`~tisph.cases.bfs.reattachment.separation_points`) adds
    markers for every separation (down triangles) and reattachment (up triangles) on both walls.
    ``upper_wall_y`` defaults to 3h (expansion ratio 1.5). The PNG is written atomically.
    Returns the path.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    xs_a, ys_a, _, fluid_a = _check_field(xs, ys, u_mean, fluid)
    psi = stream_function(xs_a, ys_a, u_mean, v_mean, fluid_a, h=h)
    top = 3.0 * h if upper_wall_y is None else float(upper_wall_y)
    X, Y = xs_a / h, ys_a / h
    x0, x1 = float(X[0]), float(X[-1])
    # flow rate: median psi on the top fluid node of each column
    tops = [psi[np.flatnonzero(np.isfinite(psi[:, i]))[-1], i]
            for i in range(xs_a.size) if np.isfinite(psi[:, i]).any()]
    if not tops:
        raise ValueError("no fluid nodes to draw")
    q = float(np.median(tops))
    levels = _levels(psi, q)

    width = 12.0
    height = min(max(2.2, width * (top / h) / max(x1 - x0, 1e-9) + 1.4), 8.0)
    fig = Figure(figsize=(width, height), dpi=110)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    zm = np.ma.masked_invalid(psi)
    others = levels[np.abs(levels) > 1e-12 * max(abs(q), 1.0)]
    if others.size:
        ax.contour(X, Y, zm, levels=others, colors="k", linewidths=0.6)
    if np.nanmin(psi) < 0 < np.nanmax(psi):
        ax.contour(X, Y, zm, levels=[0.0], colors="tab:blue", linewidths=1.4)
    # walls and step
    if x0 < 0:
        ax.add_patch(Rectangle((x0, 0.0), -x0, 1.0, facecolor="0.6", edgecolor="0.3"))
    ax.plot([max(x0, 0.0), x1], [0, 0], color="k", lw=1.5)
    ax.plot([x0, x1], [top / h, top / h], color="k", lw=1.5)
    if separation:
        for wall, y in (("lower", 0.0), ("upper", top / h)):
            for c in separation.get(wall, []):
                mk = "v" if c["type"] == "separation" else "^"
                ax.plot(c["x_over_h"], y, mk, color="tab:orange", ms=6, clip_on=False)
    if reattachment_x_over_h is not None and np.isfinite(reattachment_x_over_h):
        xr = float(reattachment_x_over_h)
        ax.plot(xr, 0.0, "o", color="tab:red", ms=7, clip_on=False, zorder=5)
        ax.annotate(
            f"x_R/h = {xr:.2f}",
            (xr, 0.0),
            xytext=(xr + 0.4, 0.6),
            color="tab:red",
            ha="left",
            arrowprops={"arrowstyle": "->", "color": "tab:red"},
        )
    ax.set_xlim(x0, x1)
    ax.set_ylim(-0.05, top / h + 0.05)
    ax.set_aspect("equal")
    ax.set_xlabel("x/h")
    ax.set_ylabel("y/h")
    if title:
        ax.set_title(title)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", bbox_inches="tight")
    return Path(path)
