"""Checkpoints: everything needed to continue a run, in one HDF5 file written atomically.

Contents: every registered particle field (state, effect fields, integrator rates), time,
iteration, Δt, the neighbour-search bookkeeping, and the ``state_dict()`` of every callback
and effect that has one (time-averaging accumulators, probes, open-boundary counters,
schedules), plus the scene name, parameters and version. ``resume`` rebuilds the scene from
``scene.json`` and loads it; a different version or changed parameters are refused unless
``--force``.
"""

import json
from pathlib import Path

import h5py
import numpy as np

from .. import __version__
from ..errors import UserError
from ..io.atomic import atomic_path

CHECKPOINT = "checkpoint.h5"


def _stateful(sim):
    """(key, object) pairs whose state_dict goes into the checkpoint."""
    out = []
    for cb in sim.callbacks:
        if cb.name in ("checkpoint", "progress"):
            continue
        for tag, obj in (("func", cb.func), ("schedule", cb.schedule),
                         ("state", getattr(cb, "state", None))):
            if hasattr(obj, "state_dict"):
                out.append((f"cb:{cb.name}:{tag}", obj))
    for e in sim.model.effects:
        if hasattr(e, "state_dict"):
            out.append((f"effect:{e.name}", e))
    out.append(("neighbours", sim.model.nbrs))
    if hasattr(sim.model.integrator, "state_dict"):
        out.append(("integrator", sim.model.integrator))
    return out


class CheckpointWriter:
    def __init__(self, run_dir, scene, opts):
        self.run_dir = Path(run_dir)
        self.scene = scene
        self.opts = opts
        self.count = 0
        self.last_iteration = None
        self.__name__ = "checkpoint"

    def __call__(self, sim) -> None:
        if sim.iteration == self.last_iteration:
            return
        write_checkpoint(self.run_dir / CHECKPOINT, sim, self.scene)
        self.count += 1
        self.last_iteration = sim.iteration

    def finalize(self, sim) -> None:
        self(sim)


def write_checkpoint(path, sim, scene) -> None:
    model = sim.model
    arrays = model.state.to_numpy()
    for k, a in arrays.items():
        if a.dtype.kind == "f" and not np.all(np.isfinite(a)):
            raise ValueError(f"refusing to checkpoint non-finite field {k}")
    extra = {key: obj.state_dict() for key, obj in _stateful(sim)}
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w") as f:
            g = f.create_group("state")
            for k, a in arrays.items():
                g.create_dataset(k, data=a)
            f.attrs["time"] = sim.time
            f.attrs["iteration"] = sim.iteration
            f.attrs["dt"] = model.dt
            f.attrs["particle_steps"] = sim.particle_steps
            f.attrs["wall_seconds"] = sim.elapsed
            f.attrs["version"] = __version__
            f.attrs["scene"] = scene.name
            f.attrs["params"] = json.dumps(scene.params, default=str)
            f.attrs["precision"] = "f32" if arrays["x"].dtype == np.float32 else "f64"
            blobs = f.create_group("objects")
            for key, d in extra.items():
                _store(blobs, key, d)


def _store(group, key, d):
    """Arrays as datasets, the rest as JSON."""
    sub = group.create_group(key.replace("/", "_"))
    plain = {}
    for k, v in d.items():
        if isinstance(v, np.ndarray):
            # images (panel tiles) compress well; the particle data stay uncompressed
            sub.create_dataset(k, data=v, **({"compression": "gzip", "compression_opts": 1}
                                             if v.dtype == np.uint8 else {}))
        else:
            plain[k] = v
    sub.attrs["json"] = json.dumps(plain, default=_default)
    sub.attrs["key"] = key


def _default(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"cannot store {type(o)} in a checkpoint")


def read_checkpoint(path) -> dict:
    path = Path(path)
    if not path.exists():
        raise UserError(f"no checkpoint at {path}: the run wrote none yet (it was killed "
                        "before its first checkpoint); start it again")
    try:
        with h5py.File(path, "r") as f:
            out = {"state": {k: f["state"][k][()] for k in f["state"].keys()},
                   "attrs": {k: (v.decode() if isinstance(v, bytes) else v)
                             for k, v in f.attrs.items()},
                   "objects": {}}
            for sub in f["objects"].values():
                d = json.loads(sub.attrs["json"])
                for k in sub.keys():
                    d[k] = sub[k][()]
                out["objects"][sub.attrs["key"]] = d
    except (OSError, KeyError, ValueError) as exc:
        raise UserError(f"checkpoint {path} is corrupt ({exc}); resume from an earlier copy "
                        "or start the run again") from None
    out["attrs"]["params"] = json.loads(out["attrs"]["params"])
    return out


def restore(sim, ck: dict) -> None:
    model = sim.model
    model.state.from_numpy(ck["state"])
    a = ck["attrs"]
    sim.time = float(a["time"])
    sim.iteration = int(a["iteration"])
    sim.particle_steps = int(a["particle_steps"])
    sim.wall_seconds = float(a["wall_seconds"])
    objs = dict(_stateful(sim))
    for key, d in ck["objects"].items():
        if key in objs:
            objs[key].load_state_dict(d)
    # the rates (acc, drho) and the neighbour list come back as saved, so the resumed run
    # continues bit for bit (the binning is deterministic)
    model.dt = float(a["dt"])
    model.reductions = model.integrator.reductions(fresh=True)
    model.limiter(model.reductions)
    model.primed = True
