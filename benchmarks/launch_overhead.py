"""What one more small pass costs the BFS step, apart from its work: the Taichi kernel launch.

The default BFS step runs about fifteen passes (``python -m tisph bfs --explain``), of which
eleven touch each particle once with a few flops (kick, drift, density update, equation of
state, wall extrapolation, sponge, volume constraint, reductions, ...). Their cost is mostly
the launch: Python-side argument handling and the thread pool's dispatch and join. This
benchmark measures it on the machine at hand, for a kernel shaped like those passes (a loop
over the particles of a ``ti.data_oriented`` object, a float argument, a branch on the kind):

- ``separate``: K kernels of one loop each, called one after the other (today's passes);
- ``fused``: one kernel holding the same K loops (Taichi runs each top-level loop as its own
  parallel task, in order, inside one launch);
- ``empty``: a kernel of one loop over zero particles: the launch alone.

(separate − fused)/(K − 1) is what fusing saves per pass merged; ``empty`` bounds it from
above. Quoted in microseconds, median of ``--repeats`` blocks.

    python benchmarks/launch_overhead.py --threads 2 --sizes 364 13153 43349
"""

import argparse
import json
import platform
import statistics
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

K = 8  # loops per fused kernel, and kernels per separate block


def measure(n: int, threads: int, calls: int, repeats: int) -> dict:
    import taichi as ti

    from tisph.base import backend

    backend.init("cpu", "f32", threads=threads)

    @ti.data_oriented
    class Particles:
        def __init__(self, n: int):
            self.n = n
            self.kind = ti.field(ti.i32, shape=max(n, 1))
            self.v = ti.Vector.field(2, ti.f32, shape=max(n, 1))
            self.a = ti.Vector.field(2, ti.f32, shape=max(n, 1))

        @ti.kernel
        def one(self, dt: float):
            for i in range(self.n):
                if self.kind[i] == 0:
                    self.v[i] += dt * self.a[i]

        @ti.kernel
        def fused(self, dt: float):
            for _ in ti.static(range(K)):
                for i in range(self.n):
                    if self.kind[i] == 0:
                        self.v[i] += dt * self.a[i]

    p, empty = Particles(n), Particles(0)

    def block(fn) -> float:
        ti.sync()
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        ti.sync()
        return (time.perf_counter() - t0) / calls * 1e6

    def separate():
        for _ in range(K):
            p.one(1e-4)

    runs = {"separate": separate, "fused": lambda: p.fused(1e-4),
            "empty": lambda: empty.one(1e-4)}
    for fn in runs.values():  # compile
        fn()
    out = {k: statistics.median(block(fn) for _ in range(repeats)) for k, fn in runs.items()}
    out["saved_per_merged_pass"] = (out["separate"] - out["fused"]) / (K - 1)
    return {"n": n, "threads": threads, **out}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[364, 13153, 43349])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--calls", type=int, default=400)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--child", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--out", type=Path, default=HERE / "results" / "launch_overhead")
    a = ap.parse_args(argv)
    if a.child is not None:
        print(json.dumps(measure(a.child, a.threads, a.calls, a.repeats)))
        return 0
    import subprocess

    from tisph.app.run_record import machine

    rows = []
    for n in a.sizes:  # one process per size: a fresh Taichi runtime each
        r = subprocess.run([sys.executable, __file__, "--child", str(n), "--threads",
                            str(a.threads), "--calls", str(a.calls), "--repeats",
                            str(a.repeats)], capture_output=True, text=True, check=True)
        rows.append(json.loads(r.stdout.strip().splitlines()[-1]))
        print(json.dumps(rows[-1]))
    cpu = machine().get("cpu") or platform.machine()
    stamp = time.strftime("%Y-%m-%d %H:%M")
    a.out.with_suffix(".json").write_text(json.dumps({"date": stamp, "cpu": cpu, "K": K,
                                                      "rows": rows}, indent=1))
    lines = [f"`python benchmarks/launch_overhead.py --threads {a.threads} --sizes "
             f"{' '.join(map(str, a.sizes))}` ({stamp}, {cpu}, {a.threads} threads; median of "
             f"{a.repeats} blocks of {a.calls} calls)", "",
             f"| particles | {K} kernels of one loop (µs) | one kernel of {K} loops (µs) | "
             "empty kernel (µs) | saved per pass merged (µs) |", "|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['n']:,} | {r['separate']:.1f} | {r['fused']:.1f} | "
                     f"{r['empty']:.1f} | {r['saved_per_merged_pass']:.1f} |")
    a.out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print(f"wrote {a.out.with_suffix('.md')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
