"""Checkpoints: everything needed to continue a run, in HDF5 files written atomically.

Contents: every registered particle field (state, effect fields, integrator rates), time,
iteration, Δt, the neighbour-search bookkeeping, and the ``state_dict()`` of every callback
and effect that has one (time-averaging accumulators, probes, open-boundary counters,
schedules), plus the scene name, parameters and version. ``resume`` rebuilds the scene from
``scene.json`` and loads it; a different version or changed parameters are refused unless
``--force``.

Two are kept, ``checkpoint.h5`` (the newest) and ``checkpoint.prev.h5`` (the one before): a
new checkpoint is written under a temporary name, synced to disk, and only then are the two
renamed along, so a crash while writing leaves both older ones whole. Each carries the
SHA-256 of its contents (every dataset's name, dtype, shape and bytes, every attribute) in
the attribute ``checksum``; :func:`load_checkpoint` verifies it and, when the newer one is
missing or corrupt, falls back to the older with a one-line warning.
"""

import hashlib
import json
import os
import sys
from pathlib import Path

import h5py
import numpy as np

from tisph.base.errors import InstabilityError, UserError
from tisph.base.version import __version__
from tisph.engine.simulation import Stateful
from tisph.services.io.atomic import atomic_path

CHECKPOINT = "checkpoint.h5"
PREVIOUS = "checkpoint.prev.h5"
CORRUPT = "checkpoint.corrupt.h5"
CHECKSUM = "checksum"


def _stateful(sim):
    """(key, object) pairs whose state_dict goes into the checkpoint."""
    out = []
    for cb in sim.callbacks:
        if cb.name in ("checkpoint", "progress"):
            continue
        for tag, obj in (("func", cb.func), ("schedule", cb.schedule), ("state", cb.state)):
            if isinstance(obj, Stateful):
                out.append((f"cb:{cb.name}:{tag}", obj))
    for e in sim.model.effects:
        if isinstance(e, Stateful):
            out.append((f"effect:{e.name}", e))
    out.append(("neighbours", sim.model.nbrs))
    if isinstance(sim.model.integrator, Stateful):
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
        write_checkpoint(self.run_dir / CHECKPOINT, sim, self.scene,
                         previous=self.run_dir / PREVIOUS)
        self.count += 1
        self.last_iteration = sim.iteration

    def finalize(self, sim) -> None:
        self(sim)


def write_checkpoint(path, sim, scene, previous=None) -> None:
    """Write the checkpoint ``path``; the file there before becomes ``previous`` (if given)."""
    model = sim.model
    arrays = model.state.to_numpy()
    for k, a in arrays.items():
        if a.dtype.kind == "f" and not np.all(np.isfinite(a)):
            raise InstabilityError(
                f"unstable at step {sim.iteration}, t={sim.time:.5g}: non-finite values in "
                f"{k} when writing the checkpoint (the earlier checkpoints are kept); lower "
                "--set cfl or --set watch_every to catch it earlier",
                {"check": "non_finite", "field": k, "step": sim.iteration, "time": sim.time})
    extra = {key: obj.state_dict() for key, obj in _stateful(sim)}
    with atomic_path(path, previous=previous, durable=True) as tmp:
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
            if sim.records.get("init_from"):  # the state the run started from: a resumed
                # run averages after the same relaxation and records the same source
                f.attrs["init_from"] = json.dumps(sim.records["init_from"][0], default=str)
            blobs = f.create_group("objects")
            for key, d in extra.items():
                _store(blobs, key, d)
            f.attrs[CHECKSUM] = content_digest(f)


def _canon(v) -> str:
    if isinstance(v, bytes):
        v = v.decode()
    return repr(np.asarray(v).tolist()) if not isinstance(v, str) else repr(v)


def content_digest(f: h5py.File) -> str:
    """SHA-256 over the file's contents in a fixed order: every attribute (but the checksum
    itself) and every dataset's name, dtype, shape and bytes."""
    h = hashlib.sha256()

    def attrs(obj, name):
        for k in sorted(obj.attrs):
            if not (name == "/" and k == CHECKSUM):
                h.update(f"{name}@{k}={_canon(obj.attrs[k])};".encode())

    attrs(f, "/")
    names: list[str] = []
    f.visit(names.append)
    for name in sorted(names):
        obj = f[name]
        attrs(obj, name)
        if isinstance(obj, h5py.Dataset):
            a = np.asarray(obj[()])
            h.update(f"{name}:{a.dtype.str}:{a.shape};".encode())
            h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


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


class CorruptCheckpoint(UserError):
    """A checkpoint that cannot be read or whose checksum does not match (``reason``)."""

    def __init__(self, path, reason: str):
        super().__init__(f"checkpoint {path} is corrupt ({reason}); resume from an earlier "
                         "copy or start the run again")
        self.reason = reason


def read_checkpoint(path) -> dict:
    path = Path(path)
    if not path.exists():
        raise UserError(f"no checkpoint at {path}: the run wrote none yet (it was killed "
                        "before its first checkpoint); start it again")
    try:
        with h5py.File(path, "r") as f:
            stored = f.attrs.get(CHECKSUM)
            # checkpoints of older tisph versions have no checksum: read them unverified
            if stored is not None and _canon(stored) != _canon(content_digest(f)):
                raise ValueError("its checksum does not match its contents")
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
        raise CorruptCheckpoint(path, str(exc)) from None
    out["attrs"]["params"] = json.loads(out["attrs"]["params"])
    return out


def load_checkpoint(run_dir) -> tuple[dict, Path]:
    """The newest readable checkpoint of ``run_dir`` and its path: ``checkpoint.h5``, or
    ``checkpoint.prev.h5`` (with a one-line warning) when the newer is missing or corrupt."""
    run_dir = Path(run_dir)
    newer, older = run_dir / CHECKPOINT, run_dir / PREVIOUS
    try:
        return read_checkpoint(newer), newer
    except UserError as exc:
        if not older.exists():
            raise
        why = exc.reason if isinstance(exc, CorruptCheckpoint) else "missing"
    try:
        ck = read_checkpoint(older)
    except CorruptCheckpoint as exc:
        raise UserError(f"both checkpoints of {run_dir} are unusable ({newer.name}: {why}; "
                        f"{older.name}: {exc.reason}); start the run again") from None
    print(f"tisph: warning: {newer.name} is unusable ({why}); resuming from the older "
          f"{older.name} (t={float(ck['attrs']['time']):.6g})", file=sys.stderr)
    return ck, older


def set_aside_corrupt(run_dir, used: Path) -> None:
    """After a fallback to the older checkpoint, move the unusable newer one out of the
    rotation (to ``checkpoint.corrupt.h5``), so the next checkpoint keeps the good older
    one as its previous."""
    run_dir = Path(run_dir)
    if used.name == PREVIOUS and (run_dir / CHECKPOINT).exists():
        os.replace(run_dir / CHECKPOINT, run_dir / CORRUPT)


def restore(sim, ck: dict) -> None:
    model = sim.model
    model.state.from_numpy(ck["state"])
    a = ck["attrs"]
    sim.time = float(a["time"])
    sim.iteration = int(a["iteration"])
    sim.particle_steps = int(a["particle_steps"])
    sim.wall_seconds = float(a["wall_seconds"])
    if "init_from" in a:
        sim.records["init_from"] = [json.loads(a["init_from"])]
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


def newest_checkpoint_line(run_dir) -> str:
    """What a run that failed to write leaves to resume from, as the end of its error line."""
    run_dir = Path(run_dir)
    for name in (CHECKPOINT, PREVIOUS):
        try:
            with h5py.File(run_dir / name, "r") as f:
                step, t = int(f.attrs["iteration"]), float(f.attrs["time"])
        except (OSError, KeyError):
            continue
        return (f"the checkpoint {name} of step {step} (t={t:.6g}) is kept: free space, then "
                f"`python -m tisph resume {run_dir}` continues from it")
    return "no checkpoint was written yet: free space and start the run again"
