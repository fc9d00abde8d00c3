"""Short runs of every built-in scene, their metrics and step counts written to one JSON
file; with ``--against OLD.json`` the two are compared to the last digit.

A refactoring that only moves code must leave every number unchanged at f32 on the same
machine: this script is that check. Each run is its own process (``python -m tisph``, one
thread, no pictures), so Taichi's state and thread count are the same for every run.

    python benchmarks/metrics_parity.py --out runs/parity-before.json
    python benchmarks/metrics_parity.py --out runs/parity-after.json \
        --against runs/parity-before.json
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

#: (label, command-line arguments): short enough to run in a few minutes together, long
#: enough that each effect of the scene has acted on thousands of particle-steps
RUNS = [
    ("bfs", ["bfs", "--t-end", "2"]),
    ("bfs-ml", ["bfs", "--t-end", "1", "--set", "closure=mixing_length"]),
    ("bfs-ke", ["bfs", "--t-end", "1", "--set", "closure=k_epsilon"]),
    ("bfs-laminar", ["bfs-laminar", "--t-end", "3"]),
    ("cavity", ["cavity", "--t-end", "2"]),
    ("taylor-green", ["taylor-green", "--t-end", "0.5"]),
    ("poiseuille", ["poiseuille", "--t-end", "0.1"]),
    ("couette", ["couette", "--t-end", "0.1"]),
    ("dam-break", ["dam-break", "--t-end", "0.5"]),
]


def run_all(labels: list[str] | None) -> dict:
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        for label, args in RUNS:
            if labels and label not in labels:
                continue
            out = Path(tmp) / label
            cmd = [sys.executable, "-m", "tisph", *args, "--arch", "cpu", "--threads", "1",
                   "--no-render", "--quiet", "--out", str(out)]
            p = subprocess.run(cmd, capture_output=True, text=True)
            if p.returncode != 0:
                rows[label] = {"exit": p.returncode, "stderr": p.stderr.strip()[-400:]}
                print(f"{label}: exit {p.returncode}", file=sys.stderr)
                continue
            s = json.loads((out / "summary.json").read_text())
            rows[label] = {"exit": 0, "steps": s.get("steps"), "particles": s.get("particles"),
                           "metrics": s.get("metrics")}
            print(f"{label}: {s.get('steps')} steps", file=sys.stderr)
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--against")
    ap.add_argument("--only", nargs="*")
    a = ap.parse_args()
    rows = run_all(a.only)
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps(rows, indent=1, sort_keys=True))
    if not a.against:
        return 0
    old = json.loads(Path(a.against).read_text())
    differ = 0
    for label, row in rows.items():
        same = old.get(label) == row
        differ += not same
        print(f"{label:14s} {'identical' if same else 'DIFFERS'}")
        if not same:
            o = old.get(label, {})
            for k in sorted(set(o.get("metrics") or {}) | set(row.get("metrics") or {})):
                a_, b_ = (o.get("metrics") or {}).get(k), (row.get("metrics") or {}).get(k)
                if a_ != b_:
                    print(f"    {k}: {a_} -> {b_}")
            for k in ("steps", "particles", "exit"):
                if o.get(k) != row.get(k):
                    print(f"    {k}: {o.get(k)} -> {row.get(k)}")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
