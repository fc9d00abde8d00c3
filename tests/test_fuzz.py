"""Parameter fuzzing (hypothesis): valid combinations of every scene's parameters either run
a few dozen steps with the instability watch silent (it looks at every step), or are refused
before they start with one line. A traceback, a trip of the watch, a refusal after the start
or of several lines fails.

CI's budget is small: ``TISPH_FUZZ_EXAMPLES`` drawn combinations per scene (default 1, about
5 s each: the kernels compile anew for each model) plus the wide-range BFS case, with
derandomised draws so a failure repeats. A scene's first draw is its simplest: the defaults
at the minimum resolution with a t_end under one step (the BFS then ends before the first
sample of its mean field: its metrics are null with a reason). ``benchmarks/fuzz_params.py``
runs a large budget over the wide ranges and records its results in
``benchmarks/results/fuzz_params.md``.
"""

import json
import math
import os

import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from tests.conftest import worker_threads
from tisph.app.fuzz import MAX_STEPS, Combination, combinations, try_combination
from tisph.cases import scenes

pytestmark = pytest.mark.fuzz

EXAMPLES = int(os.environ.get("TISPH_FUZZ_EXAMPLES", "1"))
THREADS = worker_threads()
SCENES = scenes()


def finite_numbers(obj) -> bool:
    """No NaN or infinity anywhere in a (JSON-like) summary."""
    if isinstance(obj, dict):
        return all(finite_numbers(v) for v in obj.values())
    if isinstance(obj, list):
        return all(finite_numbers(v) for v in obj)
    return not (isinstance(obj, float) and not math.isfinite(obj))


def check(combo: Combination) -> None:
    """Each outcome is "ran" or "refused" (exactly: no tolerance is involved). A run made
    at least one step and at most MAX_STEPS, and its summary holds no NaN/Inf; a metric it
    is too short for is null with a reason."""
    out = try_combination(combo, threads=THREADS)
    assert out.acceptable, f"{combo.command()}: {out.kind}: {out.message}"
    if out.kind == "refused":
        assert out.message and "\n" not in out.message
        return
    s = out.summary
    assert 1 <= s["steps"] <= MAX_STEPS
    assert finite_numbers(json.loads(json.dumps(s["metrics"])))
    for k, reason in s.get("metrics_null", {}).items():
        assert s["metrics"][k] is None and reason


@pytest.mark.parametrize("scene", sorted(SCENES))
@settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None,
          phases=(Phase.explicit, Phase.generate), suppress_health_check=list(HealthCheck))
@given(data=st.data())
def test_valid_combinations_run_or_are_refused_in_one_line(scene, data):
    check(data.draw(combinations(SCENES[scene]), label="combination"))


def test_the_issues_combination():
    """1 % background pressure, repulsive walls and the leapfrog at the coarsest BFS."""
    check(Combination("bfs", {"background_pressure": 0.01, "wall": "repulsive",
                              "integrator": "verlet"}, 6, 0.05))
