"""Instability watch (forced trips), checkpoints and resume after SIGKILL or a signal, the
second checkpoint, the run-folder lock, output integrity."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from tisph.base.errors import InstabilityError
from tisph.cases.channel import Poiseuille
from tisph.engine.fields.state import FLUID
from tisph.engine.model import Model
from tisph.engine.simulation import Simulation
from tisph.services.reliability.watch import InstabilityWatch

ROOT = Path(__file__).resolve().parents[1]


def tisph(*args, wait=True):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    cmd = [sys.executable, "-m", "tisph", *args]
    if not wait:
        return subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    return subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)


def all_finite_h5(path):
    with h5py.File(path, "r") as f:
        bad = []

        def visit(name, obj):
            if isinstance(obj, h5py.Dataset) and obj.dtype.kind == "f":
                if not np.all(np.isfinite(obj[()])):
                    bad.append(name)
        f.visititems(visit)
    return not bad


def test_forced_blow_up_stops_with_diagnosis(tmp_path):
    """dt far too large with the limiter off: exit 3, one-line cause naming the check and
    the dt, a diagnostic file, and no NaN in any output file."""
    out = tmp_path / "run"
    r = tisph("poiseuille", "--out", str(out), "--quiet", "--no-render", "--set", "dt=0.02",
              "--set", "dt_limiter=off", "--set", "watch_every=1", "--t-end", "1")
    assert r.returncode == 3, r.stderr
    line = [ln for ln in r.stderr.splitlines() if ln.startswith("tisph: unstable")]
    assert len(line) == 1 and "limiter off" in line[0] and "cfl" in line[0]
    diag = json.loads((out / "instability.json").read_text())
    assert diag["check"] in ("non_finite", "density_band", "inside_solid", "outside_domain")
    assert "dt_criteria" in diag and diag["step"] >= 1
    s = json.loads((out / "summary.json").read_text())
    assert s["complete"] is False
    assert not (out / "tisph.lock").exists()  # released on the way out of an error
    for p in list(out.rglob("*.h5")):
        assert all_finite_h5(p), p


def _particle_in_lower_wall(wall: str):
    """(scene, primed model, simulation with its dt) of a 10-across Poiseuille channel with
    one fluid particle moved 0.6 dx inside the lower wall, past its first particle row."""
    sc = Poiseuille({"resolution": 10, "wall": wall})
    m = Model(sc.build())
    sim = Simulation(m, 1.0)
    m.prime()
    x = m.state.x.to_numpy()
    k = m.state.kind.to_numpy()
    i = int(np.nonzero(k == FLUID)[0][5])
    x[i, 1] = -0.06
    m.state.x.from_numpy(x.astype(np.float32))
    sim.dt = m.dt
    return sc, m, sim


@pytest.mark.parametrize("wall", ["generalised", "repulsive"])
def test_particle_in_wall_trips_the_watch(wall):
    """A fluid particle put 0.6 dx inside the lower wall trips the inside-solid check, and
    the message's remedy fits the model: the generalised wall is suggested only to a model
    whose wall is not already generalised."""
    sc, m, sim = _particle_in_lower_wall(wall)
    watch = InstabilityWatch(m, sc)
    with pytest.raises(InstabilityError, match="through a wall") as err:
        watch(sim)
    assert err.value.diagnosis["check"] == "inside_solid"
    assert abs(err.value.diagnosis["particle"]["x"][1] + 0.06) < 1e-6
    assert ("wall=generalised" in str(err.value)) == (wall == "repulsive")
    assert "wall_layers" in str(err.value)


@pytest.mark.parametrize("tension", [True, False])
def test_a_wall_crossing_under_tension_names_the_tension(tension):
    """The same particle 0.6 dx inside the lower wall, with every particle's pressure set to
    −0.003 ρ0 c_s² or +0.003: under tension the generalised wall's extrapolated pressure
    attracts, so the diagnosis says "under tension", with the mean pressure it saw (−0.003 to
    2 digits) and the two mends that remove tension, before the wall layers; in compression
    it says none of that."""
    sc, m, sim = _particle_in_lower_wall("generalised")
    scale = m.eos.rho0 * m.eos.c0 ** 2
    m.state.p.from_numpy(np.full(m.state.n, (-0.003 if tension else 0.003) * scale,
                                 dtype=np.float32))
    with pytest.raises(InstabilityError, match="through a wall") as err:
        InstabilityWatch(m, sc)(sim)
    msg = str(err.value)
    assert ("under tension (mean p -0.003 " in msg) == tension, msg
    assert ("raise --set background_pressure (now 0)" in msg) == tension
    assert ("--set clip_tension=on" in msg) == tension
    if tension:
        assert msg.index("background_pressure") < msg.index("wall_layers")


def test_density_band_trip():
    sc = Poiseuille({"resolution": 10, "density_band": 0.01})
    m = Model(sc.build())
    m.prime()
    rho = m.state.rho.to_numpy()
    rho[np.nonzero(m.state.kind.to_numpy() == FLUID)[0][3]] = 1.05
    m.state.rho.from_numpy(rho.astype(np.float32))
    sim = Simulation(m, 1.0)
    sim.dt = m.dt
    with pytest.raises(InstabilityError, match="density left the band"):
        InstabilityWatch(m, sc)(sim)


def final_state(run):
    snaps = sorted((run / "snapshots").glob("snap_*.h5"))
    with h5py.File(snaps[-1], "r") as f:
        return {k: f[k][()] for k in ("x", "v", "rho", "pid")}, f.attrs["time"]


def assert_same_end(ref, run):
    """The last snapshots of two runs are equal bit for bit (the README's promise: a resumed
    run repeats the uninterrupted one's arithmetic, same summation order, same time steps)
    at the same time; returns both summaries."""
    a, ta = final_state(ref)
    b, tb = final_state(run)
    assert ta == tb
    for k in ("x", "v", "rho", "pid"):
        assert np.array_equal(a[k], b[k]), k
    return (json.loads((ref / "summary.json").read_text()),
            json.loads((run / "summary.json").read_text()))


def wait_for_checkpoint(proc, run, min_iteration, name="checkpoint.h5"):
    """Poll until ``run/name`` holds a checkpoint at or past ``min_iteration``."""
    ck = run / name
    t0 = time.time()
    while time.time() - t0 < 300 and proc.poll() is None:
        if ck.exists():
            try:
                with h5py.File(ck, "r") as f:
                    if int(f.attrs["iteration"]) >= min_iteration:
                        return
            except (OSError, KeyError):
                pass
        time.sleep(0.05)
    assert proc.poll() is None, "run ended before it could be signalled; make it longer"


def kill_mid_run(args, run, min_iteration):
    """Start a run, SIGKILL it once a checkpoint past ``min_iteration`` exists."""
    proc = tisph(*args, wait=False)
    wait_for_checkpoint(proc, run, min_iteration)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not (run / "summary.json").exists()


@pytest.mark.parametrize("integrator", ["kdk", "verlet"])
def test_poiseuille_killed_and_resumed_matches_uninterrupted(tmp_path, integrator):
    """Bit-reproducible: the resumed run ends in the same state as one never interrupted
    (bit for bit). With the one-sweep leapfrog the
    previous level and the step counter (Euler steps every 40) come back from the checkpoint."""
    base = ["poiseuille", "--quiet", "--no-render", "--t-end", "3", "--checkpoint-every",
            "100", "--set", "resolution=12", "--set", f"integrator={integrator}"]
    sa, sb = killed_resumed_and_uninterrupted(tmp_path, base, 300)
    assert abs(sa["metrics"]["l2_error"] - sb["metrics"]["l2_error"]) < 1e-9


def killed_resumed_and_uninterrupted(tmp_path, base, min_iteration):
    """Run ``base`` uninterrupted, and again killed after a checkpoint past
    ``min_iteration`` and resumed; assert both end in the same state after the same steps,
    and return both summaries."""
    ref = tmp_path / "ref"
    assert tisph(*base, "--out", str(ref)).returncode == 0
    run = tmp_path / "run"
    kill_mid_run(base + ["--out", str(run)], run, min_iteration)
    r = tisph("resume", str(run), "--quiet")
    assert r.returncode == 0, r.stderr
    sa, sb = assert_same_end(ref, run)
    assert sa["steps"] == sb["steps"]
    return sa, sb



def test_three_dimensional_duct_killed_and_resumed_matches_uninterrupted(tmp_path):
    """A 3D run (the square duct, 8 across: 3D periodic list, four walls, body force) killed
    after a checkpoint and resumed ends in the state of the run never interrupted, bit for
    bit: the checkpoint holds every 3D field and the step counter, so nothing is
    approximated (assert_same_end compares the final snapshot's arrays exactly)."""
    base = ["duct", "--quiet", "--no-render", "--t-end", "0.6", "--checkpoint-every",
            "40", "--set", "resolution=8"]
    sa, sb = killed_resumed_and_uninterrupted(tmp_path, base, 80)
    assert sa["metrics"]["l2_error"] == sb["metrics"]["l2_error"]

def read_movie(path):
    import cv2

    cap = cv2.VideoCapture(str(path))
    frames = []
    while True:
        ok, f = cap.read()
        if not ok:
            break
        frames.append(f.astype(np.int16))
    cap.release()
    return frames


def test_killed_and_resumed_run_keeps_its_movie_and_panel(tmp_path):
    """The movie, the Figure-6 panel and the PNG frames of a run killed after a checkpoint and
    resumed are those of an uninterrupted run: the same number of frames (the parts made
    before the checkpoint are kept, the ones after it made again), the same pictures up to
    H.264 re-encoding (mean |difference| < 2 of 255 per frame), the same panel tiles."""
    base = ["poiseuille", "--quiet", "--t-end", "3", "--checkpoint-every", "100",
            "--set", "resolution=12", "--frame-every", "0.05"]
    ref = tmp_path / "ref"
    r = tisph(*base, "--out", str(ref))
    assert r.returncode == 0, r.stderr
    run = tmp_path / "run"
    kill_mid_run(base + ["--out", str(run)], run, 500)
    assert (run / "movie_parts").is_dir()
    r = tisph("resume", str(run), "--quiet")
    assert r.returncode == 0, r.stderr
    a, b = read_movie(ref / "movie.mp4"), read_movie(run / "movie.mp4")
    sa = json.loads((ref / "render.json").read_text())
    sb = json.loads((run / "render.json").read_text())
    assert len(a) == len(b) == sa["movie_frames"] == sb["movie_frames"] > 40
    assert max(float(np.mean(np.abs(x - y))) for x, y in zip(a, b)) < 2.0
    assert sb["panel_tiles"] == sa["panel_tiles"] and sb["pngs"] == sa["pngs"]
    assert not (run / "movie_parts").exists()
    pa = cv2_read(ref / "figure6.png")
    pb = cv2_read(run / "figure6.png")
    assert pa.shape == pb.shape and float(np.mean(np.abs(pa - pb))) < 1.0
    # a finished run continued to a later t_end: its joined movie is the start of the longer
    half = tmp_path / "half"
    r = tisph(*[a if a != "3" else "1.5" for a in base], "--out", str(half))
    assert r.returncode == 0, r.stderr
    r = tisph("resume", str(half), "--quiet", "--t-end", "3")
    assert r.returncode == 0, r.stderr
    c = read_movie(half / "movie.mp4")
    assert len(c) == len(a)
    assert max(float(np.mean(np.abs(x - y))) for x, y in zip(a, c)) < 2.0


def cv2_read(path):
    import cv2

    return cv2.imread(str(path)).astype(np.int16)


def test_bfs_with_buffers_killed_and_resumed(tmp_path):
    """The BFS with its inflow/outflow buffers, recycling and time averaging: same final
    state, same mean reattachment length after a SIGKILL and resume."""
    base = ["bfs", "--quiet", "--no-render", "--t-end", "4", "--checkpoint-every", "150",
            "--set", "resolution=12", "--set", "averaging_start=1", "--set",
            "outlet_length=12", "--set", "batch_span=0.5"]
    ref = tmp_path / "ref"
    r = tisph(*base, "--out", str(ref))
    assert r.returncode == 0, r.stderr
    run = tmp_path / "run"
    kill_mid_run(base + ["--out", str(run)], run, 600)
    r = tisph("resume", str(run), "--quiet")
    assert r.returncode == 0, r.stderr
    sa, sb = assert_same_end(ref, run)
    assert sa["metrics"]["reattachment_length"] == pytest.approx(
        sb["metrics"]["reattachment_length"], abs=1e-9)
    assert sa["metrics"]["mass_in"] == sb["metrics"]["mass_in"]
    assert sa["metrics"]["mass_out"] == sb["metrics"]["mass_out"]
    # `analyze` recomputes the same analysis from the saved mean field
    r = tisph("analyze", str(ref))
    assert r.returncode == 0, r.stderr
    an = json.loads((ref / "analysis.json").read_text())
    assert an["reattachment_length"] == pytest.approx(sa["metrics"]["reattachment_length"],
                                                      abs=1e-9)
    assert an["mass_flux_balance"] == pytest.approx(sa["metrics"]["mass_flux_balance"],
                                                    abs=1e-12)
    assert (ref / "streamlines.png").exists() and (ref / "profiles.csv").exists()


def test_resume_refuses_changed_parameters(tmp_path):
    run = tmp_path / "run"
    assert tisph("poiseuille", "--quiet", "--no-render", "--t-end", "0.05", "--out",
                 str(run), "--set", "resolution=8").returncode == 0
    meta = json.loads((run / "scene.json").read_text())
    meta["params"]["re"] = 7.0
    (run / "scene.json").write_text(json.dumps(meta))
    r = tisph("resume", str(run))
    assert r.returncode == 2 and "parameters changed" in r.stderr and "--force" in r.stderr


# ------------------------------------------------------------------ signals
def test_sigterm_stops_a_bfs_run_that_resumes_bit_for_bit(tmp_path):
    """SIGTERM to a running BFS (inflow/outflow buffers, time averaging): the run finishes
    its step, writes a checkpoint of that step and a summary with complete false and
    "stopped": "signal", exits 143; `resume` then ends in the state of an uninterrupted run
    (bit for bit) with the same reattachment length
    (1e-9: the same accumulated mean field)."""
    base = ["bfs", "--quiet", "--no-render", "--threads", "1", "--resolution", "10",
            "--t-end", "0.8", "--checkpoint-every", "40", "--set", "averaging_start=0.2",
            "--set", "batch_span=0.2"]
    ref = tmp_path / "ref"
    r = tisph(*base, "--out", str(ref))
    assert r.returncode == 0, r.stderr
    run = tmp_path / "run"
    proc = tisph(*base, "--out", str(run), wait=False)
    wait_for_checkpoint(proc, run, 80)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    s = json.loads((run / "summary.json").read_text())
    assert s["complete"] is False and s["stopped"] == "signal" and s["signal"] == "SIGTERM"
    with h5py.File(run / "checkpoint.h5", "r") as f:
        # the stop step, not an older one; on a loaded machine the signal can land while
        # step 80 writes its periodic checkpoint, and the stop step is then 80 itself
        assert int(f.attrs["iteration"]) == s["steps"] >= 80
    assert not (run / "tisph.lock").exists()
    r = tisph("resume", str(run), "--quiet", "--threads", "1")
    assert r.returncode == 0, r.stderr
    sa, sb = assert_same_end(ref, run)
    assert sa["steps"] == sb["steps"] and sb["complete"] is True
    assert sa["metrics"]["reattachment_length"] == pytest.approx(
        sb["metrics"]["reattachment_length"], abs=1e-9)


def test_sigint_stops_with_status_130_a_summary_and_the_movie_part_on_disk(tmp_path):
    """Ctrl-C (SIGINT) takes the same path as SIGTERM and exits 130 (128 + 2); the movie's
    current part is finished (a complete MP4 on disk, kept for the resume) and the movie so
    far joined, with as many frames as the checkpoint counts."""
    run = tmp_path / "run"
    proc = tisph("poiseuille", "--quiet", "--threads", "1", "--t-end", "50",
                 "--frame-every", "0.05", "--checkpoint-every", "20", "--set", "resolution=8",
                 "--out", str(run), wait=False)
    wait_for_checkpoint(proc, run, 60)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    s = json.loads((run / "summary.json").read_text())
    assert s["stopped"] == "signal" and s["signal"] == "SIGINT" and s["complete"] is False
    with h5py.File(run / "checkpoint.h5", "r") as f:
        live = json.loads(f["objects/cb:render_movie:state"].attrs["json"])
    parts = sorted((run / "movie_parts").glob("part_*.mp4"))
    assert len(parts) == live["movie_parts"] >= 1
    assert len(read_movie(run / "movie.mp4")) == live["movie_frames"] >= 2


SECOND_SIGNAL = """
import os, signal, sys, time
from tisph.services.reliability.guard import RunGuard
with RunGuard(sys.argv[1], create=True) as guard:
    os.kill(os.getpid(), signal.SIGTERM)
    time.sleep(0.2)
    print("stop requested", guard.stop.signum, flush=True)
    os.kill(os.getpid(), signal.SIGTERM)
    time.sleep(20)
    print("not reached", flush=True)
"""


def test_sigterm_with_the_console_gone_still_checkpoints_the_stop_step(tmp_path):
    """A run under a sweep writes to its worker's pipes; when the worker dies the kernel
    sends the run SIGTERM (``PR_SET_PDEATHSIG``) and the pipe has no reader. The notice the
    signal prints then fails (EPIPE), and must not stop the run from finishing its step and
    writing the checkpoint of that step and a summary saying "stopped": "signal"."""
    run = tmp_path / "run"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    r_fd, w_fd = os.pipe()
    proc = subprocess.Popen([sys.executable, "-m", "tisph", "poiseuille", "--quiet",
                             "--no-render", "--threads", "1", "--resolution", "10",
                             "--t-end", "50", "--checkpoint-every", "40", "--out", str(run)],
                            env=env, stdout=w_fd, stderr=w_fd)
    os.close(w_fd)
    wait_for_checkpoint(proc, run, 80)
    os.close(r_fd)  # the console goes away
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=120) == 143
    s = json.loads((run / "summary.json").read_text())
    assert s["stopped"] == "signal" and s["complete"] is False
    with h5py.File(run / "checkpoint.h5", "r") as f:
        assert int(f.attrs["iteration"]) == s["steps"] >= 80


def test_a_second_signal_exits_at_once(tmp_path):
    """The first signal only asks for a stop; the second exits with 143 at once (well under
    the 20 s the script would sleep; allowed 10 s for the interpreter start) and releases
    the run folder's lock on its way out."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    t0 = time.time()
    r = subprocess.run([sys.executable, "-c", SECOND_SIGNAL, str(tmp_path / "run")],
                       capture_output=True, text=True, env=env, timeout=60)
    assert r.returncode == 143, r.stderr
    assert time.time() - t0 < 10
    assert f"stop requested {int(signal.SIGTERM)}" in r.stdout
    assert "not reached" not in r.stdout
    assert not (tmp_path / "run" / "tisph.lock").exists()


# ------------------------------------------------------------------ two checkpoints
def test_the_newest_file_is_never_missing_while_it_is_replaced(tmp_path, monkeypatch):
    """``atomic_path(path, previous=...)``, the checkpoint's rotation: at every rename it
    makes, ``path`` exists (a reader in between finds the newest file, not a gap), and
    afterwards ``path`` holds the new content and ``previous`` the old, byte for byte."""
    from tisph.services.io import atomic

    path, previous = tmp_path / "checkpoint.h5", tmp_path / "checkpoint.prev.h5"
    path.write_bytes(b"old")
    seen = []
    real = os.replace

    def replace(src, dst):
        seen.append(path.exists())
        real(src, dst)

    monkeypatch.setattr(atomic.os, "replace", replace)
    with atomic.atomic_path(path, previous=previous) as tmp:
        Path(tmp).write_bytes(b"new")
    assert seen and all(seen), seen
    assert path.read_bytes() == b"new" and previous.read_bytes() == b"old"
    assert sorted(f.name for f in tmp_path.iterdir()) == sorted([previous.name, path.name])


def test_corrupt_newer_checkpoint_falls_back_to_the_older(tmp_path):
    """Two checkpoints are kept. One value changed inside the newer one (a silent
    corruption only its checksum shows) makes resume warn in one line and continue from
    the older: the result is still that of an uninterrupted run, bit for bit."""
    base = ["poiseuille", "--quiet", "--no-render", "--threads", "1", "--t-end", "3",
            "--checkpoint-every", "100", "--set", "resolution=12"]
    ref = tmp_path / "ref"
    assert tisph(*base, "--out", str(ref)).returncode == 0
    run = tmp_path / "run"
    kill_mid_run(base + ["--out", str(run)], run, 300)
    with h5py.File(run / "checkpoint.prev.h5", "r") as f:
        older = int(f.attrs["iteration"])
    with h5py.File(run / "checkpoint.h5", "r+") as f:
        newer = int(f.attrs["iteration"])
        x = f["state/x"][()]
        x[7, 0] += 0.01
        f["state/x"][...] = x
    assert newer - older == 100
    r = tisph("resume", str(run), "--quiet", "--threads", "1")
    assert r.returncode == 0, r.stderr
    warn = [ln for ln in r.stderr.splitlines() if "unusable" in ln]
    assert len(warn) == 1 and "checksum" in warn[0] and "checkpoint.prev.h5" in warn[0]
    assert_same_end(ref, run)
    assert (run / "checkpoint.corrupt.h5").exists()  # kept aside, out of the rotation


def test_both_checkpoints_corrupt_is_one_line_exit_2(tmp_path):
    run = tmp_path / "run"
    r = tisph("poiseuille", "--quiet", "--no-render", "--threads", "1", "--t-end", "0.3",
              "--checkpoint-every", "20", "--set", "resolution=8", "--out", str(run))
    assert r.returncode == 0, r.stderr
    (run / "checkpoint.h5").write_bytes(b"garbage")
    with open(run / "checkpoint.prev.h5", "r+b") as f:
        f.truncate(1000)  # a write cut short
    r = tisph("resume", str(run))
    lines = [ln for ln in r.stderr.strip().splitlines() if not ln.startswith("[Taichi]")]
    assert r.returncode == 2 and len(lines) == 1 and "both checkpoints" in lines[0]


# ------------------------------------------------------------------ one writer per folder
def test_a_live_run_holds_its_folder_and_a_dead_ones_lock_is_taken_over(tmp_path):
    """While a run writes, a second run (even with --force) or a resume into its folder is
    refused in one line with exit 2 and leaves it alone; after the holder is SIGKILLed its
    lock is stale: resume takes it over with a one-line warning and removes it at the end."""
    run = tmp_path / "run"
    proc = tisph("poiseuille", "--quiet", "--no-render", "--threads", "1", "--t-end", "50",
                 "--checkpoint-every", "50", "--set", "resolution=8", "--out", str(run),
                 wait=False)
    wait_for_checkpoint(proc, run, 100)
    holder = json.loads((run / "tisph.lock").read_text())
    assert holder["pid"] == proc.pid
    for args in (["poiseuille", "--out", str(run), "--force", "--t-end", "0.1"],
                 ["resume", str(run)]):
        r = tisph(*args)
        lines = [ln for ln in r.stderr.strip().splitlines() if not ln.startswith("[Taichi]")]
        assert r.returncode == 2 and len(lines) == 1, r.stderr
        assert f"in use by tisph pid {proc.pid}" in lines[0]
    assert (run / "checkpoint.h5").exists() and (run / "scene.json").exists()
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert (run / "tisph.lock").exists()
    with h5py.File(run / "checkpoint.h5", "r") as f:
        t_ck = float(f.attrs["time"])
    r = tisph("resume", str(run), "--quiet", "--threads", "1", "--t-end", f"{t_ck + 0.1}")
    assert r.returncode == 0, r.stderr
    warn = [ln for ln in r.stderr.splitlines() if "stale lock" in ln]
    assert len(warn) == 1 and f"pid {proc.pid}" in warn[0]
    assert not (run / "tisph.lock").exists()


def test_instability_advice_names_only_settings_that_differ():
    """The watch's advice for a density excursion: δ-SPH only where it is off, the speed of
    sound only below its upper limit (cs_factor ≤ 1000), each number with its value. Under
    ``h_ratio=1.3 integrator=verlet density_diffusion=on`` δ-SPH is not advised again."""
    from tisph.cases.taylor_green import TaylorGreen
    from tisph.services.reliability.watch import remedies

    on = TaylorGreen({"density_diffusion": "on", "integrator": "verlet", "dt_viscous": 0.125})
    advice = remedies("density_band", on.params, on.all_parameters())
    assert advice == ["raise --set cs_factor (now 10)", "lower --set cfl (now 0.25)"]
    off = TaylorGreen({"density_diffusion": "off", "cs_factor": 1000})
    advice = remedies("density_band", off.params, off.all_parameters())
    assert advice == ["lower --set cfl (now 0.25)", "--set density_diffusion=on"]
