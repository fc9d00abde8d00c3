"""What a run records about itself: ``scene.json`` (the resolved scene and options, written
before the first step), ``summary.json`` (written last) and the ``--explain`` description."""

from __future__ import annotations

import dataclasses
import datetime as _dt
import os
import platform
from pathlib import Path

from tisph.base.backend import current as current_backend
from tisph.base.version import __version__


def machine() -> dict:
    """The machine a figure was measured on: costs move with the CPU model as much as with
    the code, so every run and benchmark records it (``/proc/cpuinfo``'s model name on Linux,
    ``platform.processor()`` elsewhere)."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"platform": platform.platform(), "python": platform.python_version(), "cpu": cpu,
            "cpus": os.cpu_count()}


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


def scene_source(scene) -> str | None:
    """The file resume and analyze reload the scene from: the scene file it was loaded from,
    or the script that defines it when run as ``python my_case.py``; None for a scene known
    by its name (built in, or an entry point)."""
    if scene.source is not None:
        return scene.source
    if type(scene).__module__ == "__main__":
        import inspect

        try:
            return str(Path(inspect.getsourcefile(type(scene))).resolve())
        except (TypeError, OSError):  # defined interactively: no file to reload it from
            return None
    return None


def scene_metadata(scene, model, t_end: float, opts) -> dict:
    return {
        "scene": scene.name, "source": scene_source(scene), "version": __version__,
        "params": scene.params, "t_end": t_end,
        "arch": opts.arch, "precision": opts.precision, "dim": model.dim, "dx": model.dx,
        "h": model.h, "particles": model.state.n,
        "domain": {"lo": model.spec.domain.lo, "hi": model.spec.domain.hi,
                   "periodic": model.spec.domain.periodic},
        "solids": scene.solids(), "fluid_region": scene.fluid_region(),
        "reference_velocity": scene.reference_velocity,
        "reference_length": scene.reference_length, "panel_interval": scene.panel_interval,
        "rho0": model.eos.rho0, "c0": model.eos.c0,
        "fields": [s["name"] for s in model.state.describe()],
        "created": _dt.datetime.now().isoformat(timespec="seconds"),
        "options": {k: v for k, v in dataclasses.asdict(opts).items() if k != "sets"},
    }


def summary(scene, sim, opts, metrics: dict, complete: bool) -> dict:
    cur = current_backend() or {}
    return {
        "scene": scene.name, "complete": complete, "particles": sim.model.state.n,
        "steps": sim.iteration, "sim_time": sim.time, "t_end": sim.t_end,
        "wall_seconds": sim.wall_seconds,
        "particle_steps_per_second": sim.particle_steps_per_second,
        "startup_seconds": sim.startup_seconds,
        "step_seconds": (sim.steady_seconds / sim.steady_steps if sim.steady_steps else None),
        "particle_steps_per_second_steady": sim.particle_steps_per_second_steady,
        "arch": opts.arch, "arch_actual": cur.get("actual"), "precision": opts.precision,
        "threads": opts.threads, "version": __version__,
        "machine": machine(),
        "params": scene.params, "neighbour_builds": sim.model.nbrs.builds,
        "last_dt": sim.dt, "dt_limited_by": sim.model.limiter.last.get("limited_by"),
        "cfl": sim.model.limiter.c["cfl"], "cfl_capped": sim.model.limiter.cfl_capped,
        "metrics_doc": scene.metrics_doc,
        "metrics": metrics, **{k: v for k, v in metrics.items() if not isinstance(v, list)},
    }
