"""Long BFS at Re = 132,000 on a coarse resolution: hundreds of time units H2/U must stay
stable (no NaN, density in band, no particle through a wall, particle count conserved).

    python benchmarks/stability_long.py [--t-end 300] [--resolution 30] [--threads 2]
        [--runs DIR]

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
    ap.add_argument("--resolution", type=int, default=30, help="30: the default BFS")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--runs", type=Path, default=HERE / "runs",
                    help="folder for the run's output (keep it outside the repository)")
    a = ap.parse_args()
    out = a.runs / f"bfs_long_r{a.resolution}"
    cmd = [sys.executable, "-m", "tisph", "bfs", "--resolution", str(a.resolution),
           "--t-end", str(a.t_end), "--out", str(out), "--force", "--quiet", "--no-render",
           "--set", f"averaging_start={a.t_end / 3:g}", "--set", "batch_span=10",
           "--set", "initial_state=rest",  # from rest: the whole run, transient included
           "--snapshot-every", str(a.t_end / 10)]
    if a.threads:
        cmd += ["--threads", str(a.threads)]
    t0 = time.time()
    p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    s = json.loads((out / "summary.json").read_text())
    m = s.get("metrics") or {}
    res = {"command": "python " + " ".join(cmd[1:]).replace(str(out), "RUN"),
           "machine": platform.platform(), "cpu": s.get("machine", {}).get("cpu"),
           "date": time.strftime("%Y-%m-%d %H:%M"), "exit_status": p.returncode,
           "complete": s.get("complete"), "sim_time": s["sim_time"], "steps": s["steps"],
           "particles": s["particles"], "wall_seconds": s["wall_seconds"],
           "particle_steps_per_second_steady": s.get("particle_steps_per_second_steady"),
           "density_variation": m.get("density_variation"),
           "reattachment_length": m.get("reattachment_length"),
           "reattachment_interval": m.get("reattachment_interval"),
           "mass_flux_balance": m.get("mass_flux_balance"),
           "instability": s.get("instability"),
           "elapsed": time.time() - t0}
    print(json.dumps(res, indent=2))
    (HERE / "results").mkdir(exist_ok=True)
    (HERE / "results" / "stability_long.json").write_text(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()
