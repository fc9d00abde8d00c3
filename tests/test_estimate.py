"""``tisph estimate``: the step count of a fixed-dt run exactly, the error law fitted from sweep
rows and the cheapest resolution for a target, the steady rate recorded for this CPU."""

import json
import math

import pytest

import tisph
from tisph.app.cli import main
from tisph.app.costmodel import power_fit
from tisph.app.estimate import estimate, fixed_dt_steps, format_estimate
from tisph.app.run_record import machine

pytestmark = pytest.mark.xdist_group("estimate")


def test_the_run_loops_float_arithmetic():
    """The loop steps while t < t_end (1 − 1e-12) and cuts its last step to t_end: t_end/dt
    rounded up, except where float sums land a hair short. 0.05/0.0013 = 38.46: 38 full steps
    reach 0.0494, a 39th cut to 6e-4 ends the run. Ten sums of 0.1 give 0.9999999999999999,
    short of 1 by 1e-16 but inside the 1e-12 tolerance: 10 steps, not 11. Fifty of 0.001 give
    0.05000000000000003: 50."""
    assert fixed_dt_steps(0.05, 0.0013) == 39
    assert fixed_dt_steps(1.0, 0.1) == 10
    assert fixed_dt_steps(0.05, 0.001) == 50


def test_a_fixed_dt_run_takes_the_estimated_steps_exactly():
    """Poiseuille at 8 across, dt = 1.3e-3 to t = 0.05: the limiter's criteria at |v| = U are
    the acoustic 0.25 h/(c_s + U) = 0.25·0.1625/11 = 3.7e-3, the viscous 0.125 h²/(ν s) and
    the force limit, all above 1.3e-3, so the fixed dt holds and the estimate's count is
    exact: 39 (:func:`test_the_run_loops_float_arithmetic`); the run takes 39. Particles:
    the periodic length is 12 list cells, 13.8 dx rounded to 14 dx; 14 × 8 fluid and
    2 × 3 × 14 wall, 196; particle-steps 196 × 39 = 7,644. The printed estimate says so on
    no more than a screen."""
    e = estimate("poiseuille", resolution=8, sets={"dt": 0.0013}, t_end=0.05,
                 min_seconds=0.2)
    assert e["steps_exact"] and e["dt_limited_by"] == "fixed" and e["steps"] == 39
    assert e["particles"] == 196 and e["particle_steps"] == 7644
    assert e["dt_criteria"]["cfl"] == pytest.approx(0.25 * 0.1625 / 11, rel=0.02)
    text = format_estimate(e)
    assert 6 <= len(text.splitlines()) <= 24
    assert "particles       196 " in text and "steps           39\n" in text
    assert "particle-steps  7644\n" in text
    assert math.isfinite(float(text.split("wall time       ~")[1].split()[0]))
    r = tisph.run("poiseuille", resolution=8, t_end=0.05, params={"dt": 0.0013},
                  render=False, quiet=True)
    assert r.summary["steps"] == 39


def test_the_default_step_is_estimated_from_its_shipped_state():
    """The default step starts from the developed state it ships (t = 200) and runs to
    t = 300: measured, 103,039 steps (``python -m tisph bfs --arch cpu``, docs/results.md §6).
    The estimate steps the 100 units from the state, not 300 from rest (which would be about
    3 × 103,039). Its time step is the CFL limit at the reference speed; the run's own
    largest speed varies by a few per cent, so the count is held to 5 % of the measured one
    (it predicts 102,170: 0.8 % short)."""
    e = estimate("bfs", min_seconds=0.1)
    assert e["t_start"] == pytest.approx(200.0, abs=0.01) and e["start_from"]
    assert e["steps"] == pytest.approx(103_039, rel=0.05)
    assert "start           t = 200" in format_estimate(e)


def test_a_run_started_from_another_is_estimated_from_its_state(tmp_path, capsys):
    """A Poiseuille run at 8 across with the fixed dt = 1.3e-3 ends on t = 0.05 (39 steps,
    the test above). The estimate of a run to t = 0.1 started from it (``--init-from``)
    counts the steps of the 0.05 that are left, by the run loop's own arithmetic from
    t = 0.05, 39 of them; the run, started so, takes exactly that many. A source whose time
    is past --t-end, or a folder that holds no run, is refused in one line, exit 2."""
    src = tmp_path / "coarse"
    tisph.run("poiseuille", resolution=8, t_end=0.05, params={"dt": 0.0013}, render=False,
              quiet=True, out=src)
    e = estimate("poiseuille", resolution=8, sets={"dt": 0.0013}, t_end=0.1,
                 min_seconds=0.1, init_from=src)
    assert e["t_start"] == pytest.approx(0.05, abs=1e-12) and e["steps_exact"]
    assert e["steps"] == 39 and not e["start_from"]
    assert f"start           t = 0.05, the state of {src}" in format_estimate(e)
    r = tisph.run("poiseuille", resolution=8, t_end=0.1, params={"dt": 0.0013},
                  render=False, quiet=True, init_from=src)
    assert r.summary["steps"] == e["steps"]
    for argv, says in ((["--t-end", "0.04"], "past --t-end 0.04"),
                       (["--init-from", str(tmp_path / "nothing")], "no scene.json there")):
        args = ["estimate", "poiseuille", "--resolution", "8"] + (
            argv if "--init-from" in argv else ["--init-from", str(src), *argv])
        assert main(args) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and says in err[0], err


def test_the_error_law_the_target_and_the_recorded_rate_from_sweep_rows(tmp_path):
    """Three rows of Poiseuille at t = 0.05, dt = 1.3e-3, on the law error = 0.5·dx exactly
    (dx = 1/8, 1/16, 1/32: the channel's dx is 1/resolution), recorded on this CPU at this
    thread count, 400 steps each at 1e5 particle-steps/s.

    The fit gives C = 0.5 and p = 1, spread 1; at 8 across (dx = 0.125) the predicted error
    is 0.0625. For a target of 0.01, dx = 0.02: resolution 50, whose channel is 30 spacings
    long (its 0.6 length, above the 12 list cells' 0.28): 30 × 50 fluid and 2 × 3 × 30 wall,
    1,680 particles, finer than the rows' finest (extrapolated). The rows' steady rate is
    this machine's, so the wall time is start-up + 196 × 39 / 1e5 s; where this machine's
    own calibration lies more than 1.5× from that rate (beyond the ±30 % a cloud machine
    drifts), the estimate keeps the rows' rate and says how far off it is."""
    from tisph.base import backend

    rows = [{"scene": "poiseuille", "variant": "dt=0.0013", "t_end": 0.05, "status": "done",
             "resolution": r, "dx": 1.0 / r, "error": 0.5 / r, "set": {"dt": 0.0013},
             "precision": "f32", "arch": "cpu", "steps": 400, "particles": 196,
             "particle_steps_per_second_steady": 1.0e5, "startup_seconds": 3.0,
             "cpu": machine()["cpu"], "threads": backend.current()["threads"]}
            for r in (8, 16, 32)]
    path = tmp_path / "sweep.json"
    path.write_text(json.dumps({"rows": rows}))
    e = estimate("poiseuille", resolution=8, sets={"dt": 0.0013}, t_end=0.05,
                 rows=[str(path)], target=0.01, min_seconds=0.2)
    m = e["error_model"]
    assert m["C"] == pytest.approx(0.5, rel=1e-12) and m["p"] == pytest.approx(1.0, rel=1e-12)
    assert m["runs"] == 3 and m["spread"] == pytest.approx(1.0, abs=1e-12)
    assert e["predicted_error"] == pytest.approx(0.0625, rel=1e-12)
    best = e["candidates"][0]
    assert best["resolution"] == 50 and best["particles"] == 1680
    assert best["predicted_error"] == pytest.approx(0.01, rel=1e-12) and best["extrapolated"]
    assert e["rate"] == 1.0e5 and e["rate_source"].startswith("recorded")
    far = not 1 / 1.5 <= e["calibration_rate"] / 1.0e5 <= 1.5
    assert ("calibration reads" in e["rate_source"]) == far, e["rate_source"]
    assert e["seconds"] == pytest.approx(e["startup_seconds"] + 196 * 39 / 1.0e5, rel=1e-12)


def test_power_fit_reports_how_far_the_rows_lie_off_the_law():
    """Points on y = 2 x² except one doubled: the least-squares line in log–log misses each
    point by a factor, the largest of which is its spread (between 1 and 2)."""
    f = power_fit([1, 2, 4, 8], [2, 8, 64, 128])
    assert 1.0 < f.spread < 2.0 and f.n == 4
    exact = power_fit([1, 2, 4], [2, 8, 32])
    assert exact.p == pytest.approx(2.0, rel=1e-12) and exact.solve(8.0) == \
        pytest.approx(2.0, rel=1e-12)
    assert power_fit([1, 1], [1, 2]) is None  # one spacing: no law


@pytest.mark.parametrize("argv, says", [
    (["estimate", "no-such-scene"], "unknown scene"),
    (["estimate", "poiseuille", "--target", "-1"], "--target must be a positive error"),
    (["estimate", "poiseuille", "--set", "re=-1"], "--set re=-1"),
])
def test_bad_estimates_exit_2(argv, says, capsys):
    """Refused before the calibration runs: one line, exit 2."""
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and says in err[0]
