"""Table 1 of Ting et al. (2006) on the accurate scheme: the mean reattachment length x_R/h
of the turbulent backward-facing step at the paper's particle counts for four closures,
against Kim et al.'s 7.0, each row with its cost, the stationarity of its window and, in the
shear layer, the scheme's numerical viscosity against the modelled eddy viscosity; and per
closure whether the particle counts converge.

Closures (stated before any row ran, with their argument in ``docs/results.md``):
- ``none``: standard SPH (no eddy viscosity, no wall function), the paper's first rows;
- ``sps``: SPH + Smagorinsky SPS at the paper's Δ = h (C_S = 0.2) + log-law wall functions;
- ``ml``: Prandtl's mixing length with Escudier's limit, ℓ = min(0.41 d, 0.09 δ)
  (``engine/physics/turbulence.py``), + wall functions: a RANS length fixed by the geometry.
- ``ke``: the standard k–ε model (Launder & Spalding 1974, ``engine/physics/k_epsilon.py``) with
  the wall functions' log-law values on the first row: a RANS length carried by the flow.

The scheme (``ACCURATE``): h = 1.6 dx, particle shifting C = 2, Taylor-corrected, along the
walls only, the inflow buffer's density following the fluid — the laminar step's scheme
(``cases/bfs/laminar.py``) with the turbulent scene's Cleary viscosity, background pressure
and volume relaxation.

The study is a sweep (``tisph.sweep``; ``--write-spec FILE`` writes its spec, as
``benchmarks/specs/table1.toml`` is): per closure one warm chain over the paper's counts,
40k cold to t = 40 (the scene's automatic averaging start), then 160k from the 40k row's end
state and 360k from the 160k row's, each 30 more time units averaged over its last 20::

    python benchmarks/bfs_table1.py --runs DIR                        # the table (CPU-days)
    python benchmarks/bfs_table1.py --runs DIR --closures ml ke --particles 40k 160k
    python benchmarks/bfs_table1.py --write-spec benchmarks/specs/table1.toml
    python benchmarks/bfs_table1.py --report-only                     # Markdown from the JSON
    python benchmarks/bfs_table1.py --report-only --out benchmarks/results/bfs_table1_bfs_scheme

The run folders go to ``--runs`` (outside the repository; a rerun skips the finished rows and
resumes one cut off from its checkpoint). Writes ``benchmarks/results/bfs_table1.{json,md}``:
the sweep's rows, each with the shear-layer viscosities below (``shear_layer``) and the date
of its summary, and the table laid out by the shared report module (:mod:`tisph.app.report`),
the convergence in N by :func:`tisph.app.report.grid_convergence`. ``--report-only`` runs
nothing and writes the Markdown again from the rows the JSON holds: the committed rows of
both tables were measured one ``python -m tisph bfs`` run at a time and are kept in the
sweep's row form, with the JSON's ``command`` and ``note`` saying how they ran.

Shear-layer viscosities: ν_T is the mean ``eddy_viscosity`` of the fluid particles in the
box 0.5 ≤ x/h ≤ 4, |y − h|/h ≤ 0.25 (the separated layer behind the lip) over the snapshots
of the averaging window. ν_num is the effective viscosity the same scheme (``background``
option of ``benchmarks/numerical_dissipation.py``: h = 1.6 dx, shifting, background pressure
0.01 ρ0c²) gives the nearly inviscid Taylor–Green vortex at the row's particles across H2,
interpolated in log–log between the measured 25 / 50 / 100 across (the vortex of size H2 at
the row's spacing); none outside that range.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
DISSIPATION = RESULTS / "numerical_dissipation.json"
ACCURATE = {"h_ratio": 1.6, "shifting": True, "shifting_walls": "along",
            "inlet_density": "fluid_mean"}
#: closure: (the rows' variant, its --set values besides ACCURATE)
CLOSURES = {"none": ("standard SPH", {"closure": "none", "wall_function": False}),
            "sps": ("SPH + Smagorinsky (Δ = h) + wall functions", {}),
            "ml": ("SPH + mixing length (Escudier) + wall functions",
                   {"closure": "mixing_length"}),
            "ke": ("SPH + k-epsilon (Launder & Spalding) + wall functions",
                   {"closure": "k_epsilon"})}
PRESETS = ["40k", "160k", "360k"]
#: Kim, Kline & Johnston 1980 (the scene's reference_reattachment)
KIM = 7.0
#: shear-layer box in step heights: x from, x to, |y - h| at most
SHEAR_LAYER = (0.5, 4.0, 0.25)
OK = ("done", "resumed", "skipped")
#: the table's word on rows this script ran
ABOUT = ("Each row's wall seconds are those of its own machine (CPU and threads in the last "
         "column). Scheme and closures: the docstring of `benchmarks/bfs_table1.py` and "
         "`docs/results.md`.")
SPEC_ABOUT = """\
Table 1 of Ting et al. (2006) on the accurate scheme, through the sweep: per closure the
paper's three particle counts as a warm chain. 40k runs cold to t = 40 (automatic averaging
start); 160k starts from the 40k row's end state and 360k from the 160k row's, each run 30
more time units and averaged over its last 20. A rerun skips finished rows and resumes one
cut off from its checkpoint.
  python benchmarks/bfs_table1.py --runs DIR          # the sweep, then its table
  python -m tisph sweep benchmarks/specs/table1.toml --threads-per-run 2 --workers 1
  python -m tisph sweep benchmarks/specs/table1.toml --scheduler tcp://HOST:8786   # a cluster
(rows on a GPU: python benchmarks/bfs_table1.py --arch cuda.) Rows of one closure run in
turn; the closures fill the other workers."""


def spec(closures: list[str], presets: list[str], t_end: float = 40.0, extend: float = 30.0,
         averaging_after: float = 10.0, arch: str = "cpu") -> dict:
    """The study as a sweep spec: one block a closure, its counts a warm chain (two or more
    counts; one count runs cold), the error against Kim's 7.0 (``reattachment_error``)."""
    grid: dict = {"particles": list(presets)}
    if arch != "cpu":
        grid["arch"] = [arch]
    out = {"name": "table1", "out": "benchmarks/results/table1", "scenes": ["bfs"],
           "metric": "reattachment_error", "t_end": float(t_end), "snapshot_every": 2.0,
           "checkpoint_interval": 300.0}
    if len(presets) > 1:
        out["warm_start"] = {"extend": float(extend), "averaging_after": float(averaging_after)}
    out["runs"] = [{"variant": CLOSURES[c][0], "set": {**ACCURATE, **CLOSURES[c][1]},
                    "grid": {k: list(v) for k, v in grid.items()}} for c in closures]
    return out


def shear_layer_eddy_viscosity(run: Path, window, h_step: float) -> dict:
    """Mean ν_T over the shear-layer box, over the snapshots inside the averaging window."""
    from tisph.engine.fields.state import FLUID
    from tisph.services.io.snapshots import list_snapshots, read_snapshot

    x0, x1, dy = SHEAR_LAYER
    vals = []
    for path in list_snapshots(run):
        arrays, attrs = read_snapshot(path)
        if not window[0] <= attrs["time"] <= window[1] or "eddy_viscosity" not in arrays:
            continue
        x = arrays["x"] / h_step
        box = ((arrays["kind"] == FLUID) & (x[:, 0] >= x0) & (x[:, 0] <= x1)
               & (np.abs(x[:, 1] - 1.0) <= dy))
        vals.append(float(np.mean(arrays["eddy_viscosity"][box])))
    return {"nu_t_shear_layer": float(np.mean(vals)) if vals else 0.0, "snapshots": len(vals)}


def numerical_viscosity(across: float) -> float | None:
    """ν_eff of the ``background`` scheme at ``across`` particles per vortex, log–log
    interpolated (None outside the measured range)."""
    rows = [r for r in json.loads(DISSIPATION.read_text())["rows"]
            if r["option"] == "background" and r["re"] == 1e5 and r.get("nu_eff")]
    n = np.array([r["resolution"] for r in rows], float)
    nu = np.array([r["nu_eff"] for r in rows])
    order = np.argsort(n)
    n, nu = n[order], nu[order]
    if not n[0] <= across <= n[-1]:
        return None
    return float(np.exp(np.interp(math.log(across), np.log(n), np.log(nu))))


def study_row(row: dict) -> dict:
    """A sweep row with what this study adds from its run folder: the shear-layer
    viscosities (``shear_layer``) and the date of its summary (UTC). A row without a result
    is kept as the sweep gave it."""
    if row["status"] not in OK:
        return dict(row)
    run = Path(row["run_dir"])
    params = row.get("params") or {}
    h_step = 1.0 - 1.0 / params.get("expansion_ratio", 1.5)
    window = (row.get("metrics") or {}).get("averaging_window") or [0.0, 0.0]
    nut = shear_layer_eddy_viscosity(run, window, h_step)
    nu_num = numerical_viscosity(float(row["resolution"]))
    ratio = nu_num / nut["nu_t_shear_layer"] if nu_num and nut["nu_t_shear_layer"] else None
    summary = run / "summary.json"
    return {**row, "shear_layer": {**nut, "nu_numerical": nu_num, "nu_num_over_nu_t": ratio},
            "date": (time.strftime("%Y-%m-%d", time.gmtime(summary.stat().st_mtime))
                     if summary.exists() else None)}


def _f(v, fmt: str, blank: str = "") -> str:
    return blank if v is None else format(v, fmt)


def batch_trend(batches) -> str:
    """First, lowest, highest and last batch mean ("" for a row that kept none)."""
    if not batches:
        return ""
    return (f"{batches[0]:.2f} → {batches[-1]:.2f} (range {min(batches):.2f}–"
            f"{max(batches):.2f}, {len(batches)} batches)")


def machine(r: dict) -> str:
    """The row's CPU (or that none was recorded), threads, arch other than cpu, date."""
    threads = r.get("threads")
    parts = [r.get("cpu") or "CPU not recorded"]
    if threads:
        parts.append(f"{threads} thread{'s' if threads > 1 else ''}")
    if r.get("arch") not in (None, "cpu"):
        parts.append(r["arch"])
    if r.get("date"):
        parts.append(r["date"])
    return ", ".join(parts)


def variant_order(rows: list[dict]) -> list[str]:
    """The variants of the rows: the closures' in CLOSURES order, then any other in the
    order of its first row."""
    known = [label for label, _ in CLOSURES.values()]
    seen = [r["variant"] for r in rows]
    return [v for v in known if v in seen] + \
        list(dict.fromkeys(v for v in seen if v not in known))


def _cells(r: dict) -> list[str]:
    n = r.get("particles")
    head = [f"tisph {r['variant']}", "" if n is None else str(n),
            _f(r.get("resolution"), "d", "–")]
    if r["status"] not in OK:
        return head + [f"{r['status']}: " + (r.get("message") or "no message")[:120]] + \
            ["–"] * 12
    from tisph.app.report_html import averaging_text

    m = r.get("metrics") or {}
    xr = m.get("reattachment_length")
    w = m.get("averaging_window") or [math.nan, math.nan]
    sl = r.get("shear_layer") or {}
    rate = r.get("particle_steps_per_second")
    return head + [
        _f(xr, ".2f"), _f(m.get("reattachment_interval"), ".2f"),
        "" if xr is None else f"{100 * (xr - KIM) / KIM:+.1f} %", averaging_text(r),
        f"{w[0]:.1f}–{w[1]:.1f}", batch_trend(m.get("reattachment_batches")),
        _f(r.get("steps"), "d"), _f(r.get("wall_seconds"), ".0f"), _f(rate, ".2e"),
        _f(sl.get("nu_numerical"), ".2e"), _f(sl.get("nu_t_shear_layer") or None, ".2e"),
        _f(sl.get("nu_num_over_nu_t"), ".2f"), machine(r)]


def spacing(rows: list[dict]) -> list[float]:
    """The rows' particle spacings for the order: each row's dx where every row has one,
    else N^(−1/2) (the spacing of N particles on a fixed 2D domain, up to a factor)."""
    dx = [r.get("dx") for r in rows]
    if all(isinstance(v, (int, float)) and math.isfinite(v) and v > 0 for v in dx):
        return [float(v) for v in dx]
    return [r["particles"] ** -0.5 for r in rows]


def convergence(rows: list[dict]) -> list[dict]:
    """Per variant with a result at two or more particle counts: x_R/h over its counts
    (:func:`tisph.app.report.grid_convergence`; the last row at a count wins), and the counts
    whose window is not stationary (their mean is no result, so neither is the reading)."""
    from tisph.app.report import grid_convergence
    from tisph.app.report_html import not_stationary

    out = []
    for v in variant_order(rows):
        at = {}
        for r in rows:
            m = r.get("metrics") or {}
            if r["variant"] == v and r["status"] in OK and m.get("reattachment_length") \
                    is not None:
                at[r["particles"]] = r
        if len(at) < 2:
            continue
        mine = sorted(at.values(), key=lambda r: r["particles"])
        out.append({"variant": v, "rows": mine, "particles": [r["particles"] for r in mine],
                    "drifting": [r["particles"] for r in mine if not_stationary(r)],
                    "fit": grid_convergence(spacing(mine), [r["metrics"]["reattachment_length"]
                                                            for r in mine])})
    return out


def paper_convergence() -> list[dict]:
    """The paper's own closures over its three counts (spacing N^(−1/2)), read alike."""
    from tisph.app.report import grid_convergence
    from tisph.cases.bfs.references import table1_reference_rows

    by: dict[str, list] = {}
    for r in table1_reference_rows(only_table1=True):
        if r["N"]:
            by.setdefault(r["case"].split(":")[0], []).append(r)
    return [{"variant": f"Ting et al. 2006, {name}", "particles": [r["N"] for r in rs],
             "drifting": [], "fit": grid_convergence([r["N"] ** -0.5 for r in rs],
                                                     [r["L_over_h"] for r in rs])}
            for name, rs in by.items() if len(rs) >= 2]


def markdown(rows: list[dict], stamp: str, command: str, note: str | None = None) -> str:
    """The study's Markdown: the command, ``note`` (how the rows ran; default ``ABOUT``), the
    paper's rows, ours (per closure by particle count), and the convergence in N per
    closure, ours and the paper's."""
    from tisph.app.report import convergence_cells, markdown_table
    from tisph.cases.bfs.references import table1_reference_rows

    out = [f"`{command}` ({stamp}, f32). {note or ABOUT}", "",
           "x_R/h against Kim et al.'s 7.0; ±95 %: the batch-means interval; stationary: "
           "whether the window's batch means neither trend nor differ between halves "
           "(`services/analysis/stats.stationarity`), without which the mean is no result.",
           ""]
    order = variant_order(rows)
    mine = sorted(rows, key=lambda r: (order.index(r["variant"]), r.get("particles") or 0))
    refs = [[r["case"], r["N"] or "", "", f"{r['L_over_h']:.2f}", r["uncertainty"] or "",
             *[""] * 11] for r in table1_reference_rows(only_table1=True)]
    out += markdown_table(["Case", "N", "across H2", "L = x_R/h", "±95 %", "vs Kim 7.0",
                           "stationary", "window", "batch means, first → last", "steps",
                           "wall s", "particle-steps/s", "ν_num", "ν_T (shear layer)",
                           "ν_num/ν_T", "machine"],
                          refs + [_cells(r) for r in mine])
    conv = convergence(rows) + paper_convergence()
    if conv:
        out += ["", "Convergence in N per closure: x_R/h at each count, coarse to fine, the "
                "successive differences, and where three counts exist the observed order p "
                "of x_R = x_∞ + C dx^p through the three finest (dx the rows' spacing, "
                "N^(−1/2) for the paper's rows) with its x_∞ "
                "(`tisph.app.report.grid_convergence`).", ""]
        lines = []
        for c in conv:
            cells = convergence_cells(c["fit"], ".2f", [f"{n:,}" for n in c["particles"]])
            if c["drifting"]:
                cells[-1] += " — but no result: " + ", ".join(f"{n:,}" for n in c["drifting"]) \
                    + " not stationary"
            lines.append([c["variant"], *cells])
        out += markdown_table(["closure", "x_R/h (N)", "successive differences",
                               "observed order", "x_∞", "reading"], lines)
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    from tisph.app.bench import add_study_options, rewrite_study_report, run_study, write_study

    argv = sys.argv[1:] if argv is None else list(argv)
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--closures", nargs="+", default=list(CLOSURES), choices=list(CLOSURES))
    ap.add_argument("--particles", nargs="+", default=PRESETS, choices=PRESETS,
                    help="the counts of each chain, coarse to fine")
    ap.add_argument("--t-end", type=float, default=40.0, help="end of the coarsest row")
    ap.add_argument("--extend", type=float, default=30.0,
                    help="how much longer each finer row runs than its source")
    ap.add_argument("--arch", default="cpu")
    ap.add_argument("--out", type=Path, default=RESULTS / "bfs_table1")
    add_study_options(ap, threads=2, workers=1, report_only=True)
    a = ap.parse_args(argv)
    if a.report_only:
        rewrite_study_report(a.out, markdown, "python benchmarks/bfs_table1.py")
        return 0
    presets = sorted(a.particles, key=PRESETS.index)
    sweep_rows = run_study(spec(a.closures, presets, a.t_end, a.extend, arch=a.arch), a,
                           "benchmarks/bfs_table1.py", SPEC_ABOUT)
    if sweep_rows is None:
        return 0
    rows = [study_row(r) for r in sweep_rows]
    stamp = time.strftime("%Y-%m-%d %H:%M")
    command = " ".join(["python benchmarks/bfs_table1.py", *argv])
    write_study(a.out, rows, stamp, markdown(rows, stamp, command), command=command)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
