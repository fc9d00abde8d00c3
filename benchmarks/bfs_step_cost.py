"""Milliseconds per step of the default BFS for one or more source trees, in turn, so that two
versions of the code can be compared on the same machine minutes apart (A/B):

    python benchmarks/bfs_step_cost.py /path/to/old/tree /path/to/new/tree [...]
    python benchmarks/bfs_step_cost.py TREE@integrator=kdk TREE@integrator=verlet

A ``@name=value,name=value`` suffix sets scene parameters for that entry.

Each tree runs in its own Python process (a fresh Taichi): 50 warm-up steps, then the median
of 3 blocks of 200 steps. Interleave the trees (old new old new) on a noisy machine.
"""

import subprocess
import sys

CHILD = """
import statistics, sys, time
sys.path.insert(0, sys.argv[1])
import taichi as ti
from tisph import backend
backend.init("cpu", "f32")
from tisph.cases.bfs import BackwardFacingStep
from tisph.model import Model
params = {}
for kv in sys.argv[2].split(",") if sys.argv[2] else []:
    k, v = kv.split("=", 1)
    params[k] = v
m = Model(BackwardFacingStep(params).build())
m.prime()
for _ in range(50):
    m.step(m.dt); m.next_dt()
walls = []
for _ in range(3):
    ti.sync(); t0 = time.perf_counter()
    for _ in range(200):
        m.step(m.dt); m.next_dt()
    ti.sync(); walls.append(time.perf_counter() - t0)
w = statistics.median(walls)
print(f"{sys.argv[1]} {sys.argv[2]}: {m.state.n} particles, {w / 200 * 1e3:.3f} ms/step, "
      f"{m.state.n * 200 / w / 1e6:.3f} M particle-steps/s")
"""


def main() -> None:
    if len(sys.argv) < 2:
        raise SystemExit(__doc__)
    for entry in sys.argv[1:]:
        tree, _, params = entry.partition("@")
        r = subprocess.run([sys.executable, "-c", CHILD, tree, params], capture_output=True,
                           text=True)
        print(r.stdout.strip().splitlines()[-1] if r.returncode == 0 else
              f"{entry}: failed: {r.stderr.strip().splitlines()[-1:]}")


if __name__ == "__main__":
    main()
