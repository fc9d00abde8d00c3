"""Reduce a run's state to the developed state a scene ships (``tisph/cases/bfs/developed.py``).

The snapshot of ``RUN`` nearest ``--time`` is rewritten with only what a start from it reads
(``tisph/app/init_from.py``: position, kind, identity, mass, density, velocity, inflow
target, and the closure's k and ε where the run carries them), gzip-compressed, next to a
copy of the run's ``scene.json`` that also records the state's time (``state_time``)::

    python -m tisph bfs --arch cpu --set initial_state=rest --t-end 300 --out RUN --no-movie
    python benchmarks/developed_state.py RUN --time 100 --out tisph/cases/bfs/developed/bfs-r30
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

import h5py
import numpy as np

#: the fields a start from another state reads, where the run has them (``CARRIED`` of
#: ``tisph/app/init_from.py``: a start of the same particles takes them as they are)
KEPT = ("x", "kind", "pid", "m", "rho", "v", "inlet_target_velocity",
        "turbulent_kinetic_energy", "dissipation_rate")


def nearest_snapshot(run: Path, time: float) -> tuple[Path, float]:
    best = None
    for path in sorted((run / "snapshots").glob("snap_*.h5")):
        with h5py.File(path, "r") as f:
            t = float(f.attrs["time"])
        if best is None or abs(t - time) < abs(best[1] - time):
            best = (path, t)
    if best is None:
        sys.exit(f"developed_state: {run} has no snapshots; give a finished run folder")
    return best


def reduce(run: Path, time: float, out: Path) -> Path:
    src, t = nearest_snapshot(run, time)
    meta = json.loads((run / "scene.json").read_text())
    meta["state_time"] = t
    meta["state_made_from"] = src.name
    meta.get("options", {})["out"] = None  # the machine's own folder says nothing here
    tmp = out.with_name(out.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    (tmp / "snapshots").mkdir(parents=True)
    with h5py.File(src, "r") as f, h5py.File(tmp / "snapshots" / src.name, "w") as g:
        for k in KEPT:
            if k in f:
                g.create_dataset(k, data=np.asarray(f[k]), compression="gzip",
                                 compression_opts=9, shuffle=True)
        for k, v in f.attrs.items():
            g.attrs[k] = v
    (tmp / "scene.json").write_text(json.dumps(meta, indent=1) + "\n")
    shutil.rmtree(out, ignore_errors=True)
    tmp.rename(out)
    return out / "snapshots" / src.name


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run", type=Path, help="a finished run folder")
    ap.add_argument("--time", type=float, required=True, help="the state's time")
    ap.add_argument("--out", type=Path, required=True, help="the folder to write")
    a = ap.parse_args(argv)
    path = reduce(a.run, a.time, a.out)
    print(f"{path}: {path.stat().st_size / 1e3:.0f} kB")


if __name__ == "__main__":
    main()
