"""Table 1 of Ting et al. (2006): mean reattachment length at the paper's three particle
counts, standard SPH (no SPS, no wall functions) and SPH + Smagorinsky + wall functions.

Each row is one `python -m tisph bfs --particles P` run (checkpointed: a killed row resumes
with `python -m tisph resume benchmarks/runs/<row>`). Writes
benchmarks/results/bfs_table1.json (rows: particles, sps, wall_function,
reattachment_length, reattachment_interval, steps, wall_seconds, arch, ...) and
benchmarks/results/bfs_table1.md, in the form of the paper's Table 1 with the reference rows.

    python benchmarks/bfs_table1.py --rows 40k [--t-end 30] [--arch cpu] [--models both]
    python benchmarks/bfs_table1.py --rows default --t-end 40 --models on [--set NAME=VALUE]
"""

import argparse
import json
import platform
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))

RESULTS = HERE / "results" / "bfs_table1.json"
HEADER = """Each tisph row is one run of `python -m tisph bfs`; the extras in brackets are its
`--set` options. 40k rows: `python benchmarks/bfs_table1.py --rows 40k --models on|off --t-end 30
[--set NAME=VALUE ...]` (averaging from the steadiness check, t ≈ 16–30); 13k rows (the default
resolution, 30 across H2): `python -m tisph bfs --t-end 40 [--set ...]`, now also
`python benchmarks/bfs_table1.py --rows default --t-end 40 --models on [--set ...]`. Rows marked
inflow_turbulence=0 and the unmarked 43349 row ran with older code (before the volume relaxation
and the physical inflow band); rows with turbulence_min_length=0.2 and the 13k rows with
filter_length ran with the code of 2026-12-12. ±95 % is the batch-means interval. Mixing
diagnostics for the same runs: `bfs_diagnostics.md`.

The filter_length=0.3 rows (13k, 43k, 160k) all ran with code 3ee3067. The 160k row started as
`python -m tisph bfs --particles 160k --t-end 30 --set turbulence_min_length=0.2
--set filter_length=0.3 --set dt_viscous=0.25` and was cut to t = 25 with
`python -m tisph resume RUN --t-end 25` (averaging 14–25 from the steadiness check); its wall
time includes about 25 minutes of CPU shared with tests and CI. dt_viscous=0.25 (stable bound
0.30–0.35, `viscous_dt_limit.md`) because a fixed filter width makes the 160k step
viscous-limited; the 13k and 43k rows are CFL-limited either way. Over one common window
(`python benchmarks/bfs_window.py RUN... --from 16 --to 25`): 6.39 ± 0.35 (43k), 7.35 ± 0.51
(160k).

Longer averages (session of 2026-12-12 afternoon, same code 3ee3067 in a worktree): copies of
the 43k and 160k runs were continued with `python -m tisph resume RUN --t-end 40` and
`--t-end 35` (rows marked "resumed"; added with `python benchmarks/bfs_table1.py --add-run RUN
--preset 40k|160k --note ...`). The steadiness check, re-run on the longer probe records, put
the averaging start at t = 20 (43k) and 16.55 (160k): 6.77 ± 0.16 and 7.23 ± 0.24, 6.8 %
apart. Over common windows (`bfs_window.py`): t 14–35 6.59 / 7.22, 16–35 6.58 / 7.21,
20–35 6.77 / 7.25, 25–35 6.88 / 7.10; the early window 14–25 (6.42 / 7.31) was the low one
at 43k, whose instantaneous x_R/h swings 6.2–7.6 over 2–6 time units. The 160k extension's
wall time includes about 20 minutes paused (SIGSTOP, while benchmarks ran) and CPU shared with
tests.

The same 43k row with today's code (`9fdfbaf`: strain rate summed in the density pass, one
division per pair term), in one uninterrupted run: `python benchmarks/bfs_table1.py --rows 40k
--models on --t-end 40 --set filter_length=0.3` gave 6.72 ± 0.18 (averaging 20–40) in
1,132 s, against 6.77 ± 0.16 for the resumed run with 3ee3067: 7.6 % below the 160k row.
"""


def row_from_summary(s: dict, particles: str, models: bool, out: Path, extra: list) -> dict:
    return {"particles": s["particles"], "preset": particles, "sps": models,
            "wall_function": models, "reattachment_length": s.get("reattachment_length"),
            "reattachment_interval": s.get("reattachment_interval"),
            "averaging_window": s.get("metrics", {}).get("averaging_window"),
            "density_variation": s.get("density_variation"),
            "mass_flux_balance": s.get("mass_flux_balance"),
            "steps": s["steps"], "sim_time": s["sim_time"], "wall_seconds": s["wall_seconds"],
            "particle_steps_per_second": s["particle_steps_per_second"],
            "arch": s["arch"], "precision": s["precision"], "run_dir": str(out.relative_to(ROOT)),
            "extra": extra}


def existing_row(run_dir: Path, preset: str, note: str) -> dict:
    """A row from a finished run directory (e.g. one extended with ``tisph resume --t-end``):
    its ``--set`` options are read from scene.json and listed with ``note``."""
    s = json.loads((run_dir / "summary.json").read_text())
    params = json.loads((run_dir / "scene.json").read_text())["params"]
    from tisph.cases.bfs import BackwardFacingStep

    defaults = {k: p.default for k, p in BackwardFacingStep.all_parameters().items()}
    skip = {"resolution", "t_end"}
    extra = [f"{k}={v}" for k, v in sorted(params.items())
             if k in defaults and k not in skip and v != defaults[k]
             and k not in ("sps", "wall_function")]
    if note:
        extra.append(note)
    models = bool(params.get("sps", True)) and bool(params.get("wall_function", True))
    return row_from_summary(s, preset, models, run_dir.resolve(), extra)


def run_row(particles: str, models: bool, t_end: float, arch: str, extra: list) -> dict:
    tag = f"bfs_{particles}_{'sps_wf' if models else 'standard'}" + "".join(
        "_" + e.replace("=", "") for e in extra)
    out = HERE / "runs" / tag
    sets = [] if models else ["--set", "sps=off", "--set", "wall_function=off"]
    for s in extra:
        sets += ["--set", s]
    if (out / "summary.json").exists():
        s = json.loads((out / "summary.json").read_text())
    else:
        if (out / "checkpoint.h5").exists():
            cmd = [sys.executable, "-m", "tisph", "resume", str(out), "--quiet"]
        else:
            size = [] if particles == "default" else ["--particles", particles]
            cmd = [sys.executable, "-m", "tisph", "bfs", *size, "--arch",
                   arch, "--t-end", str(t_end), "--out", str(out), "--force", "--quiet",
                   "--no-movie", "--checkpoint-interval", "120"] + sets
        print("running:", " ".join(cmd), flush=True)
        subprocess.run(cmd, check=True, cwd=ROOT)
        s = json.loads((out / "summary.json").read_text())
    return row_from_summary(s, particles, models, out, extra)


def markdown(rows: list) -> str:
    from tisph.analysis.references import table1_reference_rows

    lines = ["| Case | N | L = x_R/h | ±95 % | steps | wall s | arch |",
             "|---|---|---|---|---|---|---|"]
    for r in table1_reference_rows(only_table1=True):
        lines.append(f"| {r['case']} | {r['N'] or ''} | {r['L_over_h']:.2f} | "
                     f"{r['uncertainty'] or ''} | | | |")
    for r in rows:
        name = "tisph SPH + Smagorinsky + wall functions" if r["sps"] else "tisph standard SPH"
        if r.get("extra"):
            name += " (" + ", ".join(r["extra"]) + ")"
        ci = r.get("reattachment_interval")
        lines.append(f"| {name} | {r['particles']} | {r['reattachment_length']:.2f} | "
                     f"{'' if ci is None else f'{ci:.2f}'} | {r['steps']} | "
                     f"{r['wall_seconds']:.0f} | {r['arch']} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rows", default="40k", help="comma list of presets: 40k,160k,360k, "
                    "or default (the scene's default resolution, 30 across H2)")
    ap.add_argument("--models", default="both", choices=["both", "on", "off"])
    ap.add_argument("--t-end", type=float, default=30.0)
    ap.add_argument("--arch", default="cpu")
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--add-run", type=Path, help="add the row of this finished run directory "
                    "instead of running (with --preset and --note)")
    ap.add_argument("--preset", default="", help="--add-run: the row's preset label")
    ap.add_argument("--note", default="", help="--add-run: appended to the row's options")
    a = ap.parse_args()
    old = json.loads(RESULTS.read_text())["rows"] if RESULTS.exists() else []
    rows = []
    jobs = ([(None, None)] if a.add_run else
            [(p, m) for p in a.rows.split(",")
             for m in {"both": (False, True), "on": (True,), "off": (False,)}[a.models]])
    for p, models in jobs:
        r = (existing_row(a.add_run, a.preset, a.note) if a.add_run
             else run_row(p, models, a.t_end, a.arch, a.set))
        old = [o for o in old if not (o["preset"] == r["preset"] and o["sps"] == r["sps"]
                                      and o.get("extra", []) == r["extra"])]
        rows.append(r)
        allrows = sorted(old + rows, key=lambda o: (o["particles"], o["sps"]))
        RESULTS.parent.mkdir(parents=True, exist_ok=True)
        RESULTS.write_text(json.dumps({"command": " ".join(sys.argv), "machine":
                                       platform.platform(), "date":
                                       time.strftime("%Y-%m-%d %H:%M"),
                                       "rows": allrows}, indent=2))
        RESULTS.with_suffix(".md").write_text(
            f"Last command: `{' '.join(sys.argv)}`, machine {platform.platform()}\n\n"
            + HEADER + "\n" + markdown(allrows))
        print(json.dumps(r), flush=True)


if __name__ == "__main__":
    main()
