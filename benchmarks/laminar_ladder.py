"""The laminar backward-facing step ladder: ``bfs-laminar`` at Re_D and resolutions, against
Erturk 2008 (``tisph/cases/bfs/laminar.py``), with the steadiness of each run.

    python benchmarks/laminar_ladder.py --runs /scratch/ladder                 # run all
    python benchmarks/laminar_ladder.py --runs /scratch/ladder --re 100 --resolutions 20 30
    python benchmarks/laminar_ladder.py --runs /scratch/ladder --collect       # tables only

Each run is ``python -m tisph bfs-laminar --resolution N --set re=RE --t-end 40 --no-render
--quiet --threads 1 --out RUNS/re{RE}_r{N}``; a folder that already holds a complete run is
analysed again (``python -m tisph analyze``), not re-run. Keep ``--runs`` outside the
repository. Writes ``benchmarks/results/laminar_ladder.{json,md}``; rows already in the JSON
whose folder is not in ``--runs`` are kept (each row records its CPU, threads and date: its
wall seconds are that machine's).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
#: the metrics of the reattachment where the mean wall shear stress turns positive
WALL_SHEAR_KEYS = ("reattachment_wall_shear", "reattachment_wall_shear_interval",
                   "reattachment_wall_shear_error", "steadiness_wall_shear",
                   "steadiness_wall_shear_fitted", "wall_shear_crossings")
RESULTS = ROOT / "benchmarks" / "results"


def steadiness_of(run: Path) -> dict:
    from tisph.cases.base import upgrade_params
    from tisph.cases.bfs.laminar import LaminarBackwardFacingStep, steadiness

    meta = json.loads((run / "scene.json").read_text())
    scene = LaminarBackwardFacingStep(upgrade_params(meta["params"]))
    with h5py.File(run / "mean_field.h5", "r") as f:
        names = sorted(k for k in f.keys() if k.startswith("batch_") and k.endswith("_u"))
        t0s = f["batch_t0"][()]
        batches = [{"t0": float(t0s[i]), "u_mean": f[k][()],
                    "fluid": f[k.replace("_u", "_fluid")][()].astype(bool)}
                   for i, k in enumerate(names)]
        arrays = {k: f[k][()] for k in ("xs", "ys", "row_t", "rows")}
    return steadiness(arrays["xs"], arrays["ys"], scene.h_step, arrays["row_t"],
                      arrays["rows"], batches)


def by_height(row: dict) -> str:
    """The steadiness interval at fixed heights above the wall (``steadiness_by_height``),
    "—" for rows collected before it was recorded."""
    prof = row.get("steadiness_by_height")
    if not prof:
        return "—"
    return " / ".join("—" if p["interval"] is None else f"{100 * p['interval']:.2f}"
                      for p in prof) + " %"


def by_wall_shear(row: dict) -> str:
    """x_R/h where the mean τ_w turns positive, its error and steadiness; "—" for rows run
    before the wall shear stress was recorded."""
    xr = row.get("reattachment_wall_shear")
    if xr is None:
        return "— | — | —"
    ci, err, st = (row.get(k) for k in ("reattachment_wall_shear_interval",
                                         "reattachment_wall_shear_error",
                                         "steadiness_wall_shear"))
    return (f"{xr:.3f}" + (f" ± {ci:.3f}" if ci else "") + " | "
            + ("—" if err is None else f"{100 * err:+.1f} %") + " | "
            + ("—" if st is None else f"{100 * st:.2f} %"))


def by_fitted_line(row: dict) -> str:
    """The τ_w steadiness by the zero of a least-squares line over ±0.1 / 0.2 / 0.4 h
    (``wall_shear.fitted_zero``); "—" where not recorded or too few columns."""
    fits = row.get("steadiness_wall_shear_fitted")
    if not fits:
        return "—"
    return " / ".join("—" if f["steadiness"] is None else f"{100 * f['steadiness']:.2f}"
                      for f in fits) + " %"


def one(run: Path, re: float, n: int, t_end: float, collect: bool) -> dict | None:
    summary = run / "summary.json"
    if not summary.exists() or not json.loads(summary.read_text()).get("complete"):
        if collect:
            return None
        cmd = [sys.executable, "-m", "tisph", "bfs-laminar", "--resolution", str(n),
               "--set", f"re={re:g}", "--t-end", str(t_end), "--no-render", "--quiet",
               "--threads", "1", "--out", str(run), "--force"]
        subprocess.run(cmd, cwd=ROOT, check=False)
        if not summary.exists():
            return {"re": re, "resolution": n, "ok": False}
    s = json.loads(summary.read_text())
    proc = subprocess.run([sys.executable, "-m", "tisph", "analyze", str(run)], cwd=ROOT,
                          capture_output=True, text=True)
    a = json.loads(proc.stdout) if proc.returncode == 0 else {}
    ref = s["metrics"].get("reference_reattachment")
    xr = a.get("reattachment_length", s["metrics"].get("reattachment_length"))
    return {"re": re, "resolution": n, "ok": True, "particles": s["particles"],
            "cpu": (s.get("machine") or {}).get("cpu"), "threads": s.get("threads"),
            "date": time.strftime("%Y-%m-%d", time.gmtime(summary.stat().st_mtime)),
            "steps": s["steps"], "t_end": s["sim_time"], "wall_seconds": s["wall_seconds"],
            "reattachment_length": xr, "reattachment_interval": a.get("reattachment_interval"),
            "reference": ref, "error": (xr - ref) / ref if ref else None,
            "upper_wall": a.get("separation_points", {}).get("upper"),
            **{k: a.get(k) for k in WALL_SHEAR_KEYS},
            **steadiness_of(run)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=Path, required=True, help="folder for the run folders")
    ap.add_argument("--re", type=float, nargs="+", default=[100.0, 200.0, 400.0])
    ap.add_argument("--resolutions", type=int, nargs="+", default=[20, 30, 40, 50])
    ap.add_argument("--t-end", type=float, default=40.0)
    ap.add_argument("--collect", action="store_true", help="only tabulate finished runs")
    a = ap.parse_args(argv)
    rows = []
    for re in a.re:
        for n in a.resolutions:
            r = one(a.runs / f"re{re:g}_r{n}", re, n, a.t_end, a.collect)
            if r is not None:
                rows.append(r)
                print(json.dumps({k: r.get(k) for k in ("re", "resolution",
                                                        "reattachment_length", "error")}))
    found = {(r["re"], r["resolution"]) for r in rows}
    old = RESULTS / "laminar_ladder.json"
    if old.exists():
        rows += [r for r in json.loads(old.read_text())["rows"]
                 if (r["re"], r["resolution"]) not in found]
    rows.sort(key=lambda r: (r["re"], r["resolution"]))
    stamp = time.strftime("%Y-%m-%d %H:%M")
    (RESULTS / "laminar_ladder.json").write_text(json.dumps({"date": stamp, "rows": rows},
                                                            indent=1))
    lines = [f"`python benchmarks/laminar_ladder.py` ({stamp}, f32; bfs-laminar defaults, "
             "t = 40; each row's wall seconds on its own 2-core machine, last column).", "",
             "First row: x_R/h where the batch-mean u on the grid row nearest the wall "
             "changes sign; by τ_w: where the mean wall shear stress of the lower wall "
             "turns positive (Erturk's definition; `tisph/cases/bfs/wall_shear.py`). The last "
             "column judges the steadiness by the zero of a least-squares line through τ_w "
             "over ±0.1 / 0.2 / 0.4 h about the crossing (`wall_shear.fitted_zero`), which "
             "does not count the column-scale noise of the wall particles as motion of the "
             "bubble.", "",
             "| Re_D | across H2 | particles | x_R/h, first row (95 %) | Erturk 2008 | error "
             "| steadiness interval (band) | interval at 0.05 / 0.1 / 0.2 h | x_R/h by τ_w "
             "(95 %) | error | steadiness | τ_w steadiness, line over ±0.1 / 0.2 / 0.4 h "
             "| wall s | machine |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if not r["ok"]:
            lines.append(f"| {r['re']:g} | {r['resolution']} | failed |" + " |" * 11)
            continue
        ci = r["reattachment_interval"]
        lines.append(
            f"| {r['re']:g} | {r['resolution']} | {r['particles']:,} | "
            f"{r['reattachment_length']:.3f}" + (f" ± {ci:.3f}" if ci else "") + " | "
            f"{r['reference']} | {100 * r['error']:+.1f} % | "
            f"{100 * (r['steadiness_interval'] or float('nan')):.2f} % "
            f"({100 * (r['steadiness_band'] or float('nan')):.1f} %) | "
            f"{by_height(r)} | {by_wall_shear(r)} | {by_fitted_line(r)} | "
            f"{r['wall_seconds']:.0f} | "
            f"{r.get('cpu') or 'x86_64'}, "
            f"{r.get('threads') or 1} thread{'s' if (r.get('threads') or 1) > 1 else ''}"
            f"{', ' + r['date'] if r.get('date') else ''} |")
    lines += ["", "Observed order of convergence towards Erturk's value (least-squares slope of "
              "log |error| against log dx over the resolutions run; the reference is taken as "
              "exact):", ""]
    for re in sorted({r["re"] for r in rows}):
        pts = [(1.0 / r["resolution"], abs(r["error"])) for r in rows
               if r["ok"] and r["re"] == re and r["error"]]
        if len(pts) >= 3:
            order = float(np.polyfit(np.log([p[0] for p in pts]),
                                     np.log([p[1] for p in pts]), 1)[0])
            lines.append(f"- Re_D = {re:g}, first row: order {order:.2f} over {len(pts)} "
                         "resolutions")
        pts = [(1.0 / r["resolution"], abs(r["reattachment_wall_shear_error"])) for r in rows
               if r["ok"] and r["re"] == re and r.get("reattachment_wall_shear_error")]
        if len(pts) >= 3:
            order = float(np.polyfit(np.log([p[0] for p in pts]),
                                     np.log([p[1] for p in pts]), 1)[0])
            lines.append(f"- Re_D = {re:g}, by τ_w: order {order:.2f} over {len(pts)} "
                         "resolutions")
    (RESULTS / "laminar_ladder.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {RESULTS / 'laminar_ladder.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
