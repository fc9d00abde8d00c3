"""Milliseconds per step of the default BFS for one or more source trees, in turn, so that two
versions of the code can be compared on the same machine minutes apart (A/B):

    python benchmarks/bfs_step_cost.py /path/to/old/tree /path/to/new/tree [...]
    python benchmarks/bfs_step_cost.py TREE@integrator=kdk TREE@integrator=verlet

A ``@name=value,name=value`` suffix sets scene parameters for that entry; ``launches=separate``
runs every pass of the step as its own kernel (the baseline for ``engine/physics/launch.py``, from
one tree).

Each tree runs in its own Python process (a fresh Taichi): 50 warm-up steps, then the median
of 3 blocks of 200 steps; the list builds in those 600 steps are counted (exact, not
timed). Interleave the trees (old new old new) on a noisy machine.
``--out FILE.md`` also writes the lines, the command and the machine there.
"""

import platform
import subprocess
import sys
import time
from pathlib import Path

CHILD = """
import statistics, sys, time
sys.path.insert(0, sys.argv[1])
import taichi as ti
from tisph.base import backend
backend.init("cpu", "f32")
from tisph.cases.bfs.scene import BackwardFacingStep
from tisph.engine.model import Model
params = {}
for kv in sys.argv[2].split(",") if sys.argv[2] else []:
    k, v = kv.split("=", 1)
    params[k] = v
separate = params.pop("launches", "shared") == "separate"
m = Model(BackwardFacingStep(params).build())
m.prime()
if separate:  # every pass its own kernel: the step without shared launches
    passes = m.integrator.step_passes(m)

    def step(dt):
        for p in passes:
            p.run(m, dt)
        m.integrator.finish_step(dt)
else:
    step = m.step
for _ in range(50):
    step(m.dt); m.next_dt()
walls = []
b0 = m.nbrs.builds
for _ in range(3):
    ti.sync(); t0 = time.perf_counter()
    for _ in range(200):
        step(m.dt); m.next_dt()
    ti.sync(); walls.append(time.perf_counter() - t0)
w = statistics.median(walls)
print(f"{sys.argv[1]} {sys.argv[2]}: {m.state.n} particles, {w / 200 * 1e3:.3f} ms/step, "
      f"{m.state.n * 200 / w / 1e6:.3f} M particle-steps/s, "
      f"{m.nbrs.builds - b0} list builds in 600 steps")
"""


def main(argv: list[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    out = None
    if "--out" in args:  # write the lines, with the command and the machine, to OUT.md
        k = args.index("--out")
        out = Path(args[k + 1])
        del args[k:k + 2]
    if not args:
        raise SystemExit(__doc__)
    lines = []
    for entry in args:
        tree, _, params = entry.partition("@")
        r = subprocess.run([sys.executable, "-c", CHILD, tree, params], capture_output=True,
                           text=True)
        line = (r.stdout.strip().splitlines()[-1] if r.returncode == 0 else
                f"{entry}: failed: {r.stderr.strip().splitlines()[-1:]}")
        print(line, flush=True)
        lines.append(line)
    if out is not None:
        from tisph.app.run_record import machine

        cpu = machine().get("cpu") or platform.machine()
        head = (f"`python benchmarks/bfs_step_cost.py {' '.join(args)}` "
                f"({time.strftime('%Y-%m-%d %H:%M')}, {cpu}, all threads; each entry a fresh "
                "process: 50 warm-up steps, then the median of 3 blocks of 200 steps)")
        out.write_text(head + "\n\n" + "\n".join(f"- {x}" for x in lines) + "\n")
        print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
