"""Run a scene: resolve, build, attach output callbacks, advance, write the summary.

Order matters for honest output: everything that can be refused (scene, parameters, arch,
output folder) is checked before the first file is written; ``summary.json`` is written last
and says ``"complete": true`` only for a run that reached t_end.
"""

from __future__ import annotations

import datetime as _dt
import json
import platform
import time
from dataclasses import dataclass, field
from pathlib import Path

from . import __version__, backend
from .errors import InstabilityError, UserError
from .io.atomic import write_json


@dataclass
class RunOptions:
    arch: str = "cpu"
    precision: str = "f32"
    threads: int | None = None
    out: str | None = None
    t_end: float | None = None
    resolution: float | None = None
    particles: str | None = None
    sets: dict = field(default_factory=dict)
    force: bool = False
    snapshot_every: float | None = None  # sim time between HDF5 snapshots
    frame_every: float | None = None  # sim time between PNG/movie frames
    movie: bool = True
    fps: int = 24
    render_field: str | None = None
    checkpoint_every: int | None = None  # steps
    checkpoint_interval: float = 600.0  # wall seconds
    progress: bool = True
    max_steps: int | None = None
    render: bool = True


def make_scene(name: str, opts: RunOptions):
    from .cases import get_scene

    cls = get_scene(name)
    scene = cls(opts.sets)
    scene.set_resolution(opts.resolution, opts.particles)
    t_end = scene.t_end_default if opts.t_end is None else float(opts.t_end)
    if not t_end > 0:
        raise UserError(f"--t-end must be positive, got {t_end}")
    if hasattr(scene, "check_t_end"):
        scene.check_t_end(t_end)
    return scene, t_end


def build_model(scene):
    from .model import Model

    try:
        spec = scene.build()
        return Model(spec)
    except ValueError as exc:
        raise UserError(f"scene {scene.name}: {exc}") from None


def prepare_out_dir(scene_name: str, out: str | None, force: bool) -> Path:
    if out is None:
        stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
        path = Path("runs") / f"{scene_name}-{stamp}"
    else:
        path = Path(out)
    if path.exists():
        if not path.is_dir():
            raise UserError(f"--out {path} is a file; give a folder")
        if any(path.iterdir()) and not force:
            raise UserError(f"--out {path} is not empty; choose another folder or add --force "
                            "to overwrite")
    parent = path.parent if not path.exists() else path
    probe = parent
    while not probe.exists():
        probe = probe.parent
    import os

    if not os.access(probe, os.W_OK):
        raise UserError(f"--out {path}: {probe} is not writable; choose a writable folder")
    return path


def explain(scene, model, t_end: float) -> dict:
    params = scene.all_parameters()
    return {
        "scene": scene.name, "summary": scene.summary, "reference": scene.reference,
        "t_end": t_end,
        "parameters": {k: {"value": scene.params[k], "type": p.describe(), "doc": p.doc}
                       for k, p in params.items()},
        "metrics": scene.metrics_doc,
        **model.describe(),
    }


def scene_metadata(scene, model, t_end: float, opts: RunOptions) -> dict:
    return {
        "scene": scene.name, "version": __version__, "params": scene.params, "t_end": t_end,
        "arch": opts.arch, "precision": opts.precision, "dim": model.dim, "dx": model.dx,
        "h": model.h, "particles": model.state.n,
        "domain": {"lo": model.spec.domain.lo, "hi": model.spec.domain.hi,
                   "periodic": model.spec.domain.periodic},
        "solids": scene.solids(), "fluid_region": scene.fluid_region(),
        "reference_velocity": scene.reference_velocity,
        "rho0": model.eos.rho0, "c0": model.eos.c0,
        "fields": [s["name"] for s in model.state.describe()],
        "created": _dt.datetime.now().isoformat(timespec="seconds"),
        "options": {k: v for k, v in opts.__dict__.items() if k not in ("sets",)},
    }


def default_snapshot_interval(scene, t_end: float) -> float:
    return getattr(scene, "snapshot_interval", None) or t_end / 10.0


def attach_outputs(sim, scene, run_dir: Path, opts: RunOptions, t_end: float):
    from .io.outputs import ProgressBar, SnapshotWriter
    from .reliability.watch import InstabilityWatch
    from .simulation import Callback, IterationInterval, TimeInterval, WallTimeInterval

    model = sim.model
    cbs = []
    watch = InstabilityWatch(model, scene, run_dir)
    cbs.append(Callback(watch, IterationInterval(scene.params["watch_every"]), name="watch"))
    cbs += scene.callbacks(sim, run_dir)
    snap = SnapshotWriter(run_dir, scene.name, scene.params)
    every = opts.snapshot_every or default_snapshot_interval(scene, t_end)
    cbs.append(Callback(snap, TimeInterval(every), name="snapshots", finalize=snap.finalize,
                        at_start=True))
    if opts.render:
        try:
            from .render.live import render_callbacks
        except ImportError:  # pragma: no cover - render module missing
            render_callbacks = None
        if render_callbacks is not None:
            cbs += render_callbacks(sim, scene, run_dir, opts, t_end)
    from .reliability.checkpoint import CheckpointWriter

    ck = CheckpointWriter(run_dir, scene, opts)
    sched = (IterationInterval(opts.checkpoint_every) if opts.checkpoint_every
             else WallTimeInterval(opts.checkpoint_interval))
    cbs.append(Callback(ck, sched, name="checkpoint", finalize=ck.finalize))
    bar = ProgressBar(t_end, model.state.n, opts.progress)
    cbs.append(Callback(bar, WallTimeInterval(0.5), name="progress", finalize=bar.finalize))
    for cb in cbs:
        sim.add_callback(cb)
    sim.checkpoint = ck
    return cbs


def summary(scene, sim, opts: RunOptions, metrics: dict, complete: bool) -> dict:
    cur = backend.current() or {}
    return {
        "scene": scene.name, "complete": complete, "particles": sim.model.state.n,
        "steps": sim.iteration, "sim_time": sim.time, "t_end": sim.t_end,
        "wall_seconds": sim.wall_seconds,
        "particle_steps_per_second": sim.particle_steps_per_second,
        "arch": opts.arch, "arch_actual": cur.get("actual"), "precision": opts.precision,
        "threads": opts.threads, "version": __version__,
        "machine": {"platform": platform.platform(), "python": platform.python_version()},
        "params": scene.params, "neighbour_builds": sim.model.nbrs.builds,
        "last_dt": sim.dt, "dt_limited_by": sim.model.limiter.last.get("limited_by"),
        "cfl": sim.model.limiter.c["cfl"], "cfl_capped": sim.model.limiter.cfl_capped,
        "metrics_doc": scene.metrics_doc,
        "metrics": metrics, **{k: v for k, v in metrics.items() if not isinstance(v, list)},
    }


def run_scene(name: str, opts: RunOptions, explain_only: bool = False, out_stream=None):
    """The whole run; returns (summary dict, run_dir)."""
    from .simulation import Simulation

    scene, t_end = make_scene(name, opts)
    run_dir = None if explain_only else prepare_out_dir(scene.name, opts.out, opts.force)
    backend.init(opts.arch, opts.precision, opts.threads)
    est = scene.estimate(t_end) if hasattr(scene, "estimate") else None
    model = build_model(scene)
    if explain_only:
        return explain(scene, model, t_end), None
    run_dir.mkdir(parents=True, exist_ok=True)
    if opts.force and (run_dir / "scene.json").exists():
        import shutil

        for child in run_dir.iterdir():  # an earlier tisph run: clear it, nothing stale stays
            shutil.rmtree(child) if child.is_dir() else child.unlink()
    write_json(run_dir / "scene.json", scene_metadata(scene, model, t_end, opts))
    sim = Simulation(model, t_end, max_steps=opts.max_steps)
    attach_outputs(sim, scene, run_dir, opts, t_end)
    if est is not None and opts.progress:
        import sys

        print(f"tisph {scene.name}: {model.state.n} particles, t_end={t_end:g}; {est}",
              file=sys.stderr)
    return execute(scene, sim, opts, run_dir)


def execute(scene, sim, opts: RunOptions, run_dir: Path):
    t0 = time.perf_counter()
    try:
        sim.run()
    except InstabilityError as exc:
        from .reliability.watch import write_diagnosis

        write_diagnosis(run_dir, sim, exc)
        write_json(run_dir / "summary.json",
                   summary(scene, sim, opts, {"instability": str(exc)}, complete=False))
        raise
    metrics = scene.metrics(sim)
    if hasattr(scene, "finish"):
        extra = scene.finish(sim, run_dir)
        if extra:
            metrics.update(extra)
    s = summary(scene, sim, opts, metrics, complete=sim.completed)
    s["total_seconds"] = time.perf_counter() - t0
    if opts.render:
        try:
            from .render.report import write_report
        except ImportError:  # pragma: no cover - render package absent
            write_report = None
        if write_report is not None:
            write_report(run_dir, s)
    write_json(run_dir / "summary.json", s)  # last: its presence means the run is complete
    return s, run_dir


def load_json(path) -> dict:
    try:
        return json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise UserError(f"{path} not found: is this a tisph run folder?") from None
    except ValueError as exc:
        raise UserError(f"{path} is corrupt ({exc}); re-run the scene") from None
