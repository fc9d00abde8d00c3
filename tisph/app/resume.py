"""``python -m tisph resume RUN_DIR``: continue a killed run from its last checkpoint.

The scene is rebuilt from ``scene.json`` (name, parameters, options), the checkpoint is
loaded (particle state, neighbour list, integrator rates, Δt, time-averaging accumulators,
probes, open-boundary counters, schedules) and the run continues to t_end with the same
callbacks. A checkpoint from another tisph version, or parameters that differ from the
checkpoint's, are refused unless ``--force``. The newest of the two checkpoints is used, the
older when the newer is corrupt (with a warning); the folder is locked against a second
writer before anything is read, and SIGTERM/SIGINT stop the resumed run as they stop a run.
"""

import dataclasses
from pathlib import Path

from tisph.base.errors import UserError
from tisph.base.version import __version__
from tisph.services.reliability.checkpoint import load_checkpoint
from tisph.services.reliability.guard import RunGuard


def resume_run(run_dir, force: bool = False, arch: str | None = None,
               threads: int | None = None, progress: bool = True, t_end: float | None = None):
    """Continue the run in ``run_dir`` to its t_end (or ``t_end``); returns (summary,
    run_dir) like ``run_scene``."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise UserError(f"run folder {run_dir} does not exist")
    with RunGuard(run_dir) as guard:
        return _resume(run_dir, guard, force, arch, threads, progress, t_end)


def _resume(run_dir: Path, guard: RunGuard, force: bool, arch: str | None,
            threads: int | None, progress: bool, t_end: float | None):
    from tisph.app.runner import PROCESS_START, RunOptions, run_sequence
    from tisph.cases import scene_from_metadata
    from tisph.services.io.jsonfile import load_json

    meta = load_json(run_dir / "scene.json")
    ck, used = load_checkpoint(run_dir)
    attrs = ck["attrs"]
    if attrs.get("version") != __version__ and not force:
        raise UserError(f"checkpoint was written by tisph {attrs.get('version')}, this is "
                        f"{__version__}; add --force to resume anyway")
    if attrs.get("scene") != meta["scene"]:
        raise UserError(f"checkpoint is of scene {attrs.get('scene')}, scene.json says "
                        f"{meta['scene']}: the folder is inconsistent")
    if _norm(attrs["params"]) != _norm(meta["params"]) and not force:
        diff = sorted(k for k in meta["params"]
                      if _norm(meta["params"].get(k)) != _norm(attrs["params"].get(k)))
        raise UserError(f"scene parameters changed since the checkpoint ({', '.join(diff)}); "
                        "add --force to resume with the new ones")
    fields = {f.name for f in dataclasses.fields(RunOptions)}
    saved = {k: v for k, v in meta.get("options", {}).items() if k in fields}
    opts = RunOptions(**saved)
    opts.out = str(run_dir)
    opts.force = True
    opts.progress = progress
    opts.max_steps = None  # a resumed run goes on to its end time
    if arch is not None:
        opts.arch = arch
    if threads is not None:
        opts.threads = threads
    opts.precision = attrs.get("precision", opts.precision)
    scene = scene_from_metadata(meta)
    t_final = float(meta["t_end"]) if t_end is None else float(t_end)
    if t_final < float(attrs["time"]):
        raise UserError(f"t_end {t_final} is before the checkpoint time {attrs['time']:.4g}",
                        param="t_end")
    scene.check_t_end(t_final)
    r = run_sequence(scene, t_final, opts, run_dir, guard=guard, checkpoint=(ck, used),
                     started=PROCESS_START)
    return r.summary, r.out


def _norm(d):
    if isinstance(d, dict):
        return {k: _norm(v) for k, v in d.items()}
    if isinstance(d, (list, tuple)):
        return [_norm(v) for v in d]
    if isinstance(d, float) and d.is_integer():
        return int(d)
    return d
