"""Separation and reattachment points of the mean (or instantaneous) flow behind the step.

Ting, Prakash, Cleary & Thompson (ANZIAM J. 47, 2006), Section 6: "The mean reattachment
location of the free shear layer emanating from the step is determined by the location of zero
x-velocity (along the lower wall behind the step) of the time averaged flow field." Their Table 1
compares that length, in step heights, with Kim, Kline & Johnston (1980), 7.0 +- 1 h.
Section 7 also describes secondary and tertiary recirculation zones behind the reattachment and
recirculation on the upper wall; :func:`separation_points` lists every zero crossing on both walls
so those show up too.

Geometry (the package's non-dimensional convention): the step corner at x = 0, the lower wall
downstream of the step at y = 0, the upper wall at y = H2 = 3h (expansion ratio 1.5, h the step
height), the inlet channel for x < 0 occupying y in [h, H2]. The mean flow is in +x.

Everything here is plain numpy on grid data: node coordinates ``xs`` (nx,), ``ys`` (ny,) and
arrays (ny, nx) of the mean field with a boolean ``fluid`` mask.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from tisph.services.analysis.stats import batch_means_interval  # noqa: F401  (re-exported)

__all__ = [
    "wall_zero_crossings",
    "mean_reattachment_length",
    "separation_points",
    "instantaneous_reattachment",
    "wall_row_index",
]

#: how far downstream of the step (in step heights) the reversed flow may first appear and still
#: count as the step's recirculation; leaves room for a corner eddy (u > 0) right at the step.
#: At 176k particles the turbulent step's corner eddies reach 3.6 h in a 2-unit batch mean
#: (forward flow near the wall from 1.3 to 3.6 h, the primary bubble's reversed flow after it).
DEFAULT_START_WITHIN_H = 5.0
#: a reversed run that follows another across forward flow shorter than this (in step heights)
#: counts as starting where that one starts: at 176k particles the 2-unit batch means of the
#: turbulent step show forward slivers 0.5-0.9 h long inside the bubble, 2-4 h behind the step
#: (its corner-eddy system), which otherwise put the primary bubble's start past
#: ``start_within_h`` and left a 2-3 h corner run as "the" reattachment.
DEFAULT_BRIDGE_H = 1.0


def _increasing(name: str, a) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    if a.ndim != 1 or a.size < 2:
        raise ValueError(f"{name} must be a 1-D array of at least 2 coordinates")
    if not np.all(np.diff(a) > 0):
        raise ValueError(f"{name} must be strictly increasing")
    return a


def wall_zero_crossings(xs, u_row, x_min: float | None = None) -> list[dict]:
    """Sign changes of the streamwise velocity along one grid row next to a wall.

    Between neighbouring nodes i, i+1 whose velocities have opposite signs the zero is placed by
    linear interpolation, ``x = x_i - u_i (x_{i+1} - x_i) / (u_{i+1} - u_i)`` (exact when u is
    linear between the nodes; error O(dx^2 u''/u') otherwise). Runs of nodes where u is exactly
    zero between opposite signs give one crossing at the middle of the run; a zero run between
    equal signs (the flow only touches zero) is not a crossing. Non-finite values (masked nodes)
    break the row: no crossing is reported across a gap.

    The type follows the flow direction (+x), for the lower and the upper wall alike:
    "separation" where u goes from + to - with increasing x (the near-wall flow stops and
    reverses), "reattachment" where it goes from - to +.

    Parameters
    ----------
    xs : (nx,) increasing node x coordinates.
    u_row : (nx,) mean streamwise velocity along the row (NaN where not fluid).
    x_min : only nodes with ``xs >= x_min`` are examined (e.g. 0 for downstream of the step).

    Returns
    -------
    list of dicts ``{"x": float, "type": "separation" | "reattachment", "index": i}``, ordered by
    x; ``index`` is the node just upstream of the crossing.
    """
    xs = _increasing("xs", xs)
    u = np.asarray(u_row, dtype=float)
    if u.shape != xs.shape:
        raise ValueError(f"u_row has shape {u.shape}, xs has {xs.shape}")
    ok = np.isfinite(u)
    if x_min is not None:
        ok &= xs >= x_min
    out: list[dict] = []
    n = xs.size
    i = 0
    while i < n:
        if not ok[i]:
            i += 1
            continue
        # one contiguous finite run [i, j)
        j = i
        while j < n and ok[j]:
            j += 1
        nz = [k for k in range(i, j) if u[k] != 0.0]
        for a, b in zip(nz[:-1], nz[1:]):
            if (u[a] > 0) == (u[b] > 0):
                continue
            if b == a + 1:
                x = xs[a] - u[a] * (xs[b] - xs[a]) / (u[b] - u[a])
            else:  # exact zeros at nodes a+1 .. b-1
                x = 0.5 * (xs[a + 1] + xs[b - 1])
            kind = "separation" if u[a] > 0 else "reattachment"
            out.append({"x": float(x), "type": kind, "index": int(a)})
        i = j
    return out


def _primary_reattachment_x(
    xs: np.ndarray, u: np.ndarray, h: float, start_within_h: float,
    bridge_h: float = DEFAULT_BRIDGE_H,
) -> float:
    """x (not scaled) of the primary reattachment on one lower-wall row; 0.0 / NaN as documented
    in :func:`mean_reattachment_length`."""
    down = xs > 0
    xd, ud = xs[down], u[down]
    fin = np.isfinite(ud)
    if not fin.any():
        return math.nan
    neg = fin & (ud < 0)
    if not neg.any():
        return 0.0
    if xd[np.flatnonzero(neg)[0]] > start_within_h * h:
        return 0.0  # reversed flow appears only far downstream: not the step's recirculation
    # runs of reversed flow that start within start_within_h; the primary bubble is the
    # longest of them (a run of a node or two at the foot of the step is noise in the weak
    # corner eddy, whose u is ~1 % of U: taking the first run there put the "reattachment"
    # at 0.09 h in a laminar step's batch mean)
    crossings = [c["x"] for c in wall_zero_crossings(xd, ud) if c["type"] == "reattachment"]
    best, best_len = math.nan, -1.0
    i, n = 0, len(xd)
    reach, prev_end = math.inf, -math.inf  # where the chain of bridged runs starts
    while i < n:
        if not neg[i]:
            i += 1
            continue
        j = i
        while j + 1 < n and neg[j + 1]:
            j += 1
        # a run after forward flow shorter than bridge_h starts where the one before did;
        # its own length still decides (the end is never carried over to a later run)
        reach = reach if xd[i] - prev_end < bridge_h * h else xd[i]
        prev_end = xd[j]
        if reach <= start_within_h * h:
            after = [x for x in crossings if xd[j] < x]
            end = after[0] if after and (j + 1 >= n or after[0] <= xd[j + 1]) else math.nan
            length = (end if np.isfinite(end) else xd[j]) - xd[i]
            if length > best_len:
                best, best_len = end, length
        i = j + 1
    return best


def wall_row_index(ys, fluid_cols, side: str, y_wall: float, *, within: float | None = None) -> int:
    """Index of the grid row nearest the wall ``y = y_wall`` (strictly inside the flow) whose
    nodes are all fluid in the columns given.

    ``fluid_cols`` is the (ny, k) fluid mask restricted to the columns that must be fluid;
    ``side`` is "lower" (search upwards from the wall) or "upper" (downwards). When no row is
    fluid everywhere (e.g. a short average with holes where no particle came near), the row
    with the largest fluid fraction among those within ``within`` of the wall (all rows when
    None) is used instead, the one nearest the wall on ties, and a warning is issued; its masked
    nodes then act as gaps in the crossing search. ValueError when even that row is less than
    half fluid.
    """
    ys = _increasing("ys", ys)
    fluid_cols = np.asarray(fluid_cols, dtype=bool)
    eps = 1e-9 * (ys[-1] - ys[0])
    if side == "lower":
        cand = np.flatnonzero(ys > y_wall + eps)
    elif side == "upper":
        cand = np.flatnonzero(ys < y_wall - eps)[::-1]
    else:
        raise ValueError(f"side must be 'lower' or 'upper', not {side!r}")
    if fluid_cols.shape[1] == 0 or cand.size == 0:
        raise ValueError(f"no grid columns or rows to search next to the {side} wall")
    for j in cand:
        if fluid_cols[j].all():
            return int(j)
    if within is not None:
        cand = cand[np.abs(ys[cand] - y_wall) <= within + eps]
    frac = fluid_cols[cand].mean(axis=1) if cand.size else np.zeros(0)
    if frac.size == 0 or frac.max() < 0.5:
        raise ValueError(
            f"no grid row next to the {side} wall (y = {y_wall:g}) is fluid in every column "
            "(nor in half of them); give the row explicitly"
        )
    j = int(cand[int(np.argmax(frac))])
    warnings.warn(
        f"no row next to the {side} wall is fluid in every column; using y = {ys[j]:g} "
        f"({frac.max():.0%} fluid), masked nodes are gaps",
        RuntimeWarning,
        stacklevel=3,
    )
    return j


def _check_field(xs, ys, a, fluid):
    xs = _increasing("xs", xs)
    ys = _increasing("ys", ys)
    a = np.asarray(a, dtype=float)
    fluid = np.asarray(fluid, dtype=bool)
    if a.shape != (ys.size, xs.size) or fluid.shape != a.shape:
        raise ValueError(
            f"field {a.shape} and fluid {fluid.shape} must both be (ny, nx) = "
            f"({ys.size}, {xs.size})"
        )
    return xs, ys, np.where(fluid, a, np.nan), fluid


def _lower_row(xs, ys, fluid, y_row, h):
    if y_row is not None:
        return int(np.argmin(np.abs(ys - y_row)))
    return wall_row_index(ys, fluid[:, xs > 0], "lower", 0.0, within=h)


def mean_reattachment_length(
    xs,
    ys,
    u_mean,
    fluid,
    h: float,
    y_row: float | None = None,
    *,
    start_within_h: float = DEFAULT_START_WITHIN_H,
) -> float:
    """Mean reattachment length x_R/h of the flow behind the step (Ting et al. 2006, Sec. 6,
    Table 1: the zero of the time-averaged x-velocity along the lower wall behind the step).

    The row used is the first grid row above the lower wall (y > 0) that is fluid at every node
    downstream of the step (x > 0), or, when ``y_row`` is given, the row nearest ``y_row``. If no
    row below y = h is fluid everywhere, the most nearly fluid one is used with a warning
    (:func:`wall_row_index`). Along
    that row (x > 0 only) the primary reattachment is the crossing of u from negative to
    positive that ends the longest run of reversed flow (u < 0) starting within
    ``start_within_h`` (a run that follows another across less than ``DEFAULT_BRIDGE_H``
    step heights of forward flow starts where that one does); crossings are located by
    :func:`wall_zero_crossings` (linear interpolation). A corner eddy (u > 0 at the foot of the
    step) is allowed as long as the reversed flow starts within ``start_within_h`` step heights of
    the step.

    Returns
    -------
    x_R / h (the step corner is at x = 0). ``0.0`` when the flow along the row never reverses
    (or reverses only further than ``start_within_h`` h downstream: no recirculation attached to
    the step). ``NaN`` when the reversed flow does not reattach within the row (the bubble runs
    out of the domain or into masked nodes) -- the caller has to report that.
    """
    xs, ys, u, fluid = _check_field(xs, ys, u_mean, fluid)
    if not h > 0:
        raise ValueError("step height h must be positive")
    j = _lower_row(xs, ys, fluid, y_row, h)
    return _primary_reattachment_x(xs, u[j], h, start_within_h) / h


def instantaneous_reattachment(
    xs, u_row, h: float, *, start_within_h: float = DEFAULT_START_WITHIN_H
) -> float:
    """Reattachment point x/h on one instantaneous lower-wall row of u (for a time series).

    The same detection as :func:`mean_reattachment_length` (the - to + crossing that ends the
    longest reversed run starting near the step; nodes x > 0 only; NaN entries are gaps),
    applied to a single row. Returns 0.0 when the row shows no reversed flow attached to the
    step and NaN when it does not reattach within the row. Le, Moin & Kim (1997) report
    instantaneous values fluctuating between 5 and 8 h; Ting et al. (2006, Sec. 7) describe
    the same fluctuation of the primary recirculation zone.
    """
    xs = _increasing("xs", xs)
    u = np.asarray(u_row, dtype=float)
    if u.shape != xs.shape:
        raise ValueError(f"u_row has shape {u.shape}, xs has {xs.shape}")
    if not h > 0:
        raise ValueError("step height h must be positive")
    return _primary_reattachment_x(xs, u, h, start_within_h) / h


def separation_points(
    xs,
    ys,
    u_mean,
    fluid,
    h: float,
    *,
    upper_wall_y: float | None = None,
    y_lower: float | None = None,
    y_upper: float | None = None,
) -> dict:
    """Every zero crossing of the mean u next to both walls (Ting et al. 2006, Sec. 7: secondary
    and tertiary recirculation behind the reattachment, recirculation on the upper wall).

    Lower wall: the row chosen as in :func:`mean_reattachment_length` (or nearest ``y_lower``),
    nodes x > 0. The fixed separation at the step corner is not a crossing of that row (the row
    starts in reversed flow) and is not listed. Upper wall: the grid row just below
    ``upper_wall_y`` (default 3h, i.e. H2 for expansion ratio 1.5) that is fluid over the whole
    row, or the row nearest ``y_upper``; the whole x range is examined. Types follow
    :func:`wall_zero_crossings` (flow in +x for both walls).

    Returns
    -------
    ``{"lower": [...], "upper": [...], "y_lower_over_h": float, "y_upper_over_h": float}`` where
    each list holds ``{"x_over_h": float, "type": "separation" | "reattachment"}`` in x order.
    """
    xs, ys, u, fluid = _check_field(xs, ys, u_mean, fluid)
    if not h > 0:
        raise ValueError("step height h must be positive")
    top = 3.0 * h if upper_wall_y is None else float(upper_wall_y)
    jl = _lower_row(xs, ys, fluid, y_lower, h)
    if y_upper is not None:
        ju = int(np.argmin(np.abs(ys - y_upper)))
    else:
        ju = wall_row_index(ys, fluid, "upper", top, within=h)
    down = xs > 0
    lower = [
        {"x_over_h": c["x"] / h, "type": c["type"]}
        for c in wall_zero_crossings(xs[down], u[jl, down])
    ]
    upper = [{"x_over_h": c["x"] / h, "type": c["type"]} for c in wall_zero_crossings(xs, u[ju])]
    return {
        "lower": lower,
        "upper": upper,
        "y_lower_over_h": float(ys[jl] / h),
        "y_upper_over_h": float(ys[ju] / h),
    }
