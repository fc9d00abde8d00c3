"""Table 1 of Ting et al. (2006) on the accurate scheme: the mean reattachment length at the
paper's particle counts for three closures, each row with its cost and, in the shear layer,
the scheme's numerical viscosity against the modelled eddy viscosity.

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
and volume relaxation. Each row is one ``python -m tisph bfs`` run into ``--runs DIR``
(outside the repository; a killed row resumes from its checkpoint on the next call):

    python benchmarks/bfs_table1.py --runs DIR --rows default:none default:sps default:ml
    python benchmarks/bfs_table1.py --runs DIR --rows 40k:ml 40k:sps --t-end 30
    python benchmarks/bfs_table1.py --runs DIR --collect

``--collect`` reads every finished row in DIR (its mean field analysed again by the present
code) and writes benchmarks/results/bfs_table1.{json,md};
rows already in the JSON whose folder is not in DIR are kept (rows run on other days and
machines: each row records its CPU and date, and its wall seconds are that machine's).

Shear-layer viscosities: ν_T is the mean ``eddy_viscosity`` of the fluid particles in the
box 0.5 ≤ x/h ≤ 4, |y − h|/h ≤ 0.25 (the separated layer behind the lip) over the snapshots
of the averaging window. ν_num is the effective viscosity the same scheme (``background``
option of ``benchmarks/numerical_dissipation.py``: h = 1.6 dx, shifting, background pressure
0.01 ρ0c²) gives the nearly inviscid Taylor–Green vortex at the row's particles across H2,
interpolated in log–log between the measured 25 / 50 / 100 across (the vortex of size H2 at
the row's spacing).
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))

RESULTS = HERE / "results" / "bfs_table1.json"
DISSIPATION = HERE / "results" / "numerical_dissipation.json"
ACCURATE = {"h_ratio": 1.6, "shifting": "on", "shifting_walls": "along",
            "inlet_density": "fluid_mean"}
CLOSURES = {"none": ("standard SPH", {"closure": "none", "wall_function": "off"}),
            "sps": ("SPH + Smagorinsky (Δ = h) + wall functions", {}),
            "ml": ("SPH + mixing length (Escudier) + wall functions",
                   {"closure": "mixing_length"}),
            "ke": ("SPH + k-epsilon (Launder & Spalding) + wall functions",
                   {"closure": "k_epsilon"})}
#: shear-layer box in step heights: x from, x to, |y - h| at most
SHEAR_LAYER = (0.5, 4.0, 0.25)


def run_command(row: str, runs: Path, t_end: float, threads: int, arch: str) -> list[str]:
    preset, closure = row.split(":")
    out = runs / f"{preset}_{closure}"
    if (out / "checkpoint.h5").exists() and not (out / "summary.json").exists():
        return [sys.executable, "-m", "tisph", "resume", str(out), "--threads", str(threads),
                "--quiet"]
    size = [] if preset == "default" else ["--particles", preset]
    sets = []
    for k, v in {**ACCURATE, **CLOSURES[closure][1]}.items():
        sets += ["--set", f"{k}={v}"]
    return [sys.executable, "-m", "tisph", "bfs", *size, "--arch", arch, "--threads",
            str(threads), "--t-end", str(t_end), "--out", str(out), "--force", "--quiet",
            "--no-render", "--snapshot-every", "2", "--checkpoint-interval", "300", *sets]


def shear_layer_eddy_viscosity(run: Path, window: tuple[float, float], h_step: float) -> dict:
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


def reanalysed(run: Path) -> dict:
    """The run's mean-field analysis redone by the present code (``python -m tisph analyze``,
    from ``mean_field.h5``), so that every row is read by the same reattachment search."""
    proc = subprocess.run([sys.executable, "-m", "tisph", "analyze", str(run)], cwd=ROOT,
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"analysing {run} failed: {proc.stderr.strip().splitlines()[-1:]}")
    return json.loads((run / "analysis.json").read_text())


def collect_row(run: Path) -> dict:
    s = json.loads((run / "summary.json").read_text())
    again = reanalysed(run)
    for k in ("reattachment_length", "reattachment_interval", "reattachment_batches",
              "averaging_window"):
        s["metrics"][k] = again.get(k)
    s = {**s, **s["metrics"]}  # the run's figures and its metrics, read alike below
    meta = json.loads((run / "scene.json").read_text())
    preset, closure = run.name.split("_", 1)
    p = meta["params"]
    hs = 1.0 - 1.0 / p["expansion_ratio"]
    window = s["metrics"].get("averaging_window") or [0.0, 0.0]
    nut = shear_layer_eddy_viscosity(run, tuple(window), hs)
    across = float(p["resolution"])
    nu_num = numerical_viscosity(across)
    ratio = None if nu_num is None or not nut["nu_t_shear_layer"] else \
        nu_num / nut["nu_t_shear_layer"]
    return {"preset": preset, "closure": closure, "case": CLOSURES[closure][0],
            "particles": s["particles"], "across": across,
            "reattachment_length": s.get("reattachment_length"),
            "reattachment_interval": s.get("reattachment_interval"),
            # the batch means in time order: a drift across the window is a bubble still
            # growing or shrinking, which the batch-means interval alone does not show
            "reattachment_batches": s["metrics"].get("reattachment_batches"),
            "averaging_window": window, "density_variation": s.get("density_variation"),
            "density_variation_p99": s.get("density_variation_p99"),
            "mass_flux_balance": s.get("mass_flux_balance"), "steps": s["steps"],
            "sim_time": s["sim_time"], "wall_seconds": s["wall_seconds"],
            "particle_steps_per_second": s["particle_steps_per_second"],
            "nu_numerical": nu_num, **nut, "nu_num_over_nu_t": ratio,
            "complete": s.get("complete"), "arch": s["arch"], "run": run.name,
            "threads": s.get("threads"), "cpu": (s.get("machine") or {}).get("cpu"),
            "date": time.strftime("%Y-%m-%d", time.gmtime((run / "summary.json").stat()
                                                          .st_mtime))}


def batch_trend(batches) -> str:
    """First, lowest, highest and last batch mean ("" for rows collected without them)."""
    if not batches:
        return ""
    return (f"{batches[0]:.2f} → {batches[-1]:.2f} (range {min(batches):.2f}–"
            f"{max(batches):.2f}, {len(batches)} batches)")


def _f(v, fmt):
    return "" if v is None else format(v, fmt)


def markdown(rows: list, stamp: str) -> str:
    from tisph.cases.bfs.references import table1_reference_rows

    out = [f"`python benchmarks/bfs_table1.py --runs DIR --collect` ({stamp}, f32). Each "
           "row's wall seconds are those of its own 2-core machine (CPU and threads in the "
           "last column; rows marked 1 thread ran two at a time). Scheme and closures: the "
           "docstring of `benchmarks/bfs_table1.py` and `docs/results.md`.", "",
           "| Case | N | L = x_R/h | ±95 % | window | batch means, first → last | steps "
           "| wall s | particle-steps/s | ν_num | ν_T (shear layer) | ν_num/ν_T | machine |",
           "|---" * 13 + "|"]
    for r in table1_reference_rows(only_table1=True):
        out.append(f"| {r['case']} | {r['N'] or ''} | {r['L_over_h']:.2f} | "
                   f"{r['uncertainty'] or ''} | | | | | | | | | |")
    for r in sorted(rows, key=lambda r: (list(CLOSURES).index(r["closure"]), r["particles"])):
        w = r["averaging_window"]
        out.append(
            f"| tisph {r['case']} | {r['particles']} | {_f(r['reattachment_length'], '.2f')} "
            f"| {_f(r['reattachment_interval'], '.2f')} | {w[0]:.1f}–{w[1]:.1f} | "
            f"{batch_trend(r.get('reattachment_batches'))} | {r['steps']} | "
            f"{r['wall_seconds']:.0f} | {r['particle_steps_per_second']:.2e} | "
            f"{_f(r['nu_numerical'], '.2e')} | {_f(r['nu_t_shear_layer'] or None, '.2e')} | "
            f"{_f(r['nu_num_over_nu_t'], '.2f')} | {r.get('cpu') or 'x86_64, 2 cores'}, "
            f"{r.get('threads') or 1} thread{'s' if (r.get('threads') or 1) > 1 else ''}"
            f"{', ' + r['date'] if r.get('date') else ''} |")
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=Path, required=True, help="row folders (outside the repo)")
    ap.add_argument("--rows", nargs="*", default=[], help="PRESET:CLOSURE, PRESET one of "
                    "default|40k|160k|360k, CLOSURE one of " + "|".join(CLOSURES))
    ap.add_argument("--t-end", type=float, default=40.0)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--arch", default="cpu")
    ap.add_argument("--collect", action="store_true")
    a = ap.parse_args(argv)
    a.runs.mkdir(parents=True, exist_ok=True)
    for row in a.rows:
        if row.count(":") != 1 or row.split(":")[1] not in CLOSURES:
            ap.error(f"row {row!r}: write PRESET:CLOSURE, CLOSURE one of {', '.join(CLOSURES)}")
        cmd = run_command(row, a.runs, a.t_end, a.threads, a.arch)
        print("running:", " ".join(cmd), flush=True)
        subprocess.run(cmd, check=True, cwd=ROOT)
    if a.collect:
        rows = [collect_row(d) for d in sorted(a.runs.iterdir())
                if d.is_dir() and (d / "summary.json").exists()
                and d.name.split("_", 1)[-1] in CLOSURES]
        fresh = {r["run"] for r in rows}
        if RESULTS.exists():
            rows += [r for r in json.loads(RESULTS.read_text())["rows"]
                     if r["run"] not in fresh]
        stamp = time.strftime("%Y-%m-%d %H:%M")
        RESULTS.write_text(json.dumps({"date": stamp, "machine": platform.platform(),
                                       "rows": rows}, indent=1))
        RESULTS.with_suffix(".md").write_text(markdown(rows, stamp))
        print(RESULTS.with_suffix(".md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
