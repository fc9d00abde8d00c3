"""Cost of each pass and of each effect on/off: seconds per step for the BFS and a laminar
scene (Poiseuille), every variant in the same process.

    python benchmarks/effect_cost.py [--steps 300]

Shows that an effect turned off costs nothing: its pass disappears from the per-pass table
(the pass list is built from the scene's effects, so there is nothing left to time), or, for
a term fused into a neighbour pass (the Smagorinsky viscosity sums its velocity gradient in
the density pass), that pass gets cheaper.
Writes benchmarks/results/effect_cost.json and .md."""

import argparse
import json
import platform
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

VARIANTS = {
    "bfs": [{}, {"closure": "none"}, {"wall_function": False}, {"density_diffusion": False},
            {"closure": "none", "wall_function": False},
            {"closure": "none", "wall_function": False, "density_diffusion": False}],
    "poiseuille": [{}, {"density_diffusion": False}, {"viscosity": "none"},
                   {"viscosity": "cleary"}],
}


def measure(scene_name: str, sets: dict, steps: int) -> dict:
    from throughput import profiled_steps, timed_steps

    from tisph.cases import get_scene
    from tisph.engine.model import Model

    sc = get_scene(scene_name)(sets)
    model = Model(sc.build())
    wall = timed_steps(model, steps, warmup=30)
    return {"scene": scene_name, "set": sets, "N": model.state.n, "ms_per_step":
            1e3 * wall / steps, "psteps_per_s": model.state.n * steps / wall,
            "per_pass_ms": {k.strip(): 1e3 * v for k, v in
                            profiled_steps(model, max(50, steps // 3)).items()}}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args()
    from tisph.base import backend

    backend.init("cpu", "f32", a.threads)
    rows = []
    for scene, variants in VARIANTS.items():
        for v in variants:
            r = measure(scene, v, a.steps)
            rows.append(r)
            name = ",".join(f"{k}={x}" for k, x in v.items()) or "all on"
            print(f"{scene:11s} {name:55s} {r['ms_per_step']:7.3f} ms/step  "
                  + " ".join(f"{k}={x:.3f}" for k, x in r["per_pass_ms"].items()), flush=True)
    out = HERE / "results" / "effect_cost"
    out.parent.mkdir(parents=True, exist_ok=True)
    meta = {"command": " ".join(sys.argv), "machine": platform.platform(),
            "date": time.strftime("%Y-%m-%d %H:%M"), "threads": a.threads}
    out.with_suffix(".json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=2))
    passes = []
    for r in rows:
        for k in r["per_pass_ms"]:
            if k not in passes:
                passes.append(k)
    lines = [f"Command: `{meta['command']}`, {meta['machine']}, {meta['date']}", "",
             "ms per step (per pass timed with a sync after each; total without syncs)", "",
             "| scene | variant | N | total | " + " | ".join(passes) + " |",
             "|---|---|---|---|" + "---|" * len(passes)]
    for r in rows:
        name = ",".join(f"{k}={x}" for k, x in r["set"].items()) or "all on"
        cells = [f"{r['per_pass_ms'][p]:.3f}" if p in r["per_pass_ms"] else "—" for p in passes]
        lines.append(f"| {r['scene']} | {name} | {r['N']} | {r['ms_per_step']:.3f} | "
                     + " | ".join(cells) + " |")
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
