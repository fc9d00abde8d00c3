"""``python -m tisph bench accuracy [--scenes ...] [--quick] [--out DIR]``: what accuracy costs.

Resolution ladders (four or more resolutions per scene) and variants that trade accuracy for
time (kernel, h/dx, wall treatment, δ-SPH, f32/f64, SPS and wall functions). For every run:
particles, steps, wall seconds, particle-steps/s and the error against the scene's reference
(analytic; Ghia et al.; for the BFS its reference reattachment length, ``Scene.reference_error``).
Writes ``accuracy.csv``, ``accuracy.md`` (with the observed order of convergence per scene) and
``accuracy.png`` (error against wall time, log–log, Pareto front marked).
"""

import csv
import json
import math
import time
from pathlib import Path

from tisph.base.errors import InstabilityError, UserError

# scene -> the metric its ladder reports as the error (Scene.reference_error computes it)
METRIC = {
    "poiseuille": "l2_error",
    "couette": "l2_error",
    "taylor-green": "decay_rate_error",
    "cavity": "max_centreline_error",
    "bfs": "reattachment_error",
}


def ladder(scene: str, quick: bool) -> list[dict]:
    """Runs for one scene: the resolution ladder, then the variants at the second rung."""
    if scene == "poiseuille":
        res = [8, 12, 16, 24] if quick else [10, 20, 30, 40, 60]
        t_end = 0.5 if quick else 1.0
        var = [{"kernel": "cubic", "h_ratio": 1.2}, {"h_ratio": 1.6}, {"wall": "repulsive"},
               {"density_diffusion": False}, {"viscosity": "cleary"}, {"precision": "f64"},
               {"integrator": "verlet"}]
    elif scene == "couette":
        res = [8, 12, 16, 24] if quick else [10, 20, 30, 40]
        t_end = 0.5 if quick else 1.0
        var = [{"wall": "repulsive"}]
    elif scene == "taylor-green":
        res = [16, 24, 32, 48] if quick else [25, 50, 75, 100]
        t_end = 0.3 if quick else 1.0
        var = [{"kernel": "cubic", "h_ratio": 1.2}, {"density_diffusion": False},
               {"precision": "f64"}, {"integrator": "verlet"}]
    elif scene == "cavity":
        res = [12, 16, 20, 24] if quick else [20, 30, 40, 60]
        t_end = 2.0 if quick else 20.0
        var = [{"wall": "repulsive"}]
    elif scene == "bfs":
        res = [9, 12, 15, 18] if quick else [12, 18, 24, 30]
        t_end = 4.0 if quick else 30.0
        var = [{"sps": False, "wall_function": False}, {"sps": False},
               {"wall_function": False}, {"wall": "repulsive"}, {"cs": 0.12}]
    else:
        raise UserError(f"bench accuracy: no ladder for scene {scene!r}")
    # the step averages over the second half of a ladder run (too short for its own check)
    base = {"averaging_start": t_end / 2} if scene == "bfs" else {}
    runs = [{"scene": scene, "resolution": r, "t_end": t_end, "variant": "base",
             "set": dict(base)} for r in res]
    for v in var:
        sets = dict(v)
        prec = sets.pop("precision", None)
        name = ",".join(f"{k}={v[k]}" for k in v)
        runs.append({"scene": scene, "resolution": res[1], "t_end": t_end, "variant": name,
                     "set": {**base, **sets}, "precision": prec})
    return runs


def run_one(job: dict) -> dict:
    """One ladder run in memory (:func:`tisph.app.runner.run_sequence` without an output folder,
    the instability watch on), on the running backend's arch and threads; its row."""
    from tisph.app.runner import RunOptions, make_scene, run_sequence
    from tisph.base import backend

    cur = backend.current()
    sets = dict(job["set"])
    sets["resolution"] = job["resolution"]
    opts = RunOptions(arch=cur["arch"] if cur else "cpu",
                      precision=job.get("precision") or "f32",
                      threads=cur["threads"] if cur else None, t_end=job["t_end"], sets=sets,
                      render=False, progress=False)
    scene, t_end = make_scene(job["scene"], opts)
    t0 = time.perf_counter()
    r = run_sequence(scene, t_end, opts)
    wall = time.perf_counter() - t0
    sim, model = r.sim, r.sim.model
    metric = METRIC[job["scene"]]
    err = scene.reference_error(metric, r.metrics)
    return {"scene": job["scene"], "variant": job["variant"], "resolution": job["resolution"],
            "precision": job.get("precision") or "f32", "particles": model.state.n,
            "dx": model.dx, "steps": sim.iteration, "t_end": job["t_end"],
            "wall_seconds": wall, "sim_seconds": sim.wall_seconds,
            "particle_steps_per_second": sim.particle_steps_per_second,
            "metric": metric, "error": err, "status": "ok"}


def observed_order(rows: list[dict]) -> float | None:
    """Least-squares slope of log(error) against log(dx) over the base ladder."""
    import numpy as np

    pts = [(r["dx"], r["error"]) for r in rows
           if r["variant"] == "base" and r["error"] > 0 and math.isfinite(r["error"])]
    if len(pts) < 3:
        return None
    x, y = np.log([p[0] for p in pts]), np.log([p[1] for p in pts])
    return float(np.polyfit(x, y, 1)[0])


def pareto(rows: list[dict]) -> set[int]:
    """Indices of runs no other run of the same scene beats in both wall time and error."""
    front = set()
    for i, a in enumerate(rows):
        if not math.isfinite(a["error"]):
            continue
        dominated = any(b["scene"] == a["scene"] and b["wall_seconds"] <= a["wall_seconds"]
                        and b["error"] <= a["error"] and (b["wall_seconds"] < a["wall_seconds"]
                                                          or b["error"] < a["error"])
                        for b in rows if math.isfinite(b["error"]))
        if not dominated:
            front.add(i)
    return front


def write_outputs(out: Path, rows: list[dict], command: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from tisph.services.io.atomic import atomic_path, write_json, write_text

    front = pareto(rows)
    for i, r in enumerate(rows):
        r["pareto"] = i in front
    keys = list(rows[0].keys())
    with atomic_path(out / "accuracy.csv") as tmp:
        with open(tmp, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=keys)
            w.writeheader()
            w.writerows(rows)
    scenes = sorted({r["scene"] for r in rows})
    orders = {s: observed_order([r for r in rows if r["scene"] == s]) for s in scenes}
    lines = [f"Command: `{command}`", "",
             "| scene | variant | res | prec | N | steps | wall s | M p-steps/s | metric | "
             "error | Pareto |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['scene']} | {r['variant']} | {r['resolution']} | {r['precision']} | "
                     f"{r['particles']} | {r['steps']} | {r['wall_seconds']:.1f} | "
                     f"{r['particle_steps_per_second'] / 1e6:.2f} | {r['metric']} | "
                     f"{r['error']:.4g} | {'*' if r['pareto'] else ''} |")
    lines += ["", "Observed order of convergence (slope of log error vs log dx, base ladder):",
              ""] + [f"- {s}: {orders[s]:.2f}" if orders[s] is not None else f"- {s}: n/a"
                     for s in scenes]
    write_text(out / "accuracy.md", "\n".join(lines) + "\n")
    write_json(out / "accuracy.json", {"command": command, "orders": orders, "rows": rows})
    fig, ax = plt.subplots(figsize=(7, 5))
    for s in scenes:
        rs = [r for r in rows if r["scene"] == s and r["error"] > 0 and
              math.isfinite(r["error"])]
        if not rs:
            continue
        pts = ax.loglog([r["wall_seconds"] for r in rs], [r["error"] for r in rs], "o",
                        label=f"{s} ({METRIC[s]})")
        fr = sorted([r for r in rs if r["pareto"]], key=lambda r: r["wall_seconds"])
        ax.loglog([r["wall_seconds"] for r in fr], [r["error"] for r in fr], "-",
                  color=pts[0].get_color(), lw=1.5)
    ax.set_xlabel("wall time [s]")
    ax.set_ylabel("error against reference")
    ax.set_title("accuracy against cost (lines: Pareto front)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    with atomic_path(out / "accuracy.png") as tmp:
        fig.savefig(tmp, dpi=110, format="png", bbox_inches="tight")
    plt.close(fig)


def bench_main(argv: list[str]) -> int:
    import sys

    from tisph.app.cliparse import Parser

    p = Parser(prog="tisph bench", description="Benchmarks.")
    p.add_argument("what", choices=["accuracy"])
    p.add_argument("--scenes", default="poiseuille,taylor-green,cavity,bfs")
    p.add_argument("--quick", action="store_true", help="small ladders, a few minutes")
    p.add_argument("--out", default="benchmarks/results/accuracy")
    a = p.parse_args(argv)
    from tisph.cases import scenes as all_scenes

    names = [s.strip() for s in a.scenes.split(",") if s.strip()]
    for s in names:
        if s not in all_scenes():
            raise UserError(f"bench accuracy: unknown scene {s!r}")
        if s not in METRIC:
            raise UserError(f"bench accuracy: scene {s!r} has no accuracy ladder")
    out = Path(a.out)
    jobs = [j for s in names for j in ladder(s, a.quick)]
    rows = []
    for job in sorted(jobs, key=lambda j: j.get("precision") or "f32"):
        try:
            r = run_one(job)
        except UserError as exc:  # e.g. a scene not built in this version
            print(f"skip {job['scene']} {job['variant']}: {exc}", file=sys.stderr)
            continue
        except InstabilityError as exc:  # a variant that does not hold is a result too
            print(f"unstable {job['scene']} {job['variant']}: {exc}", file=sys.stderr)
            r = {"scene": job["scene"], "variant": job["variant"],
                 "resolution": job["resolution"], "precision": job.get("precision") or "f32",
                 "particles": 0, "dx": float("nan"), "steps": 0, "t_end": job["t_end"],
                 "wall_seconds": float("nan"), "sim_seconds": float("nan"),
                 "particle_steps_per_second": 0.0, "metric": METRIC[job["scene"]],
                 "error": float("nan"), "status": "unstable"}
        rows.append(r)
        print(f"{r['scene']:13s} {r['variant']:32s} res={r['resolution']:<4d} "
              f"N={r['particles']:<7d} {r['wall_seconds']:7.1f} s  {r['metric']}="
              f"{r['error']:.4g}", flush=True)
    if not rows:
        raise UserError("bench accuracy: no run completed")
    write_outputs(out, rows, "python -m tisph bench " + " ".join(argv))
    print(json.dumps({"out": str(out), "runs": len(rows)}))
    return 0
