"""Every example in examples/ runs briefly through the public API and reports finite
coefficients. A brief run cannot check the physics (the validation runs are in
benchmarks/results/); it checks that an example written against the public API still
builds, advances under the instability watch and computes its metrics."""

import math
from pathlib import Path

import numpy as np
import pytest

import tisph

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

#: per example: a coarse, short run (a few dozen steps) and the metrics that must be finite
QUICK = {
    "square_cylinder.py": (dict(resolution=4, t_end=1.0, max_steps=30,
                                params={"averaging_start": 0.0, "upstream": 2.0,
                                        "downstream": 4.0}),
                           ("cd_mean", "cl_rms", "cl_amplitude")),
}


def test_every_example_has_a_quick_run():
    assert sorted(p.name for p in EXAMPLES.glob("*.py")) == sorted(QUICK)


@pytest.mark.parametrize("name", sorted(QUICK))
def test_example_runs_briefly_with_finite_coefficients(name):
    """30 steps at the coarsest resolution: the run stops at max_steps (not complete), the
    coefficients are finite numbers; a Strouhal number needs three shedding cycles, so it is
    null with its reason."""
    kwargs, finite = QUICK[name]
    r = tisph.run(str(EXAMPLES / name), render=False, quiet=True, **kwargs)
    assert r.summary["steps"] == kwargs["max_steps"]
    for k in finite:
        assert isinstance(r.metrics[k], float) and math.isfinite(r.metrics[k]), (k, r.metrics)
    if name == "square_cylinder.py":
        assert r.metrics["strouhal"] is None and "strouhal" in r.summary["metrics_null"]


def _square_cylinder_module():
    import importlib.util

    spec = importlib.util.spec_from_file_location("square_cylinder_example",
                                                  EXAMPLES / "square_cylinder.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_shedding_cycles_and_their_stationarity():
    """Lift C_L = 0.3 sin(2π 0.14 t) plus acoustic noise 0.1 sin(2π 3 t) (period 1/3, under
    the one-unit smoothing), sampled every 0.05 over t = 50–100. The 21-sample average
    leaves |sin(21·π·0.15) / (21 sin(π·0.15))| = 4.8 % of the noise (0.005 against 0.3), so
    the smoothed lift crosses its mean upwards near t = k/0.14: that residual, 0.0048, moves
    a crossing by at most 0.0048/(0.3 · 2π · 0.14) = 0.018, a 7.14-unit period by at most
    0.036, so each cycle's frequency is 0.14 within 0.6 %.
    Five whole cycles (k = 8 … 13): stationary. The drag, 1.4 plus its 2f oscillation of
    0.05 plus particle noise of 0.02 per sample (seeded), averages over a cycle of ~143
    samples to 1.4 within 0.01 (6 of the noise's 0.0017 sd per cycle; noise-free, the cycle
    means would lie on an exact line of slope 6e-7, which the test rightly calls a trend).
    A frequency gliding from 0.12 to 0.16 across the window
    (phase 2π(0.12 t' + 0.0004 t'²), t' = t − 50) raises the per-cycle frequency by about
    0.006 a cycle: not stationary; so does a drag falling linearly by 0.2 across it."""
    mod = _square_cylinder_module()
    t = np.arange(50.0, 100.0 + 1e-9, 0.05)
    noise = 0.1 * np.sin(2 * np.pi * 3.0 * t)
    cl = 0.3 * np.sin(2 * np.pi * 0.14 * t) + noise
    rng = np.random.default_rng(0)
    cd = 1.4 + 0.05 * np.sin(2 * np.pi * 0.28 * t) + 0.02 * rng.standard_normal(t.size)
    c = mod.cycle_statistics(t, cd, cl)
    assert c["cycles"] == 5  # crossings at k/0.14, k = 8 … 13
    assert np.allclose(c["cycle_frequencies"], 0.14, rtol=6e-3)
    assert np.allclose(c["cycle_cd_means"], 1.4, atol=0.01)
    assert c["strouhal_stationary"] is True and c["cd_mean_stationary"] is True
    tp = t - 50.0
    glide = 0.3 * np.sin(2 * np.pi * (0.12 * tp + 0.0004 * tp * tp)) + noise
    assert mod.cycle_statistics(t, cd, glide)["strouhal_stationary"] is False
    falling = cd - 0.2 * tp / 50.0
    assert mod.cycle_statistics(t, falling, cl)["cd_mean_stationary"] is False
