"""Milliseconds per step of the default BFS for one or more source trees, in turn, so that two
versions of the code can be compared on the same machine minutes apart (A/B):

    python benchmarks/bfs_step_cost.py /path/to/old/tree /path/to/new/tree [...]
    python benchmarks/bfs_step_cost.py TREE@integrator=kdk TREE@integrator=verlet
    python benchmarks/bfs_step_cost.py --plain TREE TREE@resolution=58

A ``@name=value,name=value`` suffix sets scene parameters for that entry; ``launches=separate``
runs every pass of the step as its own kernel (the baseline for ``engine/physics/launch.py``, from
one tree); ``scene=NAME`` times another scene's step (default ``bfs``).

``--plain`` also times the plain WCSPH step at the same N, h/dx, kernel, integrator, viscous
form, δ-SPH and threads, from the same tree and in the same process: the periodic
Taylor–Green box (``taylor-green``, sqrt(N) across) with no shifting, no renormalised
viscosity, no volume constraint and an unperturbed lattice, no walls, buffers or closure. It
prints the ratio of the BFS step's cost per particle-step to the plain step's: what the step's
walls, open boundaries, closure, wall function, sponge and volume constraint cost on top of
continuity, δ-SPH, pressure and viscosity. The two models are built side by side and timed
in alternating blocks (BFS, plain, BFS, plain, ...), and the ratio is the median of the
ratios of neighbouring blocks: a 2-core cloud machine's speed drifts by up to 2× within a
minute, and blocks seconds apart see the same machine where separate processes minutes
apart do not.

Each tree runs in its own Python process (a fresh Taichi): 50 warm-up steps, then the median
of 5 blocks of 200 steps; the list builds in the BFS step's first 600 timed steps are counted
(exact, not timed). Interleave the trees (old new old new) on a noisy machine.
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
from tisph.cases import builtin_scenes
from tisph.engine.model import Model
BLOCKS, STEPS = 5, 200
params = {}
for kv in sys.argv[2].split(",") if sys.argv[2] else []:
    k, v = kv.split("=", 1)
    params[k] = v
plain = sys.argv[3] == "plain"
separate = params.pop("launches", "shared") == "separate"
scene = params.pop("scene", "bfs")
case = builtin_scenes()[scene](params)


def stepper(m, separate):
    if not separate:
        return m.step
    passes = m.integrator.step_passes(m)  # every pass its own kernel: no shared launches

    def step(dt):
        for p in passes:
            p.run(m, dt)
        m.integrator.finish_step(dt)
    return step


def block(m, step, steps):
    ti.sync(); t0 = time.perf_counter()
    for _ in range(steps):
        step(m.dt); m.next_dt()
    ti.sync()
    return time.perf_counter() - t0


m = Model(case.build())
m.prime()
runs = [(m, stepper(m, separate))]
if plain:
    same = ("h_ratio", "kernel", "integrator", "viscosity", "density_diffusion", "precision")
    pp = {"resolution": str(round(m.state.n ** 0.5)), "shifting": "off",
          "viscosity_renormalise": "off", "volume_constraint": "off", "perturbation": "0",
          **{k: str(case.params[k]) for k in same if k in case.params}}
    q = Model(builtin_scenes()["taylor-green"](pp).build())
    q.prime()
    runs.append((q, q.step))
    plain_name = "taylor-green " + ",".join(f"{k}={v}" for k, v in pp.items())
for mm, st in runs:
    block(mm, st, 50)
walls = [[] for _ in runs]
b0 = m.nbrs.builds
builds = None
for b in range(BLOCKS):
    for k, (mm, st) in enumerate(runs):
        walls[k].append(block(mm, st, STEPS))
    if b == 2:
        builds = m.nbrs.builds - b0
w = statistics.median(walls[0])
print(f"{sys.argv[1]} {sys.argv[2]}: {m.state.n} particles, {w / STEPS * 1e3:.3f} ms/step, "
      f"{m.state.n * STEPS / w / 1e6:.3f} M particle-steps/s, "
      f"{builds} list builds in 600 steps")
if plain:
    wp = statistics.median(walls[1])
    ratios = sorted((a / m.state.n) / (c / q.state.n) for a, c in zip(walls[0], walls[1]))
    print(f"  plain step {plain_name}: {q.state.n} particles, {wp / STEPS * 1e3:.3f} ms/step, "
          f"{q.state.n * STEPS / wp / 1e6:.3f} M particle-steps/s; BFS/plain cost per "
          f"particle-step {statistics.median(ratios):.2f} "
          f"(blocks {ratios[0]:.2f}-{ratios[-1]:.2f})")
"""


def _entry(tree: str, params: str, plain: bool) -> list[str]:
    """The child's lines for one entry, run in a fresh process."""
    r = subprocess.run([sys.executable, "-c", CHILD, tree, params,
                        "plain" if plain and "scene=" not in params else "alone"],
                       capture_output=True, text=True)
    if r.returncode != 0:
        return [f"{tree}@{params}: failed: {r.stderr.strip().splitlines()[-1:]}"]
    return [x for x in r.stdout.strip().splitlines() if not x.startswith("[Taichi]")]


def main(argv: list[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    out = None
    if "--out" in args:  # write the lines, with the command and the machine, to OUT.md
        k = args.index("--out")
        out = Path(args[k + 1])
        del args[k:k + 2]
    if not args:
        raise SystemExit(__doc__)
    plain = "--plain" in args
    args = [a for a in args if a != "--plain"]
    lines = []
    for entry in args:
        tree, _, params = entry.partition("@")
        for line in _entry(tree, params, plain):
            print(line, flush=True)
            lines.append(line.strip())
    if out is not None:
        from tisph.app.run_record import machine

        cpu = machine().get("cpu") or platform.machine()
        flags = "--plain " if plain else ""
        head = (f"`python benchmarks/bfs_step_cost.py {flags}{' '.join(args)}` "
                f"({time.strftime('%Y-%m-%d %H:%M')}, {cpu}, all threads; each entry a fresh "
                "process: 50 warm-up steps, then the median of 5 blocks of 200 steps, "
                "the plain step's blocks alternating with the BFS step's)")
        out.write_text(head + "\n\n" + "\n".join(f"- {x}" for x in lines) + "\n")
        print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
