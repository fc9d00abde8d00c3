"""``--init-from RUN_DIR`` (``tisph/app/init_from.py``): a run started from another run's
state."""

import json
import subprocess
import sys

import numpy as np
import pytest
from scipy.integrate import quad

import tisph
from tisph.app.init_from import shepard
from tisph.engine.fields.state import FLUID


def _lattice(n: int) -> tuple[np.ndarray, float]:
    g = (np.arange(n) + 0.5) / n
    x, y = np.meshgrid(g, g, indexing="ij")
    return np.column_stack([x.ravel(), y.ravel()]), 1.0 / n


def _taylor_green(x: np.ndarray) -> np.ndarray:
    a, b = 2 * np.pi * x[:, 0], 2 * np.pi * x[:, 1]
    return np.column_stack([np.sin(a) * np.cos(b), -np.cos(a) * np.sin(b)])


@pytest.mark.parametrize("coarse,fine", [(32, 48), (64, 96)])
def test_a_taylor_green_field_onto_a_finer_lattice_keeps_its_analytic_error(coarse, fine):
    """The Taylor–Green velocity on a periodic coarse lattice (h_s = 1.3 dx), interpolated
    onto a finer one: a Shepard sum of a smooth kernel smooths a mode of wavenumber k by
    1 − k²σ²/2 + O(k⁴σ⁴), σ² the kernel's variance along one axis (Wendland C2 of support
    2h: σ² = ½ ∫q³W / ∫qW · h² = 0.2785 h², by quadrature here), and the lattice sum equals
    the integral to far better than that at h = 1.3 dx. So the relative RMS error of the
    interpolated field is k²σ²/2 (k = 2π√2: 1.81 % at 32 → 48, 0.45 % at 64 → 96), within 5 %
    of itself (the O(k⁴σ⁴) term is 1 % of it at the coarser pair)."""
    w = lambda q: max(0.0, 1 - q / 2) ** 4 * (2 * q + 1)  # noqa: E731
    s2 = 0.5 * quad(lambda q: q ** 3 * w(q), 0, 2)[0] / quad(lambda q: q * w(q), 0, 2)[0]
    xs, dxs = _lattice(coarse)
    xd, _ = _lattice(fine)
    h = 1.3 * dxs
    got, found = shepard(xs, np.full(len(xs), dxs ** 2), {"v": _taylor_green(xs)}, h, xd,
                         [0, 0], [1, 1], np.array([True, True]))
    exact = _taylor_green(xd)
    err = np.sqrt(np.mean((got["v"] - exact) ** 2) / np.mean(exact ** 2))
    want = (2 * np.pi * np.sqrt(2)) ** 2 * s2 * h * h / 2
    assert found.all()
    assert err == pytest.approx(want, rel=0.05)


def test_a_poiseuille_flow_from_a_coarser_developed_run_is_developed_at_once(tmp_path):
    """A start-up Poiseuille flow at 10 across, run to t = 2 (its slowest mode decays as
    exp(−π²ν t), 2 % of its start by then at Re = 5), is the source of a 20-across run
    from t = 2 to 2.02 (14 steps). Started from rest, that run would be ~100 % off the
    developed analytic profile (l2_error ≈ 1). Started from the source, it carries the
    source's own error (2.16 % measured) less what the finer run relaxes in its steps, plus
    the interpolation's smoothing of the parabola, ½|u''|σ²/u_max = ½ · 8 · 0.2785 h_s² =
    1.9 % at h_s = 0.13: at most the source's error + 1.9 %. The run's clock starts at the
    source's time, and the summary records the start."""
    src = tisph.run("poiseuille", t_end=2.0, resolution=10, out=tmp_path / "coarse",
                    render=False, quiet=True)
    warm = tisph.run("poiseuille", t_end=2.02, resolution=20, out=tmp_path / "fine",
                     render=False, quiet=True, init_from=tmp_path / "coarse")
    start = warm.summary["init_from"]
    assert start["source_time"] == pytest.approx(2.0) and start["without_source"] == 0
    fluid = np.asarray(warm.sim.model.spec.particles["kind"]) == FLUID
    assert start["set"] == int(fluid.sum())  # every fluid particle took the source's state
    assert warm.summary["steps"] < 30 and warm.summary["sim_time"] == pytest.approx(2.02)
    assert warm.metrics["l2_error"] <= src.metrics["l2_error"] + 0.019


def _cli(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "tisph", *args, "--arch", "cpu",
                           "--no-render", "--quiet"], capture_output=True, text=True)


def test_bad_sources_are_refused_in_one_line_before_any_output(tmp_path):
    """Another scene, another geometry (the dam break's tank longer), a folder that is no
    run, a corrupt scene.json, and an end time before the source's: each exit status 2 with
    one line on stderr naming --init-from, and no output folder."""
    src = tmp_path / "src"
    tisph.run("dam-break", t_end=0.02, resolution=8, out=src, render=False, quiet=True)
    junk = tmp_path / "junk"
    junk.mkdir()
    (junk / "scene.json").write_text("{not json")
    cases = [(["couette", "--init-from", str(src)], "not of couette"),
             (["dam-break", "--resolution", "8", "--set", "tank_length=9",
               "--init-from", str(src)], "another geometry"),
             (["dam-break", "--init-from", str(tmp_path)], "no scene.json"),
             (["dam-break", "--init-from", str(junk)], "corrupt"),
             (["dam-break", "--resolution", "8", "--t-end", "0.01", "--init-from", str(src)],
              "past --t-end")]
    for k, (args, needle) in enumerate(cases):
        out = tmp_path / f"out{k}"
        r = _cli(*args, "--out", str(out))
        assert r.returncode == 2, (args, r.stderr)
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and needle in lines[0] and "--init-from" in lines[0], lines
        assert not out.exists()
    assert json.loads((src / "summary.json").read_text())["complete"] is True


def _step_params(**sets) -> dict:
    from tisph.cases.bfs.scene import BackwardFacingStep

    return BackwardFacingStep(sets).params


def test_the_default_step_starts_from_its_shipped_state_only_for_its_own_set_up():
    """``initial_state=auto`` (``cases/bfs/developed.py``): the shipped state is the default
    step's at t = 200, so a default run to t = 300 starts from it; so does one that differs
    only in how it is analysed (batch_span). A run of another closure, or one that ends
    before the state's time plus its relaxation (204 < 200 + 5), starts from rest; so does
    ``initial_state=rest``. ``initial_state=developed`` with another closure is refused,
    naming the parameter that differs, and with an end before 205 it says which end would do."""
    from tisph.base.errors import UserError
    from tisph.cases.bfs.developed import DEVELOPED_RUN, developed_metadata, developed_source

    assert developed_metadata()["state_time"] == pytest.approx(200.0, abs=0.01)
    shipped = str(DEVELOPED_RUN)
    assert developed_source("bfs", _step_params(), 300.0) == shipped
    assert developed_source("bfs", _step_params(batch_span=1.0), 300.0) == shipped
    assert developed_source("bfs", _step_params(closure="mixing_length"), 300.0) is None
    assert developed_source("bfs", _step_params(), 204.0) is None
    assert developed_source("bfs", _step_params(resolution=40), 300.0) is None
    assert developed_source("bfs", _step_params(initial_state="rest"), 300.0) is None
    assert developed_source("bfs-laminar", _step_params(), 300.0) is None
    with pytest.raises(UserError, match="give a --t-end past 205"):
        developed_source("bfs", _step_params(initial_state="developed"), 204.0)
    with pytest.raises(UserError, match="closure=mixing_length, not sps"):
        developed_source("bfs", _step_params(closure="mixing_length",
                                             initial_state="developed"), 300.0)


def test_a_run_from_the_shipped_state_has_its_recirculation_at_once(tmp_path):
    """The default step from its shipped developed state (t = 200) for 0.6 time units. From
    rest, no reattachment can lie beyond the distance the separated shear layer has
    travelled, about U t = 0.6 = 1.8 h (h = 1/3). Started from the developed state (its
    run's mean over t = 205–300 is 5.50 h, docs/results.md §6), the mean reattachment over
    those 0.6 units lies beyond 4 h: 2.2 h above what a start from rest can reach, and 1.5 h
    below that mean for the scatter of a short mean (the run's instantaneous x_R has a
    standard deviation of 0.57 h over t = 205–300). The state is of this run's particles,
    so every one is taken as it is (``mode`` particles: the first step's positions are the
    state's), the clock starts at the state's time, and the averaging starts
    ``relaxation_time`` (0.2) after it."""
    import h5py

    from tisph.cases.bfs.developed import DEVELOPED_RUN

    r = tisph.run("bfs", t_end=200.6, params={"relaxation_time": 0.2}, out=tmp_path / "run",
                  render=False, quiet=True, max_steps=1)
    snap = next((DEVELOPED_RUN / "snapshots").glob("snap_*.h5"))
    with h5py.File(snap, "r") as f:
        x_state, kind_state, pid_state = f["x"][()], f["kind"][()], f["pid"][()]
    now = r.sim.model.state.to_numpy(["x", "pid"])  # reordered by cell: matched by identity
    x_run = now["x"][np.argsort(now["pid"])]
    order = np.argsort(pid_state)
    moved = np.abs(x_run - x_state[order])[kind_state[order] == FLUID].max()
    assert r.summary["init_from"]["mode"] == "particles"
    assert moved < 2.5 * 1e-3  # one step: |v| dt < 2.5 U x 1e-3
    r = tisph.run("bfs", t_end=200.6, params={"relaxation_time": 0.2}, out=tmp_path / "run2",
                  render=False, quiet=True)
    start = r.summary["init_from"]
    assert start["source"].endswith("bfs-r30") and start["without_source"] == 0
    assert start["source_time"] == pytest.approx(200.0, abs=0.01)
    assert r.metrics["averaging_start"] >= start["source_time"] + 0.2 - 1e-9
    assert r.metrics["reattachment_length"] > 4.0


def test_a_developed_start_of_another_set_up_is_refused_in_one_line(tmp_path):
    """``--set initial_state=developed`` for a set-up the shipped state is not of: exit
    status 2, one line naming the parameter, no output folder."""
    out = tmp_path / "out"
    r = _cli("bfs", "--set", "initial_state=developed", "--set", "closure=none",
             "--out", str(out))
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "closure=none, not sps" in lines[0], lines
    assert not out.exists()
