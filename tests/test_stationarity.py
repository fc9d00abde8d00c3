"""The stationarity test of a time-averaged metric (``services/analysis/stats.py``)."""

import numpy as np

from tisph.services.analysis.stats import stationarity


def _ar1(rng, n: int, phi: float) -> np.ndarray:
    """A stationary AR(1) series of unit variance (300 start-up values dropped)."""
    from scipy.signal import lfilter

    e = rng.standard_normal(n + 300) * np.sqrt(1.0 - phi * phi)
    return lfilter([1.0], [1.0, -phi], e)[300:]


def test_a_stationary_window_is_rejected_at_the_stated_rate():
    """Independent normal batch means (a stationary window, K = 10): each of the two tests
    runs at α/2 = 0.025, so either rejects with probability at most α = 0.05 (the union
    bound); the serial-correlation correction only widens the variances. Over 2,000 seeded
    windows the observed rate has a binomial standard deviation ≤ √(0.05·0.95/2000) = 0.0049,
    so the rate must lie below α + 3 of them = 0.065. It must also lie above 0.01: the trend
    test alone rejects at α/2 = 0.025 whenever the estimated correlation is floored at 0,
    which happens in about half the windows (≥ 0.0125, less 3 sd ≈ 0.01). A two-sided test
    at α each (rate 0.07–0.10) or a one-sided p-value (rate 0.10) falls outside the band."""
    rng = np.random.default_rng(11)
    rejected = sum(not stationarity(7.0 + 0.2 * rng.standard_normal(10))["stationary"]
                   for _ in range(2000))
    assert 0.01 <= rejected / 2000 <= 0.065


def test_correlated_batch_means_of_a_stationary_window_are_not_called_a_drift():
    """Batch means shorter than the metric's correlation time: a stationary AR(1) series with
    lag-1 correlation φ = 0.7 and K = 25 (the step's 50-unit window of 2-unit batches, for a
    reattachment point that wanders over ~6 time units). Tests that take the batch means as
    independent reject 49 % of these windows (measured with seed 21 over 2,000 windows); the
    effective-sample-size correction (Santer et al. 2000) is asymptotic in K and measured at
    9.0 % here (6–10 % over φ = 0.5–0.85, K = 25–50). The bound 0.12 is that figure plus
    3.5 binomial sd (√(0.09·0.91/2000) = 0.0064); the uncorrected test fails it fourfold."""
    rng = np.random.default_rng(21)
    rejected = sum(not stationarity(_ar1(rng, 25, 0.7))["stationary"] for _ in range(2000))
    assert rejected / 2000 <= 0.12


def test_the_interval_of_correlated_batch_means_covers_their_mean():
    """The same AR(1) windows (φ = 0.7, K = 25, true mean 0): the 95 % interval that takes
    the batch means as independent covers the true mean in 57 % of 2,000 seeded windows
    (measured: its variance is short by (1 + φ)/(1 − φ) = 5.7); the effective-sample-size
    interval covers it in 92 %. Asserted: coverage within [0.88, 0.99] (0.92 ± 3.5 binomial
    sd of 0.006, and below the 0.99 of an interval twice too wide), and its lag-1 estimate
    of φ averages within 0.1 of 0.7 (its bias correction, Marriott & Pope 1954, leaves about
    (1 + 3φ)/K² ≈ 0.005 of bias; the sd of the average over 2,000 windows is ≈ 0.004; the
    band allows the remaining higher-order bias)."""
    from tisph.services.analysis.stats import correlated_mean_interval

    rng = np.random.default_rng(21)
    hits, phis = 0, []
    for _ in range(2000):
        ci = correlated_mean_interval(_ar1(rng, 25, 0.7))
        hits += ci["low"] <= 0.0 <= ci["high"]
        phis.append(ci["lag1"])
    assert 0.88 <= hits / 2000 <= 0.99
    assert abs(np.mean(phis) - 0.7) < 0.1


def test_independent_batch_means_keep_the_plain_interval():
    """Batch means that alternate (lag-1 estimate below 0) are taken as independent: the
    correction is floored at φ = 0 and never narrows the interval. For 1, 3, 1, 3, … (K = 10,
    deviations ±1, s = √(10/9) = 1.0541) the interval is the plain batch-means one,
    t(0.975, 9) · s/√10 = 2.2622 · 1.0541/3.1623 = 0.7541."""
    from tisph.services.analysis.stats import correlated_mean_interval

    ci = correlated_mean_interval([1.0, 3.0] * 5)
    assert ci["lag1"] == 0.0 and ci["effective_batches"] == 10.0
    assert abs(ci["mean"] - 2.0) < 1e-12 and abs(ci["half_width"] - 0.7541) < 1e-4


def test_a_transient_that_has_not_died_out_is_caught():
    """Batch means falling linearly from 7.2 to 6.5 over the window (the BFS transient's
    size, t ≤ 40 against the long run) with batch-to-batch noise 0.1, K = 25: the slope's
    t-statistic is (0.7/24) / (0.1/√1300) ≈ 10.5 with 23 degrees of freedom, so every one of
    200 seeded windows is rejected even when the residuals' lag-1 estimate inflates the
    variance threefold (t ≈ 6 on 6 degrees of freedom: p ≈ 0.001 < α/2). The reported drift
    is the imposed −0.7 within 4 standard errors of the fitted change (4 · 24 · 0.1/√1300 =
    0.27)."""
    rng = np.random.default_rng(12)
    for _ in range(200):
        r = stationarity(np.linspace(7.2, 6.5, 25) + 0.1 * rng.standard_normal(25))
        assert r["stationary"] is False and r["trend_p"] < 0.025
        assert abs(r["drift"] + 0.7) < 0.27


def test_too_few_batches_are_not_judged():
    """Three batch means leave one degree of freedom for the trend's residual: no judgement
    (None), with the reason, rather than a verdict on noise."""
    r = stationarity([5.0, 5.1, 4.9])
    assert r["stationary"] is None and "at least 4" in r["reason"]
