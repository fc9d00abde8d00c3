"""``python -m tisph estimate SCENE [--resolution R | --particles N] [--set ...] [--target E]``:
what a run will cost, and how accurate it will be, before it runs.

- **Particles**: the scene built at the requested settings (numpy only).
- **Steps**: the scene's own time-step rule, the engine's limiter
  (``TimeStepLimiter.criteria``: the acoustic CFL limit, the force limit, the effects'
  limits such as the viscous one) evaluated on a model that has taken a few steps, with the
  largest speed raised to the scene's reference velocity (the flow reaches it; a start-up
  flow starts at rest). A fixed ``dt`` that no criterion undercuts gives the step count
  exactly: the run loop's own float arithmetic (:func:`fixed_dt_steps`).
- **Start**: a run that starts from another run's state (``--init-from RUN_DIR``) or from a
  state the scene ships steps only from that state's time, and the calibration starts there.
- **Wall time on this machine**: start-up plus particle-steps over a steady rate, the rate
  from the recorded steady rates of this CPU (sweep rows of the same scene, precision, arch
  and threads, interpolated in log N) where there are any, else from the calibration run's
  own steady steps (a second window after the first step, at least ``min_seconds`` long; the
  run's start state, watch and scene callbacks, no files).
- **Error**: where sweep rows fit the scene at these settings and end time,
  error ≈ C·dx^p (:mod:`tisph.app.costmodel`) and its prediction at this dx; with
  ``--target E`` the cheapest resolution and variant whose fit reaches E.
"""

from __future__ import annotations

import glob
import json
import math
import time
from pathlib import Path

from tisph.app.costmodel import GroupModel, duration_text, fit_all, load_rows
from tisph.base.errors import UserError

#: where the rows come from when ``--rows`` is not given (relative to the working folder):
#: the user's sweeps, the committed studies and the committed sweeps (their run folders,
#: ``*/runs/``, are not searched: a study's rows are in its accuracy.json)
DEFAULT_ROWS = ("sweeps/*/sweep.json", "benchmarks/results/accuracy*/accuracy.json",
                "benchmarks/results/*/sweep.json")


#: the fewest steps a recorded run needs for its steady rate to count: over fewer, the
#: "steady" window still holds the compiles of the kernels first used after the first step
#: (the list rebuild, the watch), and tiny runs read 10-20x slow (measured: 16-step
#: channel runs at 9e3 particle-steps/s, their calibration at 1.6e5)
MIN_RECORDED_STEPS = 200

#: how far the recorded rate may lie from this machine's calibration before the estimate
#: says so: a 2-core cloud machine's own speed drifts by up to ±30 % over minutes (measured:
#: the default BFS's calibrations read 4.6–5.3 M particle-steps/s, its run 3.51 M), so a
#: larger factor points at rows of older code or of another machine with the same CPU name
RECORDED_AGREEMENT = 1.5


def fixed_dt_steps(t_end: float, dt: float) -> int:
    """The steps the run loop (``Simulation.run``) takes to ``t_end`` at a fixed ``dt``: it
    steps while t < t_end (1 − 1e-12), the last step cut to end on t_end, t summed in
    floating point, so this repeats that arithmetic instead of rounding t_end/dt."""
    n, t = 0, 0.0
    stop = t_end * (1 - 1e-12)
    while t < stop:
        step = dt if t + dt <= t_end else t_end - t
        t += step
        n += 1
    return n


def _norm(v):
    if isinstance(v, dict):
        return {k: _norm(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_norm(x) for x in v]
    if isinstance(v, float) and v.is_integer():
        return int(v)
    return v


def calibrate(scene, opts, t_end: float, min_steps: int = 10,
              min_seconds: float = 1.0, source=None) -> dict:
    """A short run of ``scene`` in memory, as the run will go but without files: from the
    run's own start state (``source``: a run folder, the ``--init-from`` or the state the
    scene ships; else rest), with the instability watch and the scene's own callbacks (its
    samplers), so that the rate is that of the flow and the callbacks the run will have,
    not of a lattice at rest (measured on the default BFS: a bare run from rest read 3.45 M
    particle-steps/s where the run from its developed state ran at 2.76 M). It measures the
    start-up (backend, build, the first step's compile), the steady rate over later steps
    (at least ``min_seconds`` of them, but no more than twice the run's own steps to
    ``t_end``), and the time-step rule at the reference speed."""
    from tisph.app.runner import attach_outputs, build_model
    from tisph.base.backend import init as start_backend
    from tisph.engine.simulation import Simulation

    t0 = time.perf_counter()
    start_backend(opts.arch, opts.precision, opts.threads, quiet=True)
    model = build_model(scene)
    start = None
    if source is not None:
        from tisph.app.init_from import initial_state

        start = initial_state(scene, model, source)
    far = float("inf")
    sim = Simulation(model, far)
    sim.startup_origin = t0
    if start is not None:
        sim.time = start["source_time"]
    attach_outputs(sim, scene, None, opts, far)
    sim.max_steps = 1
    sim.run()
    startup = sim.startup_seconds
    # no longer than the run itself (twice its steps at the first step's dt)
    cap = max(min_steps, 2 * math.ceil(t_end / max(sim.dt or t_end, 1e-300)))
    k, seconds = min_steps, 0.0
    while True:
        sim.max_steps = sim.iteration + k
        t1 = time.perf_counter()
        sim.run()
        seconds = time.perf_counter() - t1
        if seconds >= min_seconds or k >= cap:
            break
        k = min(cap, int(k * max(2.0, 1.2 * min_seconds / max(seconds, 1e-6))))
    rate = model.state.n * k / seconds
    red = dict(model.reductions)
    red["v_max"] = max(float(red.get("v_max", 0.0)), float(scene.reference_velocity))
    crit = model.limiter.criteria(red)
    lim = model.limiter
    if lim.fixed_dt is not None and (not lim.limiter or lim.fixed_dt <= min(crit.values())):
        dt, by, exact = lim.fixed_dt, "fixed", True
    else:
        by = min(crit, key=crit.get)
        dt, exact = crit[by], False
        if lim.fixed_dt is not None:
            dt = min(dt, lim.fixed_dt)
    return {"startup_seconds": startup, "rate": rate, "calibration_steps": k,
            "calibration_seconds": seconds, "dt": dt, "dt_limited_by": by, "exact": exact,
            "criteria": {c: float(v) for c, v in crit.items()}, "v_ref": red["v_max"],
            "particles": model.state.n, "dx": model.dx}


def recorded_rate(rows: list[dict], scene: str, precision: str, arch: str,
                  threads: int | None, particles: int, cpu: str) -> tuple[float, int] | None:
    """The steady particle-steps per second that rows of this CPU recorded for ``scene`` at
    these settings (runs of :data:`MIN_RECORDED_STEPS` steps or more), interpolated in log N
    between the nearest particle counts (held beyond them); (rate, rows used), or None."""
    pts = sorted((r["particles"], r["particle_steps_per_second_steady"]) for r in rows
                 if r.get("scene") == scene and r.get("cpu") == cpu
                 and (r.get("steps") or 0) >= MIN_RECORDED_STEPS
                 and r.get("status") in ("done", "resumed", "skipped")
                 and (r.get("precision") or "f32") == precision
                 and (r.get("arch") or "cpu") == arch and r.get("threads") == threads
                 and r.get("particle_steps_per_second_steady") and r.get("particles"))
    if not pts:
        return None
    lo = [p for p in pts if p[0] <= particles]
    hi = [p for p in pts if p[0] >= particles]
    if not lo:
        return hi[0][1], len(pts)
    if not hi:
        return lo[-1][1], len(pts)
    (n0, r0), (n1, r1) = lo[-1], hi[0]
    if n1 == n0:
        return r0, len(pts)
    w = math.log(particles / n0) / math.log(n1 / n0)
    return r0 + w * (r1 - r0), len(pts)


def _settings(scene, sets: dict, precision: str) -> dict | None:
    """``sets`` parsed by the scene's Params (resolution aside) with the precision, for
    comparing a request with a row's settings; None if a value does not parse."""
    specs = scene.all_parameters()
    try:
        parsed = {k: specs[k].parse(k, v) for k, v in sets.items() if k != "resolution"}
    except (KeyError, UserError):
        return None
    return {"set": _norm(parsed), "precision": precision}


def _matches(scene, model: GroupModel, settings: dict) -> bool:
    return _settings(scene, model.settings["set"], model.settings["precision"]) == settings


def target_candidates(models: list[GroupModel], target: float, scene_name: str,
                      t_end: float, rate: float, startup: float) -> list[dict]:
    """Per fitted variant whose error falls with dx: the coarsest resolution whose predicted
    error meets ``target``, its particles (the scene built there) and its predicted time
    (the variant's rows: steps against dx, steady rate, start-up; ``rate`` and ``startup``,
    this machine's, where the rows recorded none); cheapest first."""
    from tisph.app.runner import RunOptions, make_scene

    out = []
    for m in models:
        if not m.converging or not m.length:
            continue
        dx_need = m.error.solve(target)
        res = max(1, math.ceil(m.length / dx_need - 1e-9))
        opts = RunOptions(precision=m.settings["precision"], t_end=t_end,
                          sets={**m.settings["set"], "resolution": res}, progress=False,
                          render=False)
        try:
            sc, _ = make_scene(scene_name, opts)
            built = sc.build()
        except (UserError, ValueError) as exc:
            out.append({"variant": m.variant, "resolution": res, "refused": str(exc)})
            continue
        n, dx = len(built.particles["x"]), float(built.dx)
        seconds = m.predicted_seconds(n, dx)
        if seconds is None and m.steps is not None:
            seconds = startup + n * m.steps(dx) * t_end / rate
        out.append({"variant": m.variant, "resolution": res, "dx": dx, "particles": n,
                    "predicted_error": m.error(dx), "seconds": seconds,
                    "extrapolated": not (m.error.x_range[0] <= dx <= m.error.x_range[1]),
                    "fit": {"C": m.error.C, "p": m.error.p, "runs": m.error.n}})
    return sorted(out, key=lambda c: (c.get("seconds") is None, c.get("seconds") or 0.0))


def estimate(scene_name: str, *, resolution: float | None = None,
             particles: str | None = None, sets: dict | None = None,
             t_end: float | None = None, precision: str = "f32", arch: str = "cpu",
             threads: int | None = None, target: float | None = None,
             rows: list[str] | None = None, min_seconds: float = 1.0,
             init_from: str | Path | None = None) -> dict:
    """The estimate of one run, as a dict (what ``tisph estimate --json`` prints): particles,
    steps (``steps_exact`` when a fixed dt gives them exactly), particle-steps, predicted
    seconds and where they come from, the error model and its prediction, the target's
    candidates. ``rows``: sweep.json files (default: :data:`DEFAULT_ROWS`)."""
    from tisph.app.run_record import machine
    from tisph.app.runner import RunOptions, make_scene
    from tisph.base import backend

    if target is not None and not (isinstance(target, (int, float)) and target > 0):
        raise UserError(f"--target must be a positive error, got {target}", param="target")
    cur = backend.current()
    if threads is None and cur is not None and (cur["arch"], cur["precision"]) == \
            (arch, precision):
        threads = cur["threads"]
    opts = RunOptions(arch=arch, precision=precision, threads=threads, t_end=t_end,
                      resolution=resolution, particles=particles, sets=dict(sets or {}),
                      progress=False, render=False)
    scene, t_final = make_scene(scene_name, opts)
    try:
        built = scene.build()
    except ValueError as exc:
        raise UserError(f"scene {scene.name}: {exc}") from None
    n = len(built.particles["x"])
    # a run that starts from another run's state (--init-from) or from a state the scene
    # ships steps only from that state's time
    shipped = scene.initial_state_source(t_final) if init_from is None else None
    source = init_from if init_from is not None else shipped
    t_start = 0.0
    if source is not None:
        from tisph.app.init_from import load_source, require_before

        t_start = load_source(source)[2]  # refused in one line if missing or corrupt
        require_before(source, t_start, t_final)
    span = t_final - t_start
    cal = calibrate(scene, opts, span, min_seconds=min_seconds, source=source)
    steps = fixed_dt_steps(span, cal["dt"]) if cal["exact"] else \
        math.ceil(span / cal["dt"] - 1e-9)
    paths = [Path(p) for p in rows] if rows else \
        [Path(p) for pat in DEFAULT_ROWS for p in sorted(glob.glob(pat))]
    all_rows, used = load_rows(paths)
    cpu = machine()["cpu"]
    rec = recorded_rate(all_rows, scene.name, precision, arch, threads, n, cpu)
    rate, source = (rec[0], f"recorded steady rate of this CPU ({rec[1]} rows)") if rec else \
        (cal["rate"], f"calibration ({cal['calibration_steps']} steady steps in "
                      f"{cal['calibration_seconds']:.1f} s)")
    if rec and not 1 / RECORDED_AGREEMENT <= cal["rate"] / rec[0] <= RECORDED_AGREEMENT:
        source += (f"; this machine's calibration reads {cal['rate'] / 1e6:.3g} M, "
                   f"{cal['rate'] / rec[0]:.2g}x it: the rows may be of older code or of "
                   "another machine of this name")
    seconds = cal["startup_seconds"] + n * steps / rate
    models = [m for (s, te, _), m in fit_all(all_rows).items()
              if s == scene.name and abs(te - t_final) <= 1e-9 * max(1.0, t_final)]
    settings = _settings(scene, opts.sets, precision)
    mine = next((m for m in models if _matches(scene, m, settings) and m.error is not None),
                None)
    out = {
        "scene": scene.name, "t_end": t_final, "t_start": t_start, "start_from": shipped,
        "init_from": None if init_from is None else str(init_from),
        "resolution": scene.params.get("resolution"),
        "precision": precision, "arch": arch, "threads": threads, "cpu": cpu,
        "particles": n, "dx": float(built.dx), "dt": cal["dt"],
        "dt_limited_by": cal["dt_limited_by"], "dt_criteria": cal["criteria"],
        "v_ref": cal["v_ref"], "steps": steps, "steps_exact": cal["exact"],
        "particle_steps": n * steps, "startup_seconds": cal["startup_seconds"],
        "rate": rate, "rate_source": source, "calibration_rate": cal["rate"],
        "seconds": seconds, "rows_from": [str(p) for p in used],
        "error_model": None, "predicted_error": None, "target": target, "candidates": [],
    }
    if mine is not None:
        e = mine.error
        out["error_model"] = {"variant": mine.variant, "metric": mine.rows[0].get("metric"),
                              "C": e.C, "p": e.p, "runs": e.n, "spread": e.spread,
                              "dx_range": list(e.x_range)}
        out["error_model"]["converging"] = mine.converging
        out["predicted_error"] = e(float(built.dx)) if mine.converging else None
    if target is not None:
        out["candidates"] = target_candidates(models, float(target), scene_name, t_final,
                                              rate, cal["startup_seconds"])
    return out


def format_estimate(e: dict) -> str:
    """The estimate in one screen."""
    crit = ", ".join(f"{k} {v:.3g}" for k, v in e["dt_criteria"].items())
    how = "exact: fixed dt" if e["steps_exact"] else \
        f"{e['dt_limited_by']}-limited at |v| = {e['v_ref']:g}"
    lines = [
        f"{e['scene']}: resolution {e['resolution']}, t_end {e['t_end']:g}, {e['precision']}, "
        f"{e['arch']}, threads {e['threads'] or 'default'}; {e['cpu']}",
        *([f"  start           t = {e['t_start']:g}, the state the scene ships "
           f"({e['start_from']})"] if e.get("start_from") else []),
        *([f"  start           t = {e['t_start']:g}, the state of {e['init_from']}"]
          if e.get("init_from") else []),
        f"  particles       {e['particles']:,} (dx {e['dx']:.4g})",
        f"  time step       {e['dt']:.4g} ({how}; criteria: {crit})",
        f"  steps           {e['steps']:,}{'' if e['steps_exact'] else ' (about)'}",
        f"  particle-steps  {e['particle_steps']:.4g}",
        f"  wall time       ~{duration_text(e['seconds'])} = start-up "
        f"{e['startup_seconds']:.1f} s + "
        f"{e['particle_steps']:.3g} at {e['rate'] / 1e6:.3g} M particle-steps/s "
        f"({e['rate_source']})",
    ]
    m = e["error_model"]
    if m is not None and e["predicted_error"] is None:
        lines.append(f"  error           not predicted: the study's {m['metric']} does not "
                     f"fall at every refinement over its {m['runs']} runs (variant "
                     f"{m['variant']}, slope {m['p']:.2f}: no order of convergence)")
    elif m is not None:
        lines.append(f"  error           {m['metric']} ≈ {e['predicted_error']:.3g} "
                     f"(fit {m['C']:.3g}·dx^{m['p']:.2f} over {m['runs']} runs, "
                     f"dx {m['dx_range'][0]:.3g}–{m['dx_range'][1]:.3g}, spread "
                     f"×{m['spread']:.2f}; variant {m['variant']})")
    elif e["rows_from"]:
        lines.append("  error           no fitted rows for these settings at this t_end in "
                     + ", ".join(e["rows_from"]))
    else:
        lines.append("  error           no sweep rows (run a sweep, or give --rows "
                     "sweep.json)")
    if e["target"] is not None:
        if not e["candidates"]:
            lines.append(f"  target {e['target']:g}: no fitted variant of this scene at this "
                         "t_end whose error falls with dx")
        for i, c in enumerate(e["candidates"]):
            mark = "cheapest" if i == 0 else "        "
            if "refused" in c:
                lines.append(f"  target {e['target']:g} {mark} {c['variant']}: resolution "
                             f"{c['resolution']} refused ({c['refused']})")
                continue
            lines.append(f"  target {e['target']:g} {mark} {c['variant']}: resolution "
                         f"{c['resolution']}, {c['particles']:,} particles, predicted error "
                         f"{c['predicted_error']:.3g}, ~{duration_text(c['seconds'])}"
                         f"{' (extrapolated)' if c['extrapolated'] else ''}")
    return "\n".join(lines)


def estimate_main(argv: list[str]) -> int:
    from tisph.app.cliparse import Parser
    from tisph.base.params import parse_assignments

    p = Parser(prog="tisph estimate", description="What a run will cost, before it runs.")
    p.add_argument("scene")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--resolution", type=float)
    g.add_argument("--particles")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    p.add_argument("--t-end", type=float)
    p.add_argument("--init-from", metavar="RUN_DIR", help="the run starts from this run's "
                   "state: steps are counted from its time, and the calibration starts there")
    p.add_argument("--precision", default="f32", choices=["f32", "f64"])
    p.add_argument("--arch", default="cpu", choices=["cpu", "gpu", "cuda", "vulkan", "metal"])
    p.add_argument("--threads", type=int)
    p.add_argument("--target", type=float, help="the error to reach: the cheapest resolution "
                   "and variant the sweep rows predict to meet it")
    p.add_argument("--rows", action="append", help="a sweep.json to fit (repeatable; default: "
                   + ", ".join(DEFAULT_ROWS) + ")")
    p.add_argument("--calibration-seconds", type=float, default=1.0,
                   help="the least time the calibration's steady window runs")
    p.add_argument("--json", action="store_true", help="print the estimate as JSON")
    a = p.parse_args(argv)
    if a.threads is not None and a.threads < 1:
        raise UserError(f"--threads must be >= 1, got {a.threads}")
    if not a.calibration_seconds > 0:
        raise UserError("--calibration-seconds must be positive")
    e = estimate(a.scene, resolution=a.resolution, particles=a.particles,
                 sets=parse_assignments(a.set), t_end=a.t_end, precision=a.precision,
                 arch=a.arch, threads=a.threads, target=a.target, rows=a.rows,
                 min_seconds=a.calibration_seconds, init_from=a.init_from)
    print(json.dumps(e, indent=2, default=str) if a.json else format_estimate(e))
    return 0
