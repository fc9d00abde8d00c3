"""`bench accuracy --quick` writes its CSV, Markdown table and plot with the expected rows."""

import csv
import json

import cv2

from tisph.bench import bench_main, ladder, pareto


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
    out = tmp_path / "acc"
    assert bench_main(["accuracy", "--scenes", "poiseuille", "--quick", "--out",
                       str(out)]) == 0
    rows = list(csv.DictReader(open(out / "accuracy.csv")))
    want = ladder("poiseuille", quick=True)
    assert len(rows) == len(want)
    assert {r["variant"] for r in rows} == {w["variant"] for w in want}
    base = sorted((float(r["dx"]), float(r["error"])) for r in rows if r["variant"] == "base")
    assert base[0][1] < base[-1][1]  # finest grid is the most accurate
    assert all(float(r["particle_steps_per_second"]) > 0 for r in rows)
    md = (out / "accuracy.md").read_text()
    assert md.count("| poiseuille |") == len(want) and "Observed order" in md
    order = json.loads((out / "accuracy.json").read_text())["orders"]["poiseuille"]
    assert order is not None and order > 0.3
    img = cv2.imread(str(out / "accuracy.png"))
    assert img is not None and img.shape[0] > 100
