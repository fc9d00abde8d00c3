"""What rendering while simulating costs: the default BFS for a few time units with and
without the live renderer (movie frames, PNGs, Figure 6 panel), run one after the other.

    python benchmarks/render_cost.py [--t-end 6]

Writes benchmarks/results/render_cost.json."""

import argparse
import json
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent


def run(render: bool, t_end: float) -> dict:
    out = Path(tempfile.mkdtemp()) / "run"
    cmd = [sys.executable, "-m", "tisph", "bfs", "--t-end", str(t_end), "--out", str(out),
           "--quiet"] + ([] if render else ["--no-render"])
    subprocess.run(cmd, check=True, cwd=ROOT)
    s = json.loads((out / "summary.json").read_text())
    r = {"render": render, "wall_seconds": s["wall_seconds"], "steps": s["steps"],
         "particles": s["particles"]}
    if render and (out / "render.json").exists():
        r["render_stats"] = json.loads((out / "render.json").read_text())
    return r


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--t-end", type=float, default=6.0)
    a = ap.parse_args()
    off = run(False, a.t_end)
    on = run(True, a.t_end)
    extra = on["wall_seconds"] / off["wall_seconds"] - 1.0
    print(f"without rendering {off['wall_seconds']:.1f} s, with {on['wall_seconds']:.1f} s: "
          f"+{100 * extra:.1f} %")
    res = {"command": " ".join(sys.argv), "machine": platform.platform(),
           "date": time.strftime("%Y-%m-%d %H:%M"), "off": off, "on": on,
           "overhead_fraction": extra}
    out = HERE / "results" / "render_cost.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()
