"""Start-up of a run, cold and warm: what a user waits for before the first step, set apart
from the steady stepping that follows it.

    python benchmarks/startup.py                   # bfs, taylor-green, poiseuille; 1 thread
    python benchmarks/startup.py --scenes cavity --threads 2 --repeats 3
    python benchmarks/startup.py --baseline /path/to/an/older/tree   # both, in turn

Each run is a fresh process, ``python -m tisph SCENE --arch cpu --max-steps N --no-render
--quiet``, so every figure includes the interpreter, the imports, the scene's set-up and the
JIT compile of every kernel the step uses. The compiled kernels go to Taichi's offline cache
(``TI_OFFLINE_CACHE_FILE_PATH``): the first run against an empty cache is the *cold* start
(what a fresh clone pays once), the runs after it the *warm* start (every later run). A
separate child times the parts: ``import taichi``, ``import tisph`` (with its scenes),
``ti.init``. From each run's ``summary.json``: ``startup_seconds`` (process start to the end of
the first step), ``particle_steps_per_second_steady`` (the steps after it). Writes
``benchmarks/results/startup.{md,json}``. With ``--baseline TREE`` every scene runs from that
source tree too (``PYTHONPATH=TREE``, cwd TREE), interleaved with this one, and the table gives
this tree's start-up over the baseline's: machines are shared and noisy, so compare within one
run of the script.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"

PARTS = """
import time
t0 = time.perf_counter()
import taichi as ti
t1 = time.perf_counter()
import tisph.cases
t2 = time.perf_counter()
from tisph.base import backend
backend.init("cpu", "f32")
t3 = time.perf_counter()
print(f"{t1 - t0:.3f} {t2 - t1:.3f} {t3 - t2:.3f}")
"""


def one_run(scene: str, cache: Path, out: Path, threads: int, steps: int,
            tree: Path = ROOT) -> dict:
    env = dict(os.environ, TI_OFFLINE_CACHE_FILE_PATH=str(cache), PYTHONPATH=str(tree))
    cmd = [sys.executable, "-m", "tisph", scene, "--arch", "cpu", "--threads", str(threads),
           "--max-steps", str(steps), "--no-render", "--quiet", "--force", "--out", str(out)]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({r.returncode}): "
                         f"{r.stderr.strip().splitlines()[-1:]}")
    s = json.loads((out / "summary.json").read_text())
    return {"process_seconds": wall, "startup_seconds": s["startup_seconds"],
            "step_seconds": s["step_seconds"], "steps": s["steps"],
            "particles": s["particles"],
            "particle_steps_per_second_steady": s["particle_steps_per_second_steady"]}


def parts(cache: Path, tree: Path = ROOT) -> dict:
    env = dict(os.environ, TI_OFFLINE_CACHE_FILE_PATH=str(cache), PYTHONPATH=str(tree))
    r = subprocess.run([sys.executable, "-c", PARTS], cwd=tree, env=env, capture_output=True,
                       text=True, check=True)
    a, b, c = (float(x) for x in r.stdout.split()[-3:])
    return {"import_taichi": a, "import_tisph": b, "ti_init": c}


def measure(scene: str, threads: int, steps: int, repeats: int, tree: Path = ROOT) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        cache = Path(tmp) / "ticache"
        cold = one_run(scene, cache, Path(tmp) / "cold", threads, steps, tree)
        files = [f for f in cache.rglob("*") if f.is_file()]
        cold["cache_files"] = len(files)
        cold["cache_mb"] = sum(f.stat().st_size for f in files) / 1e6
        warm = [one_run(scene, cache, Path(tmp) / f"warm{i}", threads, steps, tree)
                for i in range(repeats)]
        split = parts(cache, tree)
    med = {k: statistics.median(w[k] for w in warm)
           for k in ("process_seconds", "startup_seconds", "particle_steps_per_second_steady")}
    return {"scene": scene, "tree": "this" if tree == ROOT else "baseline", "cold": cold,
            "warm": warm, "warm_median": med, "parts_warm": split,
            "warm_over_cold_startup": med["startup_seconds"] / cold["startup_seconds"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenes", nargs="+", default=["bfs", "taylor-green", "poiseuille"])
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=2, help="warm runs after the cold one")
    ap.add_argument("--baseline", type=Path, help="an older source tree to measure in turn")
    a = ap.parse_args()
    rows, base = [], {}
    for sc in a.scenes:
        if a.baseline is not None:
            base[sc] = measure(sc, a.threads, a.steps, a.repeats, a.baseline.resolve())
        rows.append(measure(sc, a.threads, a.steps, a.repeats))
    from tisph.app.run_record import machine

    record = {"date": time.strftime("%Y-%m-%d %H:%M"), "machine": platform.machine(),
              "cpu": machine()["cpu"], "python": platform.python_version(),
              "threads": a.threads, "steps": a.steps,
              "repeats": a.repeats, "scenes": rows,
              "baseline": {"tree": str(a.baseline), "scenes": list(base.values())}
              if base else None}
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "startup.json").write_text(json.dumps(record, indent=1) + "\n")
    lines = [f"`python benchmarks/startup.py --scenes {' '.join(a.scenes)} --threads "
             f"{a.threads} --steps {a.steps} --repeats {a.repeats}` ({record['date']}, "
             f"{record['machine']} CPU {record['cpu']}, Python {record['python']}, f32, "
             f"{a.threads} thread)",
             "", "| scene | particles | run | process s | start-up s (to the end of step 1) | "
             "steady ms/step | particle-steps/s, steady |", "|---|---|---|---|---|---|---|"]
    for row in [r for sc in a.scenes for r in ([base[sc]] if sc in base else []) +
                [next(x for x in rows if x["scene"] == sc)]]:
        runs = [("cold", row["cold"])] + [(f"warm {i + 1}", w)
                                          for i, w in enumerate(row["warm"])]
        for name, r in runs:
            label = f"{row['scene']}" + (" (baseline)" if row["tree"] == "baseline" else "")
            lines.append(f"| {label} | {r['particles']:,} | {name} | "
                         f"{r['process_seconds']:.1f} | {r['startup_seconds']:.1f} | "
                         f"{r['step_seconds'] * 1e3:.2f} | "
                         f"{r['particle_steps_per_second_steady']:.3g} |")
    lines += ["", "| scene | warm start-up / cold | kernel cache after the cold run | "
              "warm: `import taichi` s | `import tisph.cases` s | `ti.init` s |",
              "|---|---|---|---|---|---|"]
    for row in rows:
        p, c = row["parts_warm"], row["cold"]
        lines.append(f"| {row['scene']} | {row['warm_over_cold_startup']:.2f} | "
                     f"{c['cache_files']} files, {c['cache_mb']:.1f} MB | "
                     f"{p['import_taichi']:.2f} | {p['import_tisph']:.2f} | "
                     f"{p['ti_init']:.2f} |")
    if base:
        ratios = []
        for r in rows:
            b = base[r["scene"]]
            cold = r["cold"]["startup_seconds"] / b["cold"]["startup_seconds"]
            warm = r["warm_median"]["startup_seconds"] / b["warm_median"]["startup_seconds"]
            ratios.append(f"{r['scene']} cold {cold:.2f}, warm {warm:.2f}")
        lines += ["", "This tree's start-up (to the end of step 1) over the baseline's: "
                  + "; ".join(ratios) + "."]
    lines += ["", "Cold: an empty Taichi kernel cache (a fresh clone's first run); warm: the "
              "same cache afterwards. What the parts leave of the start-up is the scene's "
              "set-up (lattice fill, neighbour grid, first outputs) and loading or compiling "
              "the kernels."]
    (RESULTS / "startup.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
