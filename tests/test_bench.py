"""`bench accuracy --quick` writes its CSV, Markdown table and plot with the expected rows;
the GPU check's CPU path runs."""

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import cv2

from tisph.app.bench import bench_main, ladder, pareto

ROOT = Path(__file__).resolve().parents[1]


def test_ladders_have_four_resolutions_and_variants():
    for scene in ("poiseuille", "taylor-green", "cavity", "bfs"):
        runs = ladder(scene, quick=True)
        base = [r for r in runs if r["variant"] == "base"]
        assert len(base) >= 4 and len({r["resolution"] for r in base}) == len(base)
        assert len(runs) > len(base)


def test_pareto_front():
    rows = [{"scene": "a", "wall_seconds": 1, "error": 0.5},
            {"scene": "a", "wall_seconds": 2, "error": 0.1},
            {"scene": "a", "wall_seconds": 3, "error": 0.2},  # dominated by the second
            {"scene": "a", "wall_seconds": 0.5, "error": 0.9}]
    assert pareto(rows) == {0, 1, 3}


def test_quick_accuracy_bench_writes_outputs(tmp_path):
    """``tisph bench accuracy --quick`` on the start-up Couette flow (the cheapest ladder: four
    rungs and one variant) writes one CSV/table row per ladder run, a plot, and the observed
    order of the base ladder. Couette's error against the analytic series falls with dx
    (measured 6.2e-3 → 2.3e-3 from 8 to 24 across, order 0.92): the finest rung must beat the
    coarsest, and the order must exceed 0.5, half the first order a wall-bounded SPH scheme
    gives, which a ladder that did not converge (order ≈ 0) cannot reach."""
    out = tmp_path / "acc"
    assert bench_main(["accuracy", "--scenes", "couette", "--quick", "--out",
                       str(out)]) == 0
    rows = list(csv.DictReader(open(out / "accuracy.csv")))
    want = ladder("couette", quick=True)
    assert len(rows) == len(want)
    assert {r["variant"] for r in rows} == {w["variant"] for w in want}
    base = sorted((float(r["dx"]), float(r["error"])) for r in rows if r["variant"] == "base")
    assert base[0][1] < base[-1][1]  # finest grid is the most accurate
    assert all(float(r["particle_steps_per_second"]) > 0 for r in rows)
    md = (out / "accuracy.md").read_text()
    assert md.count("| couette |") == len(want) and "Observed order" in md
    order = json.loads((out / "accuracy.json").read_text())["orders"]["couette"]
    assert order is not None and order > 0.5
    img = cv2.imread(str(out / "accuracy.png"))
    assert img is not None and img.shape[0] > 100


def test_gpu_check_runs_its_cpu_path(tmp_path):
    """``benchmarks/gpu_check.sh --arch cpu --small`` runs the GPU check's path end to end
    (throughput at two small N, a BFS of a few steps): the throughput rows are those N
    (16² and 24² particles), each with a positive rate, and the BFS reaches its t_end."""
    out = tmp_path / "gpu"
    r = subprocess.run([str(ROOT / "benchmarks" / "gpu_check.sh"), "--arch", "cpu", "--small",
                        "--out", str(out)], capture_output=True, text=True, cwd=ROOT,
                       env={**os.environ, "PYTHON": sys.executable}, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    rows = json.loads((out / "throughput.json").read_text())["rows"]
    tisph_rows = [row for row in rows if row["code"] == "tisph"]
    assert sorted(row["N"] for row in tisph_rows) == [256, 576]
    assert all(row["psteps_per_s"] > 0 for row in tisph_rows)
    bfs = json.loads((out / "bfs.json").read_text())
    assert bfs["complete"] and bfs["arch"] == "cpu" and bfs["sim_time"] == 0.05
    assert "arch: cpu" in (out / "machine.txt").read_text()
