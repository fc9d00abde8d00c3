"""``python -m tisph bench accuracy [--scenes ...] [--quick] [--out DIR]``: what accuracy costs.

Each scene declares its ladder (``Scene.accuracy_ladder``): four or more resolutions and
variants that trade accuracy for time (kernel, h/dx, wall treatment, δ-SPH, f32/f64, SPS and
wall functions); by default every scene that declares one runs. The ladders become a sweep
spec (:func:`accuracy_spec`; ``--write-spec`` writes it, as ``benchmarks/specs/accuracy*.toml``
are), the sweep runs it on Dask (:mod:`tisph.app.sweep`), and the shared report module
(:mod:`tisph.app.report`) turns its rows into ``accuracy.csv``, ``accuracy.md`` (the observed
order per scene, the fits per variant), ``accuracy.json`` and ``accuracy.png`` (error against
steady and total seconds, log–log, Pareto front drawn). Per run: particles, steps, seconds,
steady particle-steps/s and the error against the scene's reference (analytic; Ghia et al.;
for the BFS its reference reattachment length, ``Scene.reference_error``).
"""

import json
from pathlib import Path

from tisph.app.report import pareto
from tisph.base.errors import UserError

__all__ = ["accuracy_spec", "add_study_options", "bench_main", "ladder", "pareto",
           "read_study", "run_study", "scene_ladder", "spec_toml", "write_study"]


def scene_ladder(scene: str, quick: bool):
    """The scene's declared :class:`~tisph.cases.base.AccuracyLadder`; UserError if none."""
    from tisph.cases import get_scene

    lad = get_scene(scene).accuracy_ladder(quick)
    if lad is None:
        raise UserError(f"bench accuracy: scene {scene!r} has no accuracy ladder (a scene "
                        "declares one with its accuracy_ladder classmethod)")
    return lad


def ladder(scene: str, quick: bool) -> list[dict]:
    """Runs for one scene: the resolution ladder, then the variants at the second rung."""
    lad = scene_ladder(scene, quick)
    return [{**r, "metric": lad.metric} for r in lad.runs(scene)]


def accuracy_spec(scenes: list[str], quick: bool) -> dict:
    """The sweep spec of the scenes' ladders (the source of ``benchmarks/specs/accuracy*.toml``):
    one ``[[runs]]`` block a variant, its resolutions a grid, its precision the variant's, the
    ladder's metric and label on every row."""
    blocks: list[dict] = []
    for scene in scenes:
        lad = scene_ladder(scene, quick)
        for run in lad.runs(scene):
            prec = run["precision"] or "f32"
            last = blocks[-1] if blocks else None
            if last is not None and last["scenes"] == [scene] and \
                    last["variant"] == run["variant"] and last["set"] == run["set"] and \
                    last["grid"].get("precision", ["f32"]) == [prec]:
                last["grid"]["resolution"].append(run["resolution"])
                continue
            grid = {"resolution": [run["resolution"]]}
            if prec != "f32":
                grid["precision"] = [prec]
            blocks.append({"scenes": [scene], "t_end": run["t_end"], "metric": lad.metric,
                           "variant": run["variant"], "set": dict(run["set"]), "grid": grid})
    return {"name": "accuracy-quick" if quick else "accuracy", "report": "accuracy",
            "runs": blocks}


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)  # TOML takes UTF-8 as it is
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"no TOML form for {type(v).__name__}")


def spec_toml(spec: dict, header: str) -> str:
    """``spec`` (top-level scalars and a ``runs`` list of flat blocks) as TOML text."""
    lines = [f"# {ln}" if ln else "#" for ln in header.splitlines()]
    lines += [f"{k} = {_toml_value(v)}" for k, v in spec.items() if k != "runs"]
    for block in spec.get("runs", []):
        lines += ["", "[[runs]]"] + [f"{k} = {_toml_value(v)}" for k, v in block.items()]
    return "\n".join(lines) + "\n"


def add_study_options(ap, threads: int, workers: int, report_only: bool = False) -> None:
    """The options every benchmark study run as a sweep takes (``benchmarks/*.py``): threads
    per run, runs at a time or a scheduler, the sweep's folder, and ``--write-spec``; with
    ``report_only``, also ``--report-only`` (the study's Markdown again from the rows its
    JSON holds, :func:`read_study`, for rows too costly to measure again)."""
    ap.add_argument("--threads", type=int, default=threads, help="CPU threads of each run")
    ap.add_argument("--workers", type=int, default=workers,
                    help="runs at a time (LocalCluster)")
    ap.add_argument("--scheduler", help="a Dask scheduler's address instead")
    ap.add_argument("--runs", type=Path, help="the sweep's folder (default: a temporary one "
                    "outside the repository); a rerun skips what it holds")
    ap.add_argument("--write-spec", type=Path, help="write the study's spec, run nothing")
    if report_only:
        ap.add_argument("--report-only", action="store_true", help="run nothing: write the "
                        "Markdown again from the rows of the study's JSON (--out)")


def _scenes_from(study: dict, folder: Path) -> dict:
    """``study`` with every relative ``.py`` scene path taken from ``folder`` (absolute)."""
    def fix(scenes):
        return [str((folder / s).resolve()) if s.endswith(".py") and not Path(s).is_absolute()
                else s for s in scenes]

    out = dict(study)
    if "scenes" in out:
        out["scenes"] = fix(out["scenes"])
    if "runs" in out:
        out["runs"] = [{**b, "scenes": fix(b["scenes"])} if "scenes" in b else b
                       for b in out["runs"]]
    return out


def run_study(study: dict, a, script: str, about: str = "",
              scene_dir: Path | None = None) -> list[dict] | None:
    """With ``--write-spec``: write the study's spec there and return None. Otherwise run it
    as a sweep (in ``--runs`` or a temporary folder) and return the sweep's rows.

    ``about``: lines the spec's header comment adds below the line naming the script.
    ``scene_dir``: the folder the written spec lives in; a ``.py`` scene path in the study
    is relative to it, as a spec file's are to the file, and is made absolute for the run
    (a study given as a dict is otherwise read relative to the working directory)."""
    import tempfile

    from tisph.app.sweep import sweep

    if a.write_spec:
        header = f"Generated by python {script} --write-spec FILE" + \
            (f"\n{about}" if about else "")
        a.write_spec.write_text(spec_toml(study, header))
        return None
    if scene_dir is not None:
        study = _scenes_from(study, Path(scene_dir))
    runs = a.runs or Path(tempfile.mkdtemp(prefix=f"tisph_{study['name']}_"))
    r = sweep(study, out=runs, threads_per_run=a.threads,
              workers=None if a.scheduler else a.workers, scheduler=a.scheduler)
    print(r.line())
    return r.rows


def write_study(out: Path, rows: list[dict], stamp: str, markdown: str, **extra) -> None:
    """A study's rows as ``OUT.json`` ({date, the ``extra`` fields, rows}) and its table as
    ``OUT.md``."""
    out.parent.mkdir(parents=True, exist_ok=True)  # a new --out folder, after hours of runs
    out.with_suffix(".json").write_text(json.dumps({"date": stamp, **extra, "rows": rows},
                                                   indent=1))
    out.with_suffix(".md").write_text(markdown)
    print(f"wrote {out.with_suffix('.md')}")


def read_study(out: Path) -> dict:
    """What :func:`write_study` wrote to ``OUT.json`` (its date, extra fields and rows);
    UserError (one line) when it is missing or holds no rows."""
    path = Path(out).with_suffix(".json")
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise UserError(f"{path} not found: run the study first") from None
    except (OSError, ValueError) as exc:
        raise UserError(f"{path} is not a study's rows ({type(exc).__name__})") from None
    if not isinstance(data, dict) or not isinstance(data.get("rows"), list):
        raise UserError(f"{path} is not a study's rows (no rows list)")
    return data


def rewrite_study_report(out: Path, markdown, command: str) -> None:
    """``--report-only``: ``OUT.md`` again from the rows of ``OUT.json`` (:func:`read_study`),
    by ``markdown(rows, date, command, note)``; ``command`` stands for a JSON that names
    none."""
    data = read_study(out)
    text = markdown(data["rows"], data["date"], data.get("command") or command,
                    data.get("note"))
    Path(out).with_suffix(".md").write_text(text)
    print(f"wrote {Path(out).with_suffix('.md')}")


def spec_header(quick: bool) -> str:
    flag = " --quick" if quick else ""
    return (f"Generated from the scenes' accuracy ladders (Scene.accuracy_ladder) by\n"
            f"  python -m tisph bench accuracy{flag} --write-spec FILE\n"
            "do not edit: change a scene's ladder and regenerate. Run it with\n"
            f"  python -m tisph sweep benchmarks/specs/{accuracy_spec([], quick)['name']}.toml")


def bench_main(argv: list[str]) -> int:
    """``tisph bench accuracy``: the ladders' spec run as a sweep (one task a run, on a
    LocalCluster or ``--scheduler``), its rows turned into the accuracy report
    (:func:`tisph.app.report.write_accuracy`) in ``--out``; the run folders in ``--runs``
    (default OUT/runs), where a rerun skips what is finished."""
    from tisph.app.cliparse import Parser
    from tisph.app.report import write_accuracy
    from tisph.app.sweep import sweep

    p = Parser(prog="tisph bench", description="Benchmarks.")
    p.add_argument("what", choices=["accuracy"])
    p.add_argument("--scenes", default=None,
                   help="comma-separated (default: every scene with an accuracy ladder)")
    p.add_argument("--quick", action="store_true", help="small ladders, a few minutes")
    p.add_argument("--out", default="benchmarks/results/accuracy")
    p.add_argument("--runs", help="the sweep's folder: its rows and run folders "
                   "(default: OUT/runs)")
    p.add_argument("--workers", type=int, help="LocalCluster workers (default: CPUs over "
                   "--threads-per-run)")
    p.add_argument("--threads-per-run", type=int, default=1)
    p.add_argument("--scheduler", help="a Dask scheduler's address")
    p.add_argument("--write-spec", metavar="FILE",
                   help="write the ladders' sweep spec to FILE and run nothing")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--report-only", action="store_true",
                   help="run nothing: rewrite the report in --out from the rows its "
                        "accuracy.json holds")
    a = p.parse_args(argv)
    if a.report_only:
        return rewrite_report(Path(a.out))
    from tisph.cases import scenes as all_scenes

    if a.scenes is None:
        names = [s for s, cls in all_scenes().items() if cls.accuracy_ladder(a.quick)]
    else:
        names = [s.strip() for s in a.scenes.split(",") if s.strip()]
    for s in names:
        if s not in all_scenes():
            raise UserError(f"bench accuracy: unknown scene {s!r}")
        scene_ladder(s, a.quick)
    spec = accuracy_spec(names, a.quick)
    if a.write_spec:
        from tisph.services.io.atomic import write_text

        write_text(Path(a.write_spec), spec_toml(spec, spec_header(a.quick)))
        print(json.dumps({"spec": a.write_spec, "runs": len(spec["runs"])}))
        return 0
    out = Path(a.out)
    spec["report"] = None
    command = "python -m tisph bench " + " ".join(argv)
    r = sweep({k: v for k, v in spec.items() if v is not None},
              out=a.runs or out / "runs", workers=a.workers,
              threads_per_run=a.threads_per_run, scheduler=a.scheduler,
              progress=not a.quiet, command=command)
    for row in r.rows:
        print(f"{row['scene']:13s} {row['variant']:32s} res={row['resolution']!s:<4s} "
              f"N={row['particles']!s:<7s} {row['status']:8s} {row['metric']}="
              f"{row['error'] if row['error'] is not None else 'n/a'}", flush=True)
    if not any(row["status"] in ("done", "resumed", "skipped") for row in r.rows):
        raise UserError("bench accuracy: no run completed")
    write_accuracy(out, r.rows, command)
    print(json.dumps({"out": str(out), "runs": len(r.rows), "sweep": r.line()}))
    return 0


def rewrite_report(out: Path) -> int:
    """The accuracy report of ``out`` written again from the rows and command of its
    ``accuracy.json`` (new report parts for a committed study, without rerunning it)."""
    from tisph.app.report import write_accuracy

    path = out / "accuracy.json"
    try:
        data = json.loads(path.read_text())
        rows, command = data["rows"], data["command"]
    except FileNotFoundError:
        raise UserError(f"bench accuracy --report-only: {path} not found; run the study "
                        "first (without --report-only)") from None
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise UserError(f"bench accuracy --report-only: {path} is not an accuracy report's "
                        f"rows ({type(exc).__name__}); rerun the study") from None
    write_accuracy(out, rows, command)
    print(json.dumps({"out": str(out), "runs": len(rows), "rewritten": True}))
    return 0
