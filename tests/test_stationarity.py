"""The stationarity test of a time-averaged metric (``services/analysis/stats.py``)."""

import numpy as np

from tisph.services.analysis.stats import stationarity


def test_a_stationary_window_is_rejected_at_the_stated_rate():
    """Independent normal batch means (a stationary window, K = 10): each of the two tests
    rejects with probability α = 0.05 by construction, so either rejects with probability
    between α and 2α (the union bound): [0.05, 0.10]. Over 2,000 seeded windows the observed
    rate has a binomial standard deviation ≤ √(0.1·0.9/2000) = 0.0067; the band below is
    [α, 2α] widened by 3 of them. A test with a wrong degrees-of-freedom count or a
    one-sided p-value falls outside it."""
    rng = np.random.default_rng(11)
    rejected = sum(not stationarity(7.0 + 0.2 * rng.standard_normal(10))["stationary"]
                   for _ in range(2000))
    assert 0.05 - 0.02 <= rejected / 2000 <= 0.10 + 0.02


def test_a_transient_that_has_not_died_out_is_caught():
    """Batch means falling linearly from 7.2 to 6.5 over the window (the BFS transient's
    size, t ≤ 40 against the long run) with batch-to-batch noise 0.1, K = 10: the slope's
    t-statistic is (0.7/9) / (0.1/√82.5) ≈ 7.1 with 8 degrees of freedom, p ≈ 1e-4, so every
    one of 200 seeded windows is rejected, and the reported drift is the imposed −0.7 within
    4 standard errors of the fitted change (4 · 9 · 0.1/√82.5 = 0.40)."""
    rng = np.random.default_rng(12)
    for _ in range(200):
        r = stationarity(np.linspace(7.2, 6.5, 10) + 0.1 * rng.standard_normal(10))
        assert r["stationary"] is False and r["trend_p"] < 0.05
        assert abs(r["drift"] + 0.7) < 0.40


def test_too_few_batches_are_not_judged():
    """Three batch means leave one degree of freedom for the trend's residual: no judgement
    (None), with the reason, rather than a verdict on noise."""
    r = stationarity([5.0, 5.1, 4.9])
    assert r["stationary"] is None and "at least 4" in r["reason"]
