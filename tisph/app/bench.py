"""``python -m tisph bench accuracy [--scenes ...] [--quick] [--out DIR]``: what accuracy costs.

Each scene declares its ladder (``Scene.accuracy_ladder``): four or more resolutions and
variants that trade accuracy for time (kernel, h/dx, wall treatment, δ-SPH, f32/f64, SPS and
wall functions); by default every scene that declares one runs. For every run:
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


def scene_ladder(scene: str, quick: bool):
    """The scene's declared :class:`~tisph.cases.base.AccuracyLadder`; UserError if none."""
    from tisph.cases import get_scene

    lad = get_scene(scene).accuracy_ladder(quick)
    if lad is None:
        raise UserError(f"bench accuracy: scene {scene!r} has no accuracy ladder (a scene "
                        "declares one with its accuracy_ladder classmethod)")
    return lad


def ladder(scene: str, quick: bool) -> list[dict]:
    """Runs for one scene: the resolution ladder, then the variants at the second rung."""
    lad = scene_ladder(scene, quick)
    return [{**r, "metric": lad.metric} for r in lad.runs(scene)]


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
    metric = job["metric"]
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
                        label=f"{s} ({rs[0]['metric']})")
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
    p.add_argument("--scenes", default=None,
                   help="comma-separated (default: every scene with an accuracy ladder)")
    p.add_argument("--quick", action="store_true", help="small ladders, a few minutes")
    p.add_argument("--out", default="benchmarks/results/accuracy")
    a = p.parse_args(argv)
    from tisph.cases import scenes as all_scenes

    if a.scenes is None:
        names = [s for s, cls in all_scenes().items() if cls.accuracy_ladder(a.quick)]
    else:
        names = [s.strip() for s in a.scenes.split(",") if s.strip()]
    for s in names:
        if s not in all_scenes():
            raise UserError(f"bench accuracy: unknown scene {s!r}")
        scene_ladder(s, a.quick)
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
                 "particle_steps_per_second": 0.0, "metric": job["metric"],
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
