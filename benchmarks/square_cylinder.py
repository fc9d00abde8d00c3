"""The square cylinder in a channel at Re = 100 (``examples/square_cylinder.py``) over
resolutions: the Strouhal number St and the mean drag coefficient C_D against Breuer et al.
2000, and whether they converge with the particles across D.

    python benchmarks/square_cylinder.py --runs DIR                  # 10 / 14 / 20 across D
    python benchmarks/square_cylinder.py --runs DIR --resolutions 10 14
    python benchmarks/square_cylinder.py --write-spec benchmarks/specs/square_cylinder.toml
    python benchmarks/square_cylinder.py --report-only               # Markdown from the JSON

The study is a sweep (``tisph.sweep``: one Dask task a run, each ``python -m tisph
examples/square_cylinder.py --resolution N --t-end 100``), as
``benchmarks/specs/square_cylinder.toml`` writes it; a rerun skips every run whose folder in
``--runs`` holds a complete result and resumes one cut off from its checkpoint. Each run is
cold and averages over the second half of its run (the scene's default window, t = 50–100
D/U_max, about seven shedding periods). The cost grows as N³ (particles N², steps N): 10
across took 1,216 s on one thread of a 2-core machine, so the three rows take about four
CPU-hours. Writes ``benchmarks/results/square_cylinder.{json,md}``: the sweep's rows, and
the table laid out by the shared report module (:mod:`tisph.app.report`), the convergence
of St and C_D by :func:`tisph.app.report.grid_convergence`. ``--report-only`` runs nothing
and writes the Markdown again from the rows the JSON holds (the committed row was measured
with a single ``python -m tisph examples/square_cylinder.py`` run; the JSON's ``command``
and ``note`` say how).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
SPECS = ROOT / "benchmarks" / "specs"
#: the scene file, relative to the spec's folder (``benchmarks/specs``), as a spec names it
SCENE = "../../examples/square_cylinder.py"
#: Breuer et al. 2000 at Re = 100, blockage 1/8: the example's REFERENCE
REFERENCE = {"strouhal": 0.139, "cd_mean": 1.40}
#: the agreement the example expects at its default 10 across D
TOLERANCE = 0.15
OK = ("done", "resumed", "skipped")
ABOUT = "Each row's wall seconds are those of its own machine (last column)."
SET_UP = (
    "Blockage D/H = 1/8, parabolic inflow, Re = U_max D/ν = 100, coefficients on U_max and "
    "D, as Breuer, Bernsdorf, Zeiser & Durst 2000 (Int. J. Heat Fluid Flow 21:186). Channel "
    "5 D upstream and 15 D downstream of the cylinder centre (theirs: 12.5 D and 37.5 D); "
    "h = 1.6 dx; St and C_D averaged over the window, the second half of the run, after the "
    "shedding has set in (t = 50–100 D/U_max at t_end = 100, about seven shedding periods).")
REFERENCE_TEXT = (
    "The reference values are Breuer et al.'s St(Re) and C_D(Re) at Re = 100. The paper "
    "gives both as figures only (no table), and the two numbers were not re-read from those "
    "figures for this table (the paper was not at hand): read them as ±5 %. The set-up "
    "conventions they rest on (blockage 1/8, Re and the coefficients on the peak inflow "
    "speed U_max, a parabolic inflow) are the paper's Sec. 3.1. The example expects 15 % "
    "for St and C_D at 10 across D.",
    "The lift signal carries particle noise and acoustic waves (periods under one time "
    "unit); a count of mean crossings of the raw signal at 10 across D gave St = 0.198, the "
    "spectrum's peak the value in the table.")


def spec(resolutions: list[int], t_end: float = 100.0) -> dict:
    """The study as a sweep spec: the example at every resolution (particles across D), to
    ``t_end``, the row's error that of St."""
    return {"name": "square_cylinder", "t_end": float(t_end), "checkpoint_interval": 300.0,
            "runs": [{"scenes": [SCENE], "metric": "strouhal_error",
                      "grid": {"resolution": [int(n) for n in resolutions]}}]}


def _pct(v) -> str:
    """A relative error in per cent, signed, with a true minus sign."""
    return "–" if v is None else f"{100 * v:+.1f} %".replace("-", "−")


def _f(v, fmt: str) -> str:
    return "–" if v is None else format(v, fmt)


def machine(r: dict) -> str:
    """The row's CPU (or that none was recorded) and threads."""
    threads = r.get("threads")
    return (r.get("cpu") or "CPU not recorded") + \
        (f", {threads} thread{'s' if threads > 1 else ''}" if threads else "")


def _cells(r: dict) -> list[str]:
    head = [_f(r.get("resolution"), "d"), _f(r.get("particles"), ",d")]
    if r["status"] not in OK:
        return head + [f"{r['status']}: " + (r.get("message") or "no message")[:120]] + \
            ["–"] * 9
    m = r.get("metrics") or {}
    w = m.get("averaging_window") or [math.nan, math.nan]
    return head + [_f(m.get("strouhal"), ".4f"), _pct(m.get("strouhal_error")),
                   _f(m.get("cd_mean"), ".3f"), _pct(m.get("cd_error")),
                   _f(m.get("cl_rms"), ".3f"), _f(m.get("cl_amplitude"), ".3f"),
                   f"{w[0]:g}–{w[1]:g}", _f(r.get("steps"), ",d"),
                   _f(r.get("wall_seconds"), ",.0f"), machine(r)]


def convergence(rows: list[dict]) -> list[tuple[str, dict, list]]:
    """(quantity, :func:`tisph.app.report.grid_convergence` over the resolutions, the
    resolutions) for St and C_D, over the rows with a value (spacing: the row's dx, else
    1/resolution; the last row at a resolution wins)."""
    from tisph.app.report import grid_convergence

    out = []
    for key, what in (("strouhal", "St"), ("cd_mean", "C_D")):
        at = {r["resolution"]: r for r in rows
              if r["status"] in OK and (r.get("metrics") or {}).get(key) is not None}
        res = sorted(at)
        h = [at[n].get("dx") or 1.0 / n for n in res]
        out.append((what, grid_convergence(h, [at[n]["metrics"][key] for n in res]), res))
    return out


def markdown(rows: list[dict], stamp: str, command: str, note: str | None = None) -> str:
    """The study's Markdown: the set-up, one line a run, the convergence of St and C_D over
    the resolutions, and the reference's provenance."""
    from tisph.app.report import convergence_cells, markdown_table

    mine = sorted(rows, key=lambda r: r.get("resolution") or 0)
    out = ["# Square cylinder in a channel, Re = 100 (examples/square_cylinder.py)", "",
           SET_UP, "", f"`{command}` ({stamp}, f32). {note or ABOUT}", ""]
    out += markdown_table(
        ["across D", "particles", "St = f D/U_max (peak of the lift spectrum)", "error",
         "mean C_D", "error", "RMS lift C_L'", "lift amplitude (half the range)", "window",
         "steps", "wall s", "machine"], [_cells(r) for r in mine])
    out += ["", f"Reference: Breuer et al. 2000, St = {REFERENCE['strouhal']:.3f} and "
            f"C_D = {REFERENCE['cd_mean']:.2f}; the example's tolerance "
            f"{100 * TOLERANCE:.0f} %.", "",
            "Convergence over the resolutions: each quantity coarse to fine (particles "
            "across D in brackets), the successive differences, and where three "
            "resolutions exist the observed order p of f = f∞ + C dx^p through the three "
            "finest with its f∞ (`tisph.app.report.grid_convergence`).", ""]
    out += markdown_table(["quantity", "values", "successive differences", "observed order",
                           "f∞", "reading"],
                          [[what, *convergence_cells(c, ".4f" if what == "St" else ".3f", res)]
                           for what, c, res in convergence(rows)])
    out += ["", REFERENCE_TEXT[0], "", REFERENCE_TEXT[1]]
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    from tisph.app.bench import add_study_options, rewrite_study_report, run_study, write_study

    argv = sys.argv[1:] if argv is None else list(argv)
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--resolutions", type=int, nargs="+", default=[10, 14, 20],
                    help="particles across D")
    ap.add_argument("--t-end", type=float, default=100.0)
    ap.add_argument("--out", type=Path, default=RESULTS / "square_cylinder")
    add_study_options(ap, threads=1, workers=2, report_only=True)
    a = ap.parse_args(argv)
    if a.report_only:
        rewrite_study_report(a.out, markdown, "python benchmarks/square_cylinder.py")
        return 0
    sweep_rows = run_study(spec(a.resolutions, a.t_end), a, "benchmarks/square_cylinder.py",
                           scene_dir=SPECS)
    if sweep_rows is None:
        return 0
    stamp = time.strftime("%Y-%m-%d %H:%M")
    command = " ".join(["python benchmarks/square_cylinder.py", *argv])
    write_study(a.out, sweep_rows, stamp, markdown(sweep_rows, stamp, command),
                command=command)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
