"""Mean reattachment length of a finished BFS run over a chosen averaging window, from the
batch means saved in its ``mean_field.h5`` (so runs of different lengths can be compared
over the same window).

    python benchmarks/bfs_window.py RUN_DIR [RUN_DIR ...] --from 16 --to 25 [--merge 2]

For each run: the batches whose start lies in [from, to) are averaged (they span equal times),
x_R/h is taken from that average (Ting et al. 2006 Sec. 6: the zero of mean u along the first
grid row above the lower wall), and the 95 % interval from the batches' own x_R/h with their
serial correlation, as a run reports it, with the window's stationarity test on them (a trend,
and first half against second half; ``services/analysis/stats.py``).
"""

import argparse
import sys
from pathlib import Path

import h5py
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tisph.cases import get_scene  # noqa: E402
from tisph.cases.base import upgrade_params  # noqa: E402
from tisph.cases.bfs.reattachment import mean_reattachment_length  # noqa: E402
from tisph.services.analysis.stats import (  # noqa: E402
    correlated_mean_interval,
    stationarity,
)
from tisph.services.io.jsonfile import load_json  # noqa: E402


def window_reattachment(run_dir: Path, t_from: float, t_to: float, merge: int = 1) -> dict:
    meta = load_json(run_dir / "scene.json")
    scene = get_scene(meta["scene"])(upgrade_params(meta["params"]))
    h = scene.h_step
    with h5py.File(run_dir / "mean_field.h5", "r") as f:
        xs, ys = f["xs"][()], f["ys"][()]
        t0s = f["batch_t0"][()]
        names = sorted(k for k in f.keys() if k.startswith("batch_") and k.endswith("_u"))
        us, fl = [], []
        for i, k in enumerate(names):
            if t_from - 1e-9 <= t0s[i] < t_to - 1e-9:
                us.append(f[k][()])
                fl.append(f[k.replace("_u", "_fluid")][()].astype(bool))
    if len(us) < 3:
        raise SystemExit(f"{run_dir}: only {len(us)} batches start in [{t_from}, {t_to})")
    fluid = np.logical_and.reduce(fl)
    u = np.mean(us, axis=0)
    xr = mean_reattachment_length(xs, ys, u, fluid, h)
    # batches merged ``merge`` at a time (longer batches are less correlated with each other)
    groups = [(np.mean(us[k:k + merge], axis=0), np.logical_and.reduce(fl[k:k + merge]))
              for k in range(0, len(us) - merge + 1, merge)]
    vals = np.array([mean_reattachment_length(xs, ys, b, m, h) for b, m in groups])
    vals = vals[np.isfinite(vals)]
    ci = correlated_mean_interval(vals)  # the interval the run itself reports
    return {"run": run_dir.name, "window": [t_from, t_to], "batches": len(us),
            "merged_batches": len(vals), "lag1_autocorrelation": ci["lag1"],
            "reattachment_length": float(xr), "interval": float(ci["half_width"]),
            "stationarity": stationarity(vals)}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--from", dest="t_from", type=float, required=True)
    p.add_argument("--to", dest="t_to", type=float, required=True)
    p.add_argument("--merge", type=int, default=1,
                   help="merge this many consecutive batches for the interval")
    a = p.parse_args()
    for r in a.runs:
        w = window_reattachment(r, a.t_from, a.t_to, a.merge)
        print(f"{w['run']}: x_R/h = {w['reattachment_length']:.3f} ± {w['interval']:.3f} "
              f"over t {a.t_from:g}-{a.t_to:g} ({w['batches']} batches, "
              f"{w['merged_batches']} after merging {a.merge}; lag-1 correlation of the batch "
              f"values {w['lag1_autocorrelation']:.2f}); {_verdict(w['stationarity'])}")


def _verdict(st: dict) -> str:
    """The window's stationarity test (``services/analysis/stats.stationarity``) in words."""
    if st["stationary"] is None:
        return "stationarity not judged: " + st["reason"]
    word = "stationary" if st["stationary"] else "NOT stationary"
    return f"{word} (trend p = {st['trend_p']:.3f}, halves p = {st['halves_p']:.3f})"


if __name__ == "__main__":
    main()
