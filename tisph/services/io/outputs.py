"""Output callbacks: HDF5 snapshots (+ XDMF), progress bar."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from tisph.base.version import __version__
from tisph.services.io.snapshots import write_snapshot, write_xdmf


class SnapshotWriter:
    """Writes the particle state to ``RUN/snapshots/snap_<step>.h5`` and keeps the XDMF index
    current. Use as ``Callback(writer, TimeInterval(T), finalize=writer.finalize)``."""

    def __init__(self, run_dir, scene_name: str, params: dict, fields=None):
        self.run_dir = Path(run_dir)
        self.scene_name = scene_name
        self.params = params
        self.fields = fields
        self.entries: list[dict] = []
        self.last_step = None
        self.__name__ = "snapshots"

    def __call__(self, sim) -> None:
        if self.last_step == sim.iteration:
            return
        st = sim.model.state
        arrays = st.to_numpy(self.fields)
        rel = f"snapshots/snap_{sim.iteration:08d}.h5"
        write_snapshot(self.run_dir / rel, arrays,
                       {"time": sim.time, "step": sim.iteration, "scene": self.scene_name,
                        "version": __version__, "dim": st.dim, "params": self.params})
        prec = 4 if arrays["x"].dtype.itemsize == 4 else 8
        self.entries.append({"file": rel, "time": sim.time, "n": st.n, "dim": st.dim,
                             "precision": prec,
                             "fields": {k: a.shape for k, a in arrays.items()}})
        write_xdmf(self.run_dir, self.entries)
        self.last_step = sim.iteration

    def finalize(self, sim) -> None:
        if sim.completed:
            self(sim)

    def state_dict(self) -> dict:
        return {"entries": [{**e, "fields": {k: list(v) for k, v in e["fields"].items()}}
                            for e in self.entries]}

    def load_state_dict(self, d: dict) -> None:
        self.entries = [{**e, "fields": {k: tuple(v) for k, v in e["fields"].items()}}
                        for e in d.get("entries", [])]


class ProgressBar:
    """tqdm bar over simulated time: sim time, steps/s (steady: counted from the end of the
    first step, whose kernel compile is start-up), ETA."""

    def __init__(self, t_end: float, n: int, enabled: bool = True):
        self.enabled = enabled
        self.t_end = t_end
        self.n = n
        self.bar = None
        self.t0 = time.perf_counter()
        self.it0 = 0
        self.__name__ = "progress"

    def __call__(self, sim) -> None:
        if not self.enabled:
            return
        if self.bar is None:
            from tqdm import tqdm

            # a run started from another state's time (--init-from, resume) counts its
            # rate and time left from there
            self.bar = tqdm(total=round(self.t_end, 6), initial=round(sim.time, 6),
                            unit="t", file=sys.stderr,
                            bar_format="{l_bar}{bar}| t={n:.3f}/{total:.3f} [{elapsed}<"
                            "{remaining}{postfix}]", dynamic_ncols=True)
            self.it0 = None
        if self.it0 is None and sim.iteration > 0:  # the steady rate: from the first step on
            self.it0, self.t0 = sim.iteration, time.perf_counter()
        el = max(time.perf_counter() - self.t0, 1e-9)
        rate = 0.0 if self.it0 is None else (sim.iteration - self.it0) / el
        self.bar.n = round(min(sim.time, self.t_end), 6)
        self.bar.set_postfix_str(f"{rate:.0f} steps/s, dt={sim.dt:.2e}", refresh=False)
        self.bar.refresh()

    def finalize(self, sim) -> None:
        if self.bar is not None:
            self(sim)
            self.bar.close()
