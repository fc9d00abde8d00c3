"""Device-to-host reads per step of a run (by default the default BFS), and where they are.

On a GPU every read of a Taichi field from Python (``field[i]``, ``field[None]``, a
``to_numpy()``) and every kernel that returns a value waits for the device to finish all the
work queued before it: a synchronisation. A step that makes several such reads stalls the
device several times a step, however small each read is. This script counts them: it wraps
the Python-scope accessors of Taichi's fields and the call of every kernel that returns a
value or writes into a host (numpy) array, runs the scene through ``tisph.run`` (callbacks,
watch and guard included), and splits the reads into those inside the step (``Model.step``
and ``Model.next_dt``) and
those of the callbacks, by the line of tisph that asked for them.

    python benchmarks/host_syncs.py                     # default BFS, 300 steps counted
    python benchmarks/host_syncs.py --scene cavity --steps 200

A read counts once per request, a vector element read once per component (Taichi reads each
component separately). A list rebuild, which runs every few steps, is counted where it
happens: the figure per step is the average over the counted steps.
"""

from __future__ import annotations

import argparse
import collections
import sys
import traceback
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


class ReadCounter:
    """Counts host reads, by the tisph source line that made them and by phase."""

    def __init__(self) -> None:
        self.phase = "setup"
        self.counting = False
        self.inside = False  # within a to_numpy(), whose copy kernel is not a read of its own
        self.by_site: dict[tuple[str, str], int] = collections.Counter()
        self.by_phase: dict[str, int] = collections.Counter()

    def hit(self, what: str, n: int = 1) -> None:
        if not self.counting:
            return
        site = "?"
        for fr in reversed(traceback.extract_stack(limit=14)[:-2]):
            if "/tisph/" in fr.filename and "host_syncs" not in fr.filename:
                site = f"{fr.filename.split('/tisph/', 1)[1]}:{fr.lineno} ({what})"
                break
        self.by_site[(self.phase, site)] += n
        self.by_phase[self.phase] += n


def install(counter: ReadCounter) -> None:
    """Wrap Taichi's Python-scope reads and value-returning kernels."""
    import taichi  # noqa: F401  (loads the modules below)

    fmod = sys.modules["taichi.lang.field"]
    mmod = sys.modules["taichi.lang.matrix"]
    kmod = sys.modules["taichi.lang.kernel_impl"]

    def wrap(cls, name, what, size=lambda self: 1):
        orig = getattr(cls, name)

        def inner(self, *a, **k):
            counter.hit(what, size(self))
            if what != "to_numpy":
                return orig(self, *a, **k)
            counter.inside, was = True, counter.inside  # its copy kernel is this read
            try:
                return orig(self, *a, **k)
            finally:
                counter.inside = was

        setattr(cls, name, inner)

    wrap(fmod.ScalarField, "__getitem__", "element read")
    wrap(mmod.MatrixField, "__getitem__", "vector read", lambda self: self.n * self.m)
    wrap(fmod.Field, "to_numpy", "to_numpy")
    wrap(mmod.MatrixField, "to_numpy", "to_numpy")
    orig_call = kmod.Kernel.__call__

    def call(self, *a, **k):
        if self.return_type:
            counter.hit(f"kernel {self.func.__name__} returns")
        elif not counter.inside and any(isinstance(x, np.ndarray) for x in (*a, *k.values())):
            counter.hit(f"kernel {self.func.__name__} writes a host array")
        return orig_call(self, *a, **k)

    kmod.Kernel.__call__ = call


def phases(counter: ReadCounter) -> None:
    """Attribute reads inside the model's step and time-step choice to 'step'."""
    from tisph.engine.model import Model

    for name in ("step", "next_dt"):
        orig = getattr(Model, name)

        def inner(self, *a, _orig=orig, **k):
            prev, counter.phase = counter.phase, "step"
            try:
                return _orig(self, *a, **k)
            finally:
                counter.phase = prev

        setattr(Model, name, inner)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="bfs")
    ap.add_argument("--warm", type=int, default=50, help="steps before counting starts")
    ap.add_argument("--steps", type=int, default=300, help="steps counted")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    a = ap.parse_args()
    sys.path.insert(0, str(ROOT))
    counter = ReadCounter()
    install(counter)
    phases(counter)
    import tisph
    from tisph.engine.simulation import Callback, IterationInterval

    steps = {"n": 0}

    def tick(sim) -> None:  # the last callback: counting starts after the warm steps
        steps["n"] = sim.iteration
        counter.phase = "callbacks"
        counter.counting = a.warm <= sim.iteration < a.warm + a.steps
        if sim.iteration in (a.warm, a.warm + a.steps):
            steps[sim.iteration] = sim.model.nbrs.builds

    from tisph.app import runner

    orig_attach = runner.attach_outputs

    def attach(sim, *args, **kw):
        out = orig_attach(sim, *args, **kw)
        sim.callbacks.insert(0, Callback(tick, IterationInterval(1), name="count_reads"))
        return out

    runner.attach_outputs = attach
    params = dict(s.split("=", 1) for s in a.set)
    tisph.run(a.scene, params=params or None, render=False, quiet=True,
              max_steps=a.warm + a.steps + 1)
    n = a.steps
    print(f"{a.scene}: host reads over {n} steps after {a.warm} warm ones")
    for ph in ("step", "callbacks"):
        print(f"  {ph:10s} {counter.by_phase[ph] / n:7.2f} per step")
    builds = steps.get(a.warm + a.steps, 0) - steps.get(a.warm, 0)
    print(f"  list builds {builds} ({n / max(builds, 1):.1f} steps per build)")
    print("  by site (per step):")
    for (ph, site), c in sorted(counter.by_site.items(), key=lambda kv: -kv[1]):
        print(f"    {ph:10s} {c / n:7.3f}  {site}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
