"""``summary.json`` (``tisph/app/run_record.py``, ``docs/summary.md``): every metric once,
under ``metrics``, each one documented; every top-level field documented once in
``docs/summary.md``; the timing figures of a session on one clock, adding up."""

import re
import time
from pathlib import Path

import pytest

import tisph
from tisph.app.runner import RunOptions, run_sequence
from tisph.base import backend
from tisph.cases.channel import Poiseuille

DOC = Path(__file__).resolve().parents[1] / "docs" / "summary.md"
TINY = {"resolution": 8, "t_end": 0.02}  # 196 particles, 5 steps: start-up dominates

# the tests share the module's tiny run: one xdist worker takes them all
pytestmark = pytest.mark.xdist_group("summary")


def documented_fields() -> list[str]:
    """The field names of docs/summary.md's tables: the backticked names in each row's first
    cell (``| `arch`, `arch_actual` | ...``)."""
    names = []
    for line in DOC.read_text().splitlines():
        cells = line.split("|")
        if line.startswith("|") and len(cells) > 2 and "`" in cells[1]:
            names += re.findall(r"`([a-z_]+)`", cells[1])
    return names


@pytest.fixture(scope="module")
def tiny():
    return tisph.run("poiseuille", quiet=True, **TINY)


def test_each_metric_once_under_metrics_and_documented(tiny):
    """The poiseuille scene returns four metrics (l2_error, v_rms, u_max, u_max_exact): each
    appears under ``metrics`` and nowhere at the top level (0 of 4 there; the old layout
    copied all four), and each has its line in ``metrics_doc``. u_max_exact is the analytic
    start-up profile's peak at t = 0.02 (Morris et al. 1997 eq. 21, F = 8 ν U): about F t =
    8 (1/Re) t for t ≪ the viscous time, i.e. 8 × 0.2 × 0.02 = 0.032 (Re = 5 here; the
    series' wall correction is below 1e-4 of it at y = 0.5), to 1e-3 relative."""
    s = tiny.summary
    m = s["metrics"]
    assert set(m) == {"l2_error", "v_rms", "u_max", "u_max_exact"}
    assert not set(m) & set(s)
    assert set(m) <= set(s["metrics_doc"]) and all(s["metrics_doc"][k] for k in m)
    re_ = s["params"]["re"]
    assert m["u_max_exact"] == pytest.approx(8.0 / re_ * 0.02, rel=1e-3)


def test_every_top_level_field_is_documented_once(tiny):
    """docs/summary.md names each field of the summary once: this run's top-level fields, and
    those only a stopped, unstable or resumed run writes, are all in its tables, and no name
    is in two rows."""
    names = documented_fields()
    assert len(names) == len(set(names)), [n for n in names if names.count(n) > 1]
    rare = {"instability", "stopped", "signal", "resume", "error", "movie_missing",
            "metrics_null", "resumed_from"}
    assert set(tiny.summary) | rare <= set(names)


class SlowPoiseuille(Poiseuille):
    """The tiny Poiseuille run with 0.2 s more in its build (start-up) and 0.3 s more in its
    end-of-run analysis (after the last step)."""

    def build(self):
        time.sleep(0.2)
        return super().build()

    def finish(self, sim, run_dir, watch=None):
        time.sleep(0.3)
        return super().finish(sim, run_dir, watch)


def test_timing_figures_add_up_from_an_earlier_origin():
    """The command line's origin is the process start, before the imports; here it is 1 s
    before the call (``started``), as if the imports had taken 1 s. On one clock from that
    origin (o), with e1 the end of the first step, eN that of the last and S the summary:

        startup = e1 − o ≥ 1 + 0.2    (the second before the call, the build's sleep)
        steady  = eN − e1 ≥ 0
        finish  = S − eN ≥ 0.3        (the analysis' sleep comes after the last step)
        wall    = S − o  = startup + steady + finish ≤ T, the stopwatch from o to the return

    so startup + steady ≤ wall − 0.3. The old layout counted wall from the stepping loop
    (after the build) and put the analysis outside it: its wall fell 1.5 s short of this one
    and below its startup. Sleeps never return early; the only slack is on the upper side:
    T − wall is the return from the summary to the caller (no folder: nothing written),
    bounded here by 0.25 s on a busy machine, well below the 1.5 s it guards."""
    cur = backend.current()
    opts = RunOptions(arch=cur["arch"], precision=cur["precision"], threads=cur["threads"],
                      progress=False, render=False)
    scene = SlowPoiseuille()
    scene.set_resolution(TINY["resolution"], None)
    origin = time.perf_counter() - 1.0
    s = run_sequence(scene, TINY["t_end"], opts, started=origin).summary
    stopwatch = time.perf_counter() - origin
    assert s["startup_seconds"] >= 1.2
    assert s["steady_seconds"] >= 0.0 and s["steady_steps"] == s["steps"] - 1 >= 3
    assert s["finish_seconds"] >= 0.3
    assert s["startup_seconds"] + s["steady_seconds"] <= s["wall_seconds"] - 0.3
    assert stopwatch - 0.25 <= s["wall_seconds"] <= stopwatch
    assert s["session_steps"] == s["steps"] and "resumed_from" not in s


def test_a_resumed_session_times_its_own_steps(tiny, tmp_path):
    """A run stopped after 3 steps (checkpoint every step) and resumed to t_end: the resumed
    run repeats the uninterrupted one's steps (the README's bit-for-bit promise: same Δt
    sequence), N of them in all (the module's uninterrupted run); the resumed session did
    N − 3 (``session_steps``), started from the checkpoint at step 3 (``resumed_from``),
    and its startup + steady ≤ wall on its own clock (the origin is this process's start,
    before both)."""
    from tisph.app.resume import resume_run

    ref = tiny.summary
    out = tmp_path / "run"
    first = tisph.run("poiseuille", quiet=True, out=out, render=False, checkpoint_every=1,
                      max_steps=3, **TINY).summary
    assert first["complete"] is False and first["steps"] == 3
    s, _ = resume_run(out, progress=False)
    assert s["complete"] is True and s["steps"] == ref["steps"]
    assert s["resumed_from"]["step"] == 3
    assert s["session_steps"] == ref["steps"] - 3
    assert s["startup_seconds"] + s["steady_seconds"] <= s["wall_seconds"]
