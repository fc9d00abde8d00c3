"""Parameter fuzzing with a large budget: hypothesis draws valid combinations of every
scene's parameters over the full ranges their specs allow (``tisph.app.fuzz``,
``wide=True``), runs each for at most a few dozen steps with the instability watch at every
step, and sorts the outcome: ran, refused in one line, or a finding (traceback, watch trip,
late or multi-line refusal). Each finding is then reduced greedily to the fewest changed
parameters that still give it. The report goes to ``benchmarks/results/fuzz_params.md``.

    python benchmarks/fuzz_params.py --minutes 10 --threads 1
"""

from __future__ import annotations

import argparse
import collections
import platform
import sys
import time
from pathlib import Path

from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tisph.app.fuzz import (  # noqa: E402
    MAX_STEPS,
    Combination,
    combinations,
    try_combination,
)
from tisph.base import backend  # noqa: E402
from tisph.cases import scenes  # noqa: E402


class _BudgetSpent(Exception):
    """Ends hypothesis's generation when the wall-clock budget is used up."""


def explore(seconds: float, threads: int) -> list[tuple[Combination, object]]:
    """Draw and run combinations until ``seconds`` have passed; every (combo, outcome)."""
    table = scenes()
    found: list = []
    deadline = time.perf_counter() + seconds
    strategy = st.sampled_from(sorted(table)).flatmap(
        lambda n: combinations(table[n], wide=True))

    @settings(max_examples=100000, deadline=None, database=None, phases=(Phase.generate,),
              suppress_health_check=list(HealthCheck))
    @given(combo=strategy)
    def run(combo):
        if time.perf_counter() > deadline:
            raise _BudgetSpent
        out = try_combination(combo, threads=threads)
        found.append((combo, out))
        print(f"{len(found):4d} {out.kind:12s} {out.seconds:5.1f}s {combo.command()}"
              + (f"  [{out.message[:120]}]" if not out.acceptable else ""), flush=True)

    try:
        run()
    except _BudgetSpent:
        pass
    return found


def reduce(combo: Combination, kind: str, threads: int) -> tuple[Combination, int]:
    """Drop changed parameters one by one while the same kind of finding remains."""
    sets, tries = dict(combo.sets), 0
    for key in list(sets):
        trial = Combination(combo.scene, {k: v for k, v in sets.items() if k != key},
                            combo.resolution, combo.t_end)
        tries += 1
        if try_combination(trial, threads=threads).kind == kind:
            sets = trial.sets
    return Combination(combo.scene, sets, combo.resolution, combo.t_end), tries


def report(found: list, reduced: list, seconds: float, threads: int) -> str:
    kinds = collections.Counter(o.kind for _, o in found)
    per = collections.defaultdict(collections.Counter)
    for c, o in found:
        per[c.scene][o.kind] += 1
    cols = ["ran", "refused", "unstable", "traceback", "late_refusal", "long_refusal"]
    lines = [
        "# Parameter fuzzing: valid combinations run, or are refused in one line",
        "",
        "`python benchmarks/fuzz_params.py --minutes "
        f"{seconds / 60:g} --threads {threads}` ({platform.machine()}, one Taichi CPU thread,"
        f" {len(found)} combinations in {seconds / 60:g} minutes; each run at most "
        f"{MAX_STEPS} steps with the watch at every step; the kernels compile anew for "
        "every model, about 5 s of each run).",
        "",
        "Drawn from the scene's own parameter specs over their full valid ranges: up to 4 "
        "parameters changed from their defaults, the resolution from its minimum to the "
        "minimum + 3, `--t-end` log-uniform from 1e-5 (under one step) to 1.",
        "",
        "## Outcomes",
        "",
        "| scene | " + " | ".join(cols) + " |",
        "|---|" + "---|" * len(cols),
    ]
    for scene in sorted(per):
        lines.append(f"| {scene} | " + " | ".join(str(per[scene][k]) for k in cols) + " |")
    lines.append("| all | " + " | ".join(str(kinds[k]) for k in cols) + " |")
    lines += ["", "## Findings (reduced to the fewest changed parameters that still give "
              "them)", ""]
    if not reduced:
        lines.append("None: every combination ran with the watch silent or was refused in "
                     "one line.")
    seen = set()
    for combo, out, small in reduced:
        key = (small.command(), out.kind)
        if key in seen:
            continue
        seen.add(key)
        lines.append(f"- **{out.kind}** `{small.command()}` (drawn as `{combo.command()}`): "
                     f"{out.message[:400]}")
    lines += ["", "## Refusals (one line each, before the run starts), by reason", ""]
    reasons = collections.Counter(_reason(o.message) for _, o in found if o.kind == "refused")
    for text, n in reasons.most_common():
        lines.append(f"- {n} × {text}")
    return "\n".join(lines) + "\n"


def _reason(message: str) -> str:
    """A refusal's message with the drawn numbers left out, to group alike refusals."""
    import re

    return re.sub(r"-?\d+(\.\d+)?(e-?\d+)?", "N", message)[:160]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=10.0, help="exploration budget")
    ap.add_argument("--reduce-minutes", type=float, default=3.0,
                    help="budget for reducing the findings")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", default=str(ROOT / "benchmarks/results/fuzz_params.md"))
    a = ap.parse_args(argv)
    backend.init("cpu", "f32", a.threads)
    found = explore(60.0 * a.minutes, a.threads)
    reduced, t_stop = [], time.perf_counter() + 60.0 * a.reduce_minutes
    for combo, out in found:
        if out.acceptable:
            continue
        small = combo
        if time.perf_counter() < t_stop:
            small, _ = reduce(combo, out.kind, a.threads)
        reduced.append((combo, out, small))
    text = report(found, reduced, 60.0 * a.minutes, a.threads)
    Path(a.out).write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
