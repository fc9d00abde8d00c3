"""Where does the shear-layer mixing of a BFS run come from? For each run directory, from its
saved mean field (``mean_field.h5``) and its last snapshots:

- the resolved Reynolds shear stress, max of −<u'v'>/U² across the shear layer at x/h = 1, 2, 4;
- the modelled (Smagorinsky) shear stress estimated from the mean field, (C_S Δ)² (∂U/∂y)²;
- the particles' eddy viscosity ν_T in the shear layer (1 < x/h < 3, |y − h| < 0.3 h), and its
  ratio to the mean-field estimate (C_S Δ)² |∂U/∂y| (a ratio ≫ 1 would mean particle-scale
  noise inflates ν_T).

    python benchmarks/bfs_diagnostics.py RUN_DIR [RUN_DIR ...] [--out FILE.md]
"""

import argparse
import json
import os
import sys
from pathlib import Path

import h5py
import numpy as np


def filter_width(params: dict, h_step: float) -> float:
    if params.get("filter_length", 0.0) > 0:
        return params["filter_length"] * h_step
    return params["filter_width"] * params["h_ratio"] / params["resolution"]


def diagnose(run: Path) -> dict:
    from tisph.cases.base import upgrade_params

    params = upgrade_params(json.loads((run / "scene.json").read_text())["params"])
    summary = json.loads((run / "summary.json").read_text())
    hs = (params["expansion_ratio"] - 1.0) / params["expansion_ratio"]
    cs = params["cs"] if params["closure"] == "sps" else 0.0  # no SPS: nothing is modelled
    delta = filter_width(params, hs)
    with h5py.File(run / "mean_field.h5", "r") as f:
        xs, ys = f["xs"][:], f["ys"][:]
        u, uv, fl = f["u_mean"][:], f["uv"][:], f["fluid"][:] > 0
    dudy = np.gradient(u, ys, axis=0)
    inner = (ys > 0.03) & (ys < 0.97)
    resolved, modelled = [], []
    for xh in (1, 2, 4):
        j = int(np.argmin(abs(xs - xh * hs)))
        ok = fl[:, j] & inner
        resolved.append(float(np.max(np.where(ok, -uv[:, j], 0.0))))
        modelled.append(float(np.max(np.where(ok, (cs * delta * dudy[:, j]) ** 2, 0.0))))
    jx = (xs > hs) & (xs < 3 * hs)
    iy = abs(ys - hs) < 0.3 * hs
    estimate = float(np.mean((cs * delta) ** 2 * abs(dudy[np.ix_(iy, jx)])))
    snaps = sorted(os.listdir(run / "snapshots"))[-3:]
    nus = []
    for sn in snaps:
        with h5py.File(run / "snapshots" / sn, "r") as f:
            x, kind = f["x"][:], f["kind"][:]
            if "eddy_viscosity" not in f:
                continue
            nu = f["eddy_viscosity"][:]
        sel = (kind == 0) & (x[:, 0] > hs) & (x[:, 0] < 3 * hs) & (abs(x[:, 1] - hs) < 0.3 * hs)
        nus.append(float(nu[sel].mean()))
    nu_t = float(np.mean(nus)) if nus else float("nan")
    return {"run": str(run), "particles": summary["particles"],
            "reattachment_length": summary["metrics"].get("reattachment_length"),
            "delta": delta, "h_ratio": params["h_ratio"], "resolution": params["resolution"],
            "wall_function": params["wall_function"],
            "resolved_uv": resolved, "modelled_uv": modelled, "nu_t_particles": nu_t,
            "nu_t_mean_field": estimate, "nu_t_ratio": nu_t / estimate if estimate else None}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--out", default=None)
    a = ap.parse_args()
    lines = ["| run | N | res | h/dx | Δ | WF | x_R/h | resolved −u'v' (x/h 1, 2, 4) | "
             "modelled (x/h 1, 2, 4) | ν_T particles | ν_T / mean-field estimate |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in a.runs:
        d = diagnose(Path(r))
        lines.append(f"| {Path(r).name} | {d['particles']} | {d['resolution']} | "
                     f"{d['h_ratio']} | {d['delta']:.4f} | {'on' if d['wall_function'] else 'off'}"
                     f" | {d['reattachment_length']:.2f} | "
                     + ", ".join(f"{v:.4f}" for v in d["resolved_uv"]) + " | "
                     + ", ".join(f"{v:.4f}" for v in d["modelled_uv"]) + " | "
                     f"{d['nu_t_particles']:.2e} | "
                     + ("–" if d["nu_t_ratio"] is None else f"{d['nu_t_ratio']:.2f}") + " |")
    text = (f"Command: `python benchmarks/bfs_diagnostics.py {' '.join(a.runs)}`\n\n"
            + "\n".join(lines) + "\n")
    print(text)
    if a.out:
        Path(a.out).write_text(text)


if __name__ == "__main__":
    sys.exit(main())
