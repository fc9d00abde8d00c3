"""Where the k–ε closure of the turbulent step gets its production: the mean of the particles'
own strain rate against the strain rate of the mean flow.

A RANS model's production is P = ν_T 2 S̄:S̄, with S̄ the strain rate of the *mean* velocity.
In a particle run the model sees each particle's instantaneous SPH strain rate instead, and

    ⟨2 S:S⟩ = 2 S̄:S̄ + ⟨2 S':S'⟩,

where S' is everything that is not the mean: the 2D eddies the run resolves and the particles'
own velocity noise. The second part makes production that the model's constants do not
expect, and a k–ε run fed so produces more k, more ν_T and a shorter bubble than the same
model on a grid. This script measures both parts from a finished ``bfs`` run with
``closure=k_epsilon`` (the ``ke`` rows of ``benchmarks/bfs_table1.py``):

    python benchmarks/k_epsilon_budget.py RUN [RUN ...]

Over the snapshots of each run's averaging window, the fluid particles are binned on a grid of
cells 2 dx wide. The time mean of u and v per cell gives S̄ by central differences, and the
time mean of each particle field per cell (``strain_rate_squared``, ``eddy_viscosity``, k, ε,
and ν_T 2S:S) the model's own budget. Boxes (in step heights h): the inflow channel's core
(−3 ≤ x ≤ −1, the middle half of the channel), the separated shear layer (the box of the
Table 1 script: 0.5 ≤ x ≤ 4, |y − h| ≤ 0.25) and the recovery region (10 ≤ x ≤ 14,
1 ≤ y ≤ 2). Writes ``benchmarks/results/k_epsilon_budget.{json,md}``.

The mean field's own sampling noise (a few hundred particle samples per cell) adds to 2 S̄:S̄,
so the fluctuation share ⟨2S':S'⟩/⟨2S:S⟩ read here is a lower bound.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

RESULTS = HERE / "results" / "k_epsilon_budget.json"
FIELDS = ("strain_rate_squared", "eddy_viscosity", "turbulent_kinetic_energy",
          "dissipation_rate")


def boxes(h: float) -> dict:
    """Boxes in H2 units (x0, x1, y0, y1): inflow core, shear layer, recovery."""
    mid, half = 0.5 * (1.0 + h), 0.25 * (1.0 - h)
    return {"inflow core": (-3 * h, -1 * h, mid - half, mid + half),
            "shear layer": (0.5 * h, 4 * h, 0.75 * h, 1.25 * h),
            "recovery": (10 * h, 14 * h, h, 2 * h)}


def budget(run: Path) -> dict:
    from tisph.cases.bfs.scene import BackwardFacingStep
    from tisph.engine.fields.state import FLUID
    from tisph.services.io.snapshots import list_snapshots, read_snapshot

    meta = json.loads((run / "scene.json").read_text())
    from tisph.cases.base import upgrade_params

    p = upgrade_params(meta["params"])
    if p["closure"] != "k_epsilon":
        raise SystemExit(f"{run}: not a closure=k_epsilon run")
    summary = json.loads((run / "summary.json").read_text())
    t0, t1 = summary["metrics"]["averaging_window"]
    h = BackwardFacingStep(p).h_step
    g = 2.0 * meta["dx"]
    bx = boxes(h)
    xlo = min(b[0] for b in bx.values()) - 2 * g
    xhi = max(b[1] for b in bx.values()) + 2 * g
    nx, ny = int(np.ceil((xhi - xlo) / g)), int(np.ceil(1.0 / g))
    acc = {k: np.zeros((nx, ny)) for k in ("u", "v", "n", "production", *FIELDS)}
    used = 0
    for path in list_snapshots(run):
        a, attrs = read_snapshot(path)
        if not t0 <= attrs["time"] <= t1:
            continue
        x = a["x"]
        sel = (a["kind"] == FLUID) & (x[:, 0] >= xlo) & (x[:, 0] < xhi)
        i = ((x[sel, 0] - xlo) / g).astype(int)
        j = np.clip((x[sel, 1] / g).astype(int), 0, ny - 1)
        vals = {"u": a["v"][sel, 0], "v": a["v"][sel, 1], "n": np.ones(sel.sum()),
                "production": a["eddy_viscosity"][sel] * a["strain_rate_squared"][sel],
                **{k: a[k][sel] for k in FIELDS}}
        for k, val in vals.items():
            np.add.at(acc[k], (i, j), val)
        used += 1
    if not used:
        raise SystemExit(f"{run}: no snapshot inside the averaging window {t0}–{t1}")
    n = acc["n"]
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = {k: acc[k] / n for k in acc if k != "n"}
    ux, uy = np.gradient(mean["u"], g, g)
    vx, vy = np.gradient(mean["v"], g, g)
    s2_mean_flow = 2.0 * (ux ** 2 + vy ** 2 + 0.5 * (uy + vx) ** 2)
    xc = xlo + (np.arange(nx) + 0.5) * g
    yc = (np.arange(ny) + 0.5) * g
    X, Y = np.meshgrid(xc, yc, indexing="ij")
    out = {}
    for name, (x0, x1, y0, y1) in bx.items():
        m = (X >= x0) & (X <= x1) & (Y >= y0) & (Y <= y1) & (n > 0) & np.isfinite(s2_mean_flow)
        w = n[m]
        avg = {k: float(np.average(v[m], weights=w)) for k, v in mean.items()}
        s2m = float(np.average(s2_mean_flow[m], weights=w))
        out[name] = {"strain2_particles": avg["strain_rate_squared"],
                     "strain2_mean_flow": s2m,
                     "fluctuation_share": 1.0 - s2m / avg["strain_rate_squared"],
                     "production_particles": avg["production"],
                     "production_mean_flow": avg["eddy_viscosity"] * s2m,
                     "dissipation": avg["dissipation_rate"],
                     "k": avg["turbulent_kinetic_energy"], "nu_t": avg["eddy_viscosity"],
                     "cells": int(m.sum()), "samples": int(w.sum())}
    return {"run": run.name, "particles": summary["particles"], "resolution": p["resolution"],
            "window": [t0, t1], "snapshots": used, "boxes": out}


def markdown(rows: list[dict], stamp: str) -> str:
    lines = [f"`python benchmarks/k_epsilon_budget.py RUN ...` ({stamp}): the k–ε rows of "
             "Table 1. ⟨2S:S⟩: the mean of the particles' SPH strain rate, which the model's "
             "production uses; 2S̄:S̄: the strain rate of the mean flow, which a RANS "
             "production uses; share: ⟨2S':S'⟩/⟨2S:S⟩, the part from what is not the mean "
             "(a lower bound). P: ν_T 2S:S as run, and ν̄_T 2S̄:S̄; ε: the model's "
             "dissipation (units of U and H2).", "",
             "| run | particles | box | ⟨2S:S⟩ | 2S̄:S̄ | share | P (run) | ν̄_T 2S̄:S̄ | ε "
             "| k | ν_T |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        for name, b in r["boxes"].items():
            lines.append(
                f"| {r['run']} | {r['particles']:,} | {name} | {b['strain2_particles']:.3g} "
                f"| {b['strain2_mean_flow']:.3g} | {100 * b['fluctuation_share']:.0f} % "
                f"| {b['production_particles']:.3g} | {b['production_mean_flow']:.3g} "
                f"| {b['dissipation']:.3g} | {b['k']:.3g} | {b['nu_t']:.3g} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", type=Path, nargs="+", help="finished bfs closure=k_epsilon run folders")
    a = ap.parse_args(argv)
    rows = [budget(r) for r in a.runs]
    stamp = time.strftime("%Y-%m-%d %H:%M")
    RESULTS.write_text(json.dumps({"date": stamp, "rows": rows}, indent=1))
    RESULTS.with_suffix(".md").write_text(markdown(rows, stamp))
    print(RESULTS.with_suffix(".md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
