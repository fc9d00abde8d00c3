"""Is a probe's time history statistically steady, and from when should averaging start?

Ting et al. (2006, Sec. 6) monitored "time histories of x-velocity at different locations in the
recirculation zone. Once the time histories show a statistically steady behaviour, time averaging
was performed over several seconds of simulation time." This module makes that judgement
explicit and repeatable; the criterion is documented in :func:`statistically_steady`.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["batch_means_interval", "correlated_mean_interval", "lag1_correlation",
           "mser_truncation", "stationarity", "statistically_steady"]

#: significance level of the stationarity tests (a stationary window fails one by chance this
#: often)
SIGNIFICANCE = 0.05

#: number of sub-batches each comparison window is cut into to estimate sampling errors
N_SUB = 10


def mser_truncation(signal, batch: int = 5) -> tuple[int, bool]:
    """MSER-m truncation point of an initial transient (White 1997, "An effective truncation
    heuristic for bias reduction in simulation output", Simulation 69:323; m = ``batch``).

    The signal is reduced to means z_k of consecutive batches of ``batch`` samples (the last
    incomplete batch dropped); for each candidate d (in batches) the statistic
    ``MSER(d) = sum_{k>=d} (z_k - mean(z_{d:}))^2 / (K - d)^2`` is evaluated for
    d = 0 .. K // 2 and the minimiser chosen. The heuristic balances the bias of keeping transient
    samples against the variance of keeping fewer samples.

    Returns
    -------
    (sample index of the truncation point, at_limit) -- ``at_limit`` is True when the minimum is
    at the end of the search range (d = K // 2): the transient may then not be over.
    """
    x = np.asarray(signal, dtype=float).ravel()
    k = x.size // batch
    if k < 4:
        raise ValueError(f"need at least {4 * batch} samples for MSER-{batch}")
    z = x[: k * batch].reshape(k, batch).mean(axis=1)
    # suffix sums: s1[d] = sum z[d:], s2[d] = sum z[d:]^2
    s1 = np.cumsum(z[::-1])[::-1]
    s2 = np.cumsum((z * z)[::-1])[::-1]
    m = k - np.arange(k)
    ss = np.maximum(s2 - s1 * s1 / m, 0.0)
    dmax = k // 2
    stat = ss[: dmax + 1] / m[: dmax + 1] ** 2
    d = int(np.argmin(stat))
    return d * batch, d == dmax


def _window_stats(x: np.ndarray) -> tuple[float, float, float, float]:
    """mean, std, and their standard errors from N_SUB contiguous sub-batches."""
    b = x.size // N_SUB
    sub = x[x.size - b * N_SUB :].reshape(N_SUB, b)
    bm = sub.mean(axis=1)
    bs = sub.std(axis=1, ddof=1) if b > 1 else np.zeros(N_SUB)
    se_m = float(np.std(bm, ddof=1) / math.sqrt(N_SUB))
    se_s = float(np.std(bs, ddof=1) / math.sqrt(N_SUB))
    return float(x.mean()), float(x.std(ddof=1)), se_m, se_s


def statistically_steady(
    t, signal, window: float | None = None, tol: float = 0.05, *, z: float = 2.0
) -> dict:
    """Decide whether a probe signal has become statistically steady.

    Criterion. Take the last two adjacent windows of duration ``window`` (default: a quarter of
    the record, so the two cover its second half): A = (t_end - 2W, t_end - W], B = (t_end - W,
    t_end]. The signal's scale is its RMS over A and B together, ``S = sqrt(mean^2 + var)``
    (so a probe whose mean is near zero, as in the recirculation zone, is judged against its
    fluctuations). The record is steady when both

    * the mean has not drifted: ``|mean_B - mean_A| <= tol * S + z * sqrt(se_mA^2 + se_mB^2)``;
    * the spread has not changed: ``|std_B - std_A| <= tol * S + z * sqrt(se_sA^2 + se_sB^2)``;

    where the standard errors come from the scatter of the means (standard deviations) of
    ten contiguous sub-batches of each window, which accounts roughly for autocorrelation shorter
    than a sub-batch. The z-terms keep sampling noise of a short record from being called a
    drift; ``tol`` is the drift, relative to the signal's scale, that is tolerated regardless.

    Suggested averaging start: the MSER-5 truncation point of the whole record
    (:func:`mser_truncation`, White 1997), returned as a time. Samples are treated as equally
    spaced for that heuristic.

    Parameters
    ----------
    t, signal : (n,) sample times (increasing) and values.
    window : comparison window duration; default (t_end - t_0) / 4.
    tol : tolerated relative drift of mean and standard deviation.
    z : multiple of the sampling standard error that is also tolerated.

    Returns
    -------
    dict with ``steady`` (bool), ``t_start`` (suggested averaging start time), ``start_at_limit``
    (the MSER minimum sits at half the record: transient possibly not over), ``window``,
    ``scale``, ``mean_a``, ``mean_b``, ``std_a``, ``std_b``, ``mean_drift``, ``mean_allowed``,
    ``std_drift``, ``std_allowed`` and ``criterion`` (a one-line statement of the test).
    """
    t = np.asarray(t, dtype=float).ravel()
    x = np.asarray(signal, dtype=float).ravel()
    if t.shape != x.shape:
        raise ValueError(f"t {t.shape} and signal {x.shape} differ in length")
    keep = np.isfinite(t) & np.isfinite(x)
    t, x = t[keep], x[keep]
    if t.size < 2 or not np.all(np.diff(t) > 0):
        raise ValueError("t must be increasing with at least 2 finite samples")
    w = (t[-1] - t[0]) / 4.0 if window is None else float(window)
    if not w > 0:
        raise ValueError("window must be positive")
    in_b = t > t[-1] - w
    in_a = (t > t[-1] - 2 * w) & ~in_b
    if in_a.sum() < 2 * N_SUB or in_b.sum() < 2 * N_SUB:
        raise ValueError(
            f"each comparison window needs at least {2 * N_SUB} samples "
            f"(got {int(in_a.sum())} and {int(in_b.sum())})"
        )
    ma, sa, se_ma, se_sa = _window_stats(x[in_a])
    mb, sb, se_mb, se_sb = _window_stats(x[in_b])
    both = x[in_a | in_b]
    scale = float(math.sqrt(both.mean() ** 2 + both.var()))
    mean_allowed = tol * scale + z * math.hypot(se_ma, se_mb)
    std_allowed = tol * scale + z * math.hypot(se_sa, se_sb)
    mean_drift = abs(mb - ma)
    std_drift = abs(sb - sa)
    steady = bool(mean_drift <= mean_allowed and std_drift <= std_allowed)
    i0, at_limit = mser_truncation(x, 5)
    return {
        "steady": steady,
        "t_start": float(t[i0]),
        "start_at_limit": bool(at_limit),
        "window": w,
        "scale": scale,
        "mean_a": ma,
        "mean_b": mb,
        "std_a": sa,
        "std_b": sb,
        "mean_drift": mean_drift,
        "mean_allowed": mean_allowed,
        "std_drift": std_drift,
        "std_allowed": std_allowed,
        "criterion": (
            f"last two windows of {w:g}: |d mean| and |d std| each <= {tol:g} x RMS "
            f"+ {z:g} x standard error (10 sub-batches per window)"
        ),
    }


def batch_means_interval(series, n_batches: int = 10, confidence: float = 0.95) -> dict:
    """Confidence interval of the mean of a correlated series by the method of batch means.

    The series (NaN entries dropped and counted) is cut into ``n_batches`` contiguous batches of
    equal length b = n // n_batches; the first n - b * n_batches samples (the oldest) are
    discarded. With batch means m_k, the estimate is their average and the half-width is
    ``t_{(1+confidence)/2, n_batches-1} * s_m / sqrt(n_batches)``, s_m the sample standard
    deviation of the m_k (Student t, n_batches - 1 degrees of freedom). The interval is exact for
    iid normal data and asymptotically valid for a stationary series once the batches are much
    longer than its correlation time (the batch-means method as in Law & Kelton, Simulation
    Modeling and Analysis, ch. 9, output analysis of a single system).

    Returns
    -------
    dict with ``mean``, ``half_width``, ``low``, ``high``, ``confidence``, ``n_batches``,
    ``batch_size``, ``n_samples`` (used), ``n_nan`` (dropped), ``min`` and ``max`` (of all finite
    values of the series) and ``batch_means`` (list).
    """
    from scipy import stats as sps

    x = np.asarray(series, dtype=float).ravel()
    fin = np.isfinite(x)
    n_nan = int((~fin).sum())
    x = x[fin]
    n_batches = int(n_batches)
    if n_batches < 2:
        raise ValueError("n_batches must be at least 2")
    if not 0 < confidence < 1:
        raise ValueError("confidence must lie in (0, 1)")
    b = x.size // n_batches
    if b < 1:
        raise ValueError(f"{x.size} finite samples cannot fill {n_batches} batches")
    used = x[x.size - b * n_batches :]
    m = used.reshape(n_batches, b).mean(axis=1)
    s = float(np.std(m, ddof=1))
    t = float(sps.t.ppf(0.5 * (1.0 + confidence), n_batches - 1))
    half = t * s / math.sqrt(n_batches)
    mean = float(m.mean())
    return {
        "mean": mean,
        "half_width": half,
        "low": mean - half,
        "high": mean + half,
        "confidence": float(confidence),
        "n_batches": n_batches,
        "batch_size": int(b),
        "n_samples": int(used.size),
        "n_nan": n_nan,
        "min": float(x.min()),
        "max": float(x.max()),
        "batch_means": m.tolist(),
    }


def lag1_correlation(values, detrend: bool = False) -> float:
    """Lag-1 autocorrelation of a short series of batch means, corrected for its small-sample
    bias and floored at 0.

    The estimate r = Σ e_k e_{k+1} / Σ e_k² of the deviations e_k (from the mean, or with
    ``detrend`` from the least-squares line) is biased low for an AR(1) series of K values:
    E r ≈ φ − (1 + 3φ)/K (Marriott & Pope 1954, "Bias in the estimation of autocorrelations",
    Biometrika 41:390; Kendall 1954). Inverting it gives φ̂ = (K r + 1)/(K − 3). The result is
    clipped to [0, 0.99]: a negative φ̂ (batch means alternating) would narrow an interval,
    and no correction is made in that direction. With fewer than 5 values there is nothing
    to estimate, and 0 is returned.
    """
    m = np.asarray(values, dtype=float).ravel()
    m = m[np.isfinite(m)]
    k = m.size
    if k < 5:
        return 0.0
    if detrend:
        idx = np.arange(k, dtype=float) - 0.5 * (k - 1)
        e = m - m.mean() - idx * float((idx * (m - m.mean())).sum() / (idx * idx).sum())
    else:
        e = m - m.mean()
    ss = float((e * e).sum())
    if ss == 0.0:
        return 0.0
    r = float((e[:-1] * e[1:]).sum()) / ss
    return float(min(max((k * r + 1.0) / (k - 3.0), 0.0), 0.99))


def correlated_mean_interval(batch_means, confidence: float = 0.95) -> dict:
    """Confidence interval of the mean of consecutive batch means that may be serially
    correlated (batches shorter than the metric's correlation time, such as the step's
    2-unit batches of a reattachment point that wanders over tens of time units).

    The batch means are modelled as an AR(1) series with lag-1 correlation φ
    (:func:`lag1_correlation`, bias-corrected). The variance of the mean of K such values is
    s²/K · (1 + φ)/(1 − φ) for K ≫ 1, so they carry as much information as
    K_e = K (1 − φ)/(1 + φ) independent ones (the effective sample size; Bayley & Hammersley
    1946; Santer et al. 2000, J. Geophys. Res. 105:7337, eq. 6). The half-width is
    ``t_{(1+confidence)/2, K_e − 1} · s / sqrt(K_e)``, s the sample standard deviation of the
    batch means. With φ = 0 it is the plain batch-means interval of
    :func:`batch_means_interval`.

    Returns the keys of :func:`batch_means_interval` (of the batch means as batches of one)
    plus ``lag1`` (φ) and ``effective_batches`` (K_e). Needs at least 2 finite values.
    """
    from scipy import stats as sps

    m = np.asarray(batch_means, dtype=float).ravel()
    n_nan = int((~np.isfinite(m)).sum())
    m = m[np.isfinite(m)]
    k = m.size
    if k < 2:
        raise ValueError(f"{k} finite batch means: at least 2 are needed for an interval")
    if not 0 < confidence < 1:
        raise ValueError("confidence must lie in (0, 1)")
    phi = lag1_correlation(m)
    k_e = k * (1.0 - phi) / (1.0 + phi)
    s = float(np.std(m, ddof=1))
    t = float(sps.t.ppf(0.5 * (1.0 + confidence), max(k_e - 1.0, 1.0)))
    half = t * s / math.sqrt(k_e)
    mean = float(m.mean())
    return {"mean": mean, "half_width": half, "low": mean - half, "high": mean + half,
            "confidence": float(confidence), "n_batches": int(k), "batch_size": 1,
            "n_samples": int(k), "n_nan": n_nan, "min": float(m.min()), "max": float(m.max()),
            "batch_means": m.tolist(), "lag1": phi, "effective_batches": float(k_e)}


def stationarity(batch_means, significance: float = SIGNIFICANCE) -> dict:
    """Is a time-averaged metric stationary over its window? Two tests on its batch means
    m_0 .. m_{K-1} (consecutive, equally long batches of the window, as for its interval),
    each at ``significance``/2, so that a stationary window fails either by chance at most
    ``significance`` of the time (Bonferroni):

    * **trend**: the least-squares slope b of m_k against k, with its standard error
      s_b = s_r / sqrt(Σ (k − k̄)²) (s_r the residual standard deviation); t = b / s_b
      against Student's t, two-sided;
    * **halves**: the mean of the first ⌊K/2⌋ batch means against that of the last ⌊K/2⌋
      (Welch's t-test, unequal variances).

    A drift of the mean over the window, such as a transient still dying out, makes the batch
    means trend and the halves differ.

    **Serial correlation.** Batch means that are shorter than the metric's correlation time
    are correlated, and tests that take them as independent reject a stationary window far
    more often than stated: for AR(1) batch means with φ = 0.7, K = 25, the uncorrected pair
    of tests fails 45 % of stationary windows. So both tests use the effective sample size
    (Santer et al. 2000, J. Geophys. Res. 105:7337, eqs. 3-6): with φ the bias-corrected lag-1
    correlation of the trend's residuals (:func:`lag1_correlation`), the variances are
    multiplied by (1 + φ)/(1 − φ) and the degrees of freedom use K_e = K (1 − φ)/(1 + φ)
    (K_e − 2 for the slope, K_e/2 − 1 per half for Welch, floored at 2 and 1: a window
    of fewer effective batches is still judged, on the widened variances, and reports its
    K_e). With fewer than 4 batch means nothing is judged (``stationary`` None).

    Returns a dict: ``stationary`` (True / False / None), ``drift`` (b·(K − 1), the change of
    the mean across the window the trend implies), ``trend_p``, ``halves_difference`` (last
    half minus first), ``halves_p``, ``batches`` (K), ``lag1`` (φ), ``effective_batches``
    (K_e), ``significance`` and ``test`` (one line).
    """
    from scipy import stats as sps

    m = np.asarray(batch_means, dtype=float).ravel()
    m = m[np.isfinite(m)]
    k = m.size
    out = {"stationary": None, "batches": int(k), "significance": float(significance),
           "test": (f"trend of the batch means (t-test on the slope) and first against "
                    f"second half (Welch), each two-sided at {significance / 2:g}, with the "
                    f"effective number of batches of their lag-1 correlation")}
    if k < 4:
        out["reason"] = f"{k} batch means: at least 4 are needed to judge"
        return out
    phi = lag1_correlation(m, detrend=True)
    inflation = (1.0 + phi) / (1.0 - phi)
    k_e = k / inflation
    out.update(lag1=phi, effective_batches=float(k_e))
    alpha = 0.5 * significance
    idx = np.arange(k, dtype=float)
    dk = idx - idx.mean()
    slope = float((dk * (m - m.mean())).sum() / (dk * dk).sum())
    resid = m - m.mean() - slope * dk
    s_r = float(np.sqrt((resid * resid).sum() / (k - 2) * inflation))
    if s_r == 0.0:
        trend_p = 1.0 if slope == 0.0 else 0.0
    else:
        t = slope / (s_r / math.sqrt(float((dk * dk).sum())))
        trend_p = float(2.0 * sps.t.sf(abs(t), max(k_e - 2.0, 2.0)))
    half = k // 2
    a, b = m[:half], m[k - half:]
    diff = float(b.mean() - a.mean())
    va = float(np.var(a, ddof=1)) / half * inflation
    vb = float(np.var(b, ddof=1)) / half * inflation
    if va + vb == 0.0:
        halves_p = 1.0 if diff == 0.0 else 0.0
    else:
        dof_half = max(half / inflation - 1.0, 1.0)
        dof = (va + vb) ** 2 / ((va * va + vb * vb) / dof_half)
        halves_p = float(2.0 * sps.t.sf(abs(diff) / math.sqrt(va + vb), dof))
    out.update(stationary=bool(trend_p > alpha and halves_p > alpha),
               drift=slope * (k - 1), trend_p=trend_p, halves_difference=diff,
               halves_p=halves_p)
    return out
