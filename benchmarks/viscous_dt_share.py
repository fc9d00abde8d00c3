"""How much of a Table 1 row's cost the viscous time-step limit is, measured on the rows that
ran and carried to the paper's finer N.

    python benchmarks/viscous_dt_share.py --runs runs/table1

For every finished row in ``--runs`` (the folders ``benchmarks/bfs_table1.py`` writes): the
time step the run took (``summary.json``: steps, simulated time, the limit that set the last
step), and the largest eddy viscosity in the fluid, ν_T,max (the median over the snapshots of
the second half of the run of each snapshot's maximum). From them, the viscous limit the row
would have had at that ν_T, Δt_ν = C_ν h²/((ν + ν_T,max) s) (``engine/physics/momentum.py``
``viscous_dt``, s the Cleary stiffness), against the acoustic limit
Δt_c = CFL h/(c_s + 1.3 U) that ``BackwardFacingStep.estimated_dt`` uses.

Carried to the paper's 160k and 360k at the same ν_T,max: the eddy viscosity of the mixing
length does not depend on dx (ℓ is a length of the geometry, and the strain of a resolved
shear layer is U over its width), as the two measured resolutions show; the Smagorinsky ν_T at
Δ = h falls like h² |S| and only gets further from its limit. The viscous share of the cost is
the factor by which Δt_ν, where it is the smaller, cuts the step below Δt_c.
Writes ``benchmarks/results/viscous_dt_share.{md,json}``; rows already in the JSON whose
folder is not in ``--runs`` are kept.
"""

from __future__ import annotations

import argparse
import glob
import json
import time
from pathlib import Path

import h5py
import numpy as np

from tisph.cases.bfs.cost import acoustic_dt, viscous_stiffness
from tisph.cases.bfs.scene import PRESETS, BackwardFacingStep
from tisph.engine.physics.momentum import viscous_dt

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
JSON = RESULTS / "viscous_dt_share.json"


def limits(p: dict, dx: float, nu: float, nu_t: float) -> tuple[float, float]:
    """(acoustic, viscous) limits of the run's scheme at ν + ν_T (``cases/bfs/cost.py``)."""
    return acoustic_dt(p, dx, 1.0), viscous_dt(p["dt_viscous"], p["h_ratio"] * dx, nu + nu_t,
                                               viscous_stiffness(p, dx))


def closure_of(p: dict) -> str:
    """The Table 1 closure of a run's parameters (``benchmarks/bfs_table1.py``'s names)."""
    from tisph.cases.base import upgrade_params

    c = upgrade_params(p)["closure"]
    return {"sps": "sps", "mixing_length": "ml", "k_epsilon": "ke"}.get(c, "none")


def row(run: Path) -> dict | None:
    s = json.loads((run / "summary.json").read_text()) if (run / "summary.json").exists() \
        else None
    if not s or not s.get("complete"):
        return None
    meta = json.loads((run / "scene.json").read_text())
    p = meta["params"]
    files = sorted(glob.glob(str(run / "snapshots" / "*.h5")))
    maxima = []
    for f in files[len(files) // 2:]:
        with h5py.File(f, "r") as h:
            fluid = h["kind"][()] == 0
            maxima.append(float(h["eddy_viscosity"][()][fluid].max())
                          if "eddy_viscosity" in h else 0.0)
    nu_t = float(np.median(maxima)) if maxima else 0.0
    nu = BackwardFacingStep(p).kinematic_viscosity()
    dt_c, dt_v = limits(p, meta["dx"], nu, nu_t)
    return {"run": run.name, "closure": closure_of(p), "particles": meta["particles"],
            "dx": meta["dx"], "dt_mean": s["sim_time"] / s["steps"],
            "dt_limited_by": s.get("dt_limited_by"), "nu_t_max": nu_t, "dt_acoustic": dt_c,
            "dt_viscous": dt_v, "params": p}


def carried(r: dict, preset: str) -> dict:
    p = dict(r["params"])
    sc = BackwardFacingStep(p)
    sc.set_resolution(None, preset)
    dx = sc.spacing()
    dt_c, dt_v = limits(sc.params, dx, sc.kinematic_viscosity(), r["nu_t_max"])
    return {"closure": r["closure"], "preset": preset, "particles": PRESETS[preset], "dx": dx,
            "nu_t_max": r["nu_t_max"], "dt_acoustic": dt_c, "dt_viscous": dt_v,
            "viscous_cost_factor": max(dt_c / dt_v, 1.0)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=Path, required=True)
    a = ap.parse_args()
    rows = [r for d in sorted(a.runs.iterdir()) if d.is_dir() and (r := row(d))]
    finest = {}
    for r in rows:  # carry each closure's finest measured row
        if r["closure"] not in finest or r["particles"] > finest[r["closure"]]["particles"]:
            finest[r["closure"]] = r
    ahead = [carried(r, pre) for r in finest.values() for pre in ("160k", "360k")]
    # rows (and their closures' carried figures) from run folders not in --runs are kept:
    # rows measured on other days, whose folders are gone
    old = json.loads(JSON.read_text()) if JSON.exists() else {"rows": [], "carried": []}
    names = {r["run"] for r in rows}
    kept = [r for r in old["rows"] if r["run"] not in names]
    rows = sorted(rows + kept, key=lambda r: r["run"])
    ahead += [c for c in old["carried"] if c["closure"] not in finest]
    ahead.sort(key=lambda c: (c["closure"], c["particles"]))
    lines = [f"`python benchmarks/viscous_dt_share.py --runs DIR` ({time.strftime('%Y-%m-%d')}"
             "; the rows of `benchmarks/results/bfs_table1.md`)", "",
             "Measured rows: the step the run took against the two limits at the row's "
             "largest eddy viscosity.", "",
             "| row | closure | N | dx | mean Δt taken | limit of the last step | "
             "ν_T,max (U H2) | Δt acoustic | Δt viscous at ν_T,max | Δt_ν/Δt_c |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['run']} | {r['closure']} | {r['particles']:,} | {r['dx']:.4f} | "
                     f"{r['dt_mean']:.3g} | {r['dt_limited_by']} | {r['nu_t_max']:.3g} | "
                     f"{r['dt_acoustic']:.3g} | {r['dt_viscous']:.3g} | "
                     f"{r['dt_viscous'] / r['dt_acoustic']:.1f} |")
    lines += ["", "Carried to the paper's finer N at each closure's measured ν_T,max "
              "(the finest row of that closure):", "",
              "| closure | N | dx | Δt acoustic | Δt viscous | cost factor of the viscous "
              "limit |", "|---|---|---|---|---|---|"]
    for c in ahead:
        lines.append(f"| {c['closure']} | {c['particles']:,} | {c['dx']:.4f} | "
                     f"{c['dt_acoustic']:.3g} | {c['dt_viscous']:.3g} | "
                     f"{c['viscous_cost_factor']:.2f} |")
    out = {"date": time.strftime("%Y-%m-%d"),
           "rows": [{k: v for k, v in r.items() if k != "params"} for r in rows],
           "carried": ahead}
    RESULTS.mkdir(parents=True, exist_ok=True)
    JSON.write_text(json.dumps(out, indent=1) + "\n")
    (RESULTS / "viscous_dt_share.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
