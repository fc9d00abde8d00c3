"""Long BFS at Re = 132,000 on a coarse resolution: hundreds of time units H2/U must stay
stable (no NaN, density in band, no particle through a wall, particle count conserved).

    python benchmarks/stability_long.py [--t-end 300] [--resolution 12]

Writes benchmarks/results/stability_long.json with the run's summary figures."""

import argparse
import json
import platform
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--t-end", type=float, default=300.0)
    ap.add_argument("--resolution", type=int, default=12)
    a = ap.parse_args()
    out = HERE / "runs" / f"bfs_long_r{a.resolution}"
    cmd = [sys.executable, "-m", "tisph", "bfs", "--resolution", str(a.resolution),
           "--t-end", str(a.t_end), "--out", str(out), "--force", "--quiet", "--no-movie",
           "--set", f"averaging_start={a.t_end / 3:g}", "--set", "batch_span=10",
           "--snapshot-every", str(a.t_end / 10)]
    t0 = time.time()
    p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    s = json.loads((out / "summary.json").read_text())
    res = {"command": " ".join(cmd[1:]), "machine": platform.platform(),
           "date": time.strftime("%Y-%m-%d %H:%M"), "exit_status": p.returncode,
           "complete": s.get("complete"), "sim_time": s["sim_time"], "steps": s["steps"],
           "particles": s["particles"], "wall_seconds": s["wall_seconds"],
           "density_variation": s.get("density_variation"),
           "reattachment_length": s.get("reattachment_length"),
           "reattachment_interval": s.get("reattachment_interval"),
           "mass_flux_balance": s.get("mass_flux_balance"),
           "instability": s.get("metrics", {}).get("instability"),
           "elapsed": time.time() - t0}
    print(json.dumps(res, indent=2))
    (HERE / "results").mkdir(exist_ok=True)
    (HERE / "results" / "stability_long.json").write_text(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()
