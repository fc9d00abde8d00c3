"""The Python API: :func:`run` a scene and get its summary, :func:`scenes` to list them.

``run`` goes through the same sequence as ``python -m tisph SCENE`` (:mod:`tisph.app.runner`),
so a bad argument raises :class:`~tisph.base.errors.UserError` with the message the command line
prints (which spells the parameter as its option: ``t_end`` there is ``--t-end``).
"""

from __future__ import annotations

from pathlib import Path

from tisph.base.errors import UserError


def scenes() -> dict:
    """{name: Scene class}: the built-in scenes and those the installed packages add through
    the ``tisph.scenes`` entry-point group."""
    from tisph.cases import scenes as table

    return table()


def run(scene, *, t_end: float | None = None, out: str | Path | None = None,
        arch: str = "cpu", precision: str = "f32", resolution: int | None = None,
        particles: str | int | None = None, params: dict | None = None,
        render: bool = True, quiet: bool = False, checkpoint_every: int | None = None,
        threads: int | None = None, force: bool = False, max_steps: int | None = None,
        init_from: str | Path | None = None):
    """Run a scene to ``t_end`` and return its :class:`~tisph.app.runner.RunResult`
    (``.summary``: the summary.json dict, ``.metrics``, ``.out``: the run folder).

    ``scene``: a name from :func:`scenes`, the path of a ``.py`` file that defines one Scene
    subclass, a Scene subclass, or a Scene instance (then its parameters are its own:
    ``params`` must be left out). ``params``: scene and engine parameters ({"re": 100,
    "kernel": "cubic"}), as ``--set`` gives them. ``resolution`` or ``particles`` (a count
    such as 40000 or "40k") set the particle spacing. ``out``: the run folder (snapshots,
    checkpoints, pictures with ``render``, ``summary.json``), refused if it is not empty
    unless ``force``; None runs in memory and writes nothing. ``checkpoint_every``: steps
    between checkpoints (needs ``out``; by default every 10 wall minutes). ``quiet``: no
    progress bar. ``threads``: CPU threads (None: those of the backend already running,
    else Taichi's default). ``max_steps``: stop after so many steps (the run is then not
    complete).

    The backend starts on the first call. A later call with another arch, precision or
    thread count re-initialises Taichi and works; the Taichi fields of earlier results
    (``RunResult.sim``) are invalid from then on, their summaries stay.

    Raises UserError (bad input, before anything is written), InstabilityError (the run went
    unstable; with ``out``, the diagnosis is in ``instability.json``) and RunStopped
    (SIGINT/SIGTERM: checkpoint written, ``python -m tisph resume OUT`` continues).
    """
    from tisph.app.runner import RunOptions, make_scene, prepare_out_dir, run_sequence
    from tisph.base import backend

    if params is not None and not isinstance(params, dict):
        raise UserError(f"params must be a dict of parameter values, got "
                        f"{type(params).__name__}", param="params")
    for name, value in (("checkpoint_every", checkpoint_every), ("max_steps", max_steps),
                        ("threads", threads)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, int)
                                  or value < 1):
            raise UserError(f"{name} must be an integer >= 1, got {value!r}", param=name)
    if checkpoint_every is not None and out is None:
        raise UserError("checkpoint_every needs an output folder: give out", param="out")
    cur = backend.current()
    if threads is None and cur is not None and (cur["arch"], cur["precision"]) == \
            (arch, precision):
        threads = cur["threads"]
    opts = RunOptions(arch=arch, precision=precision, threads=threads,
                      out=None if out is None else str(out), t_end=t_end,
                      resolution=resolution,
                      particles=None if particles is None else str(particles),
                      sets=dict(params or {}), force=force, checkpoint_every=checkpoint_every,
                      progress=not quiet, max_steps=max_steps, render=render,
                      init_from=None if init_from is None else str(init_from))
    sc, t_final = make_scene(scene, opts)
    run_dir = prepare_out_dir(sc.name, opts.out, force) if out is not None else None
    return run_sequence(sc, t_final, opts, run_dir)
