"""The detectors' compiled kernels: per-sample updates for the 500 Hz loop and recursions numpy cannot vectorise.

Imported on first use (``import detectors`` does not load numba).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

LOG_2PI = math.log(2.0 * math.pi)
HALF_SQRT = 1.0 / math.sqrt(2.0)  # GMMDetector._pack stores the Cholesky factors over sqrt(2)


@njit(cache=True)
def sample_deviation(qd, r, q_mean, q_precision, q_const, r_at_q_mean, slope, cond_var, floor):  # pragma: no cover
    """``detectors.gmr.GMRDetector.conditional``'s deviation for one sample (``qd``, ``r``: one per joint), compiled for the
    500 Hz loop (numpy's per-call overhead on joints x K arrays costs tens of microseconds);
    tests/detectors/test_gmr.py checks it against the offline scores."""
    joints, components = q_mean.shape
    z = np.empty(joints)
    for j in range(joints):
        peak = -np.inf
        for k in range(components):
            d = qd[j] - q_mean[j, k]
            peak = max(peak, q_const[j, k] - 0.5 * q_precision[j, k] * d * d)
        total = mean = second = 0.0
        for k in range(components):
            d = qd[j] - q_mean[j, k]
            w = math.exp(q_const[j, k] - 0.5 * q_precision[j, k] * d * d - peak)
            line = r_at_q_mean[j, k] + slope[j, k] * d
            total += w
            mean += w * line
            second += w * (cond_var[j, k] + line * line)
        mean /= total
        var = max(second / total - mean * mean, floor[j])
        z[j] = (r[j] - mean) / math.sqrt(var)
    return z


@njit(cache=True)
def cusum_step(up, down, z, dt, reference):  # pragma: no cover - compiled; tests/detectors/test_evidence.py checks it
    """One sample of the two-sided CUSUM: advance ``up`` and ``down`` (per joint, in place) by deviations ``z`` over
    ``dt`` seconds; return the largest of them."""
    best = 0.0
    for j in range(z.shape[0]):
        up[j] = max(0.0, up[j] + (z[j] - reference) * dt)
        down[j] = max(0.0, down[j] + (-z[j] - reference) * dt)
        best = max(best, up[j], down[j])
    return best


@njit(cache=True)
def cusum(z, dt, reference):  # pragma: no cover - compiled; tests/detectors/test_evidence.py checks it
    """Two-sided CUSUM of ``z`` (n x joints) over sample durations ``dt`` (n; 0 starts afresh): each joint's larger
    statistic of the two signs at each sample (n x joints)."""
    n, joints = z.shape
    up, down = np.zeros(joints), np.zeros(joints)
    out = np.empty((n, joints))
    for i in range(n):
        if dt[i] == 0.0:
            up[:] = 0.0
            down[:] = 0.0
        cusum_step(up, down, z[i], dt[i], reference)
        for j in range(joints):
            out[i, j] = max(up[j], down[j])
    return out


@njit(cache=True)
def mixture_log_density(qd, r, packed, lp):  # pragma: no cover - compiled; its callers' tests check it
    """log rho of one joint's sample (``qd``, ``r``) under its 2-D mixture (``packed``: K x (m0, m1, u00, u01, u11,
    const), as ``GMMDetector._pack`` stores them), the max-shifted log-sum-exp; each component's log density goes
    into ``lp`` (K), which the adapting mixture's responsibilities read."""
    peak = -np.inf
    for k in range(packed.shape[0]):
        d0 = qd - packed[k, 0]
        d1 = r - packed[k, 1]
        y0 = d0 * packed[k, 2]
        y1 = d0 * packed[k, 3] + d1 * packed[k, 4]
        lp[k] = packed[k, 5] - (y0 * y0 + y1 * y1)
        peak = max(peak, lp[k])
    total = 0.0
    for k in range(packed.shape[0]):
        total += math.exp(lp[k] - peak)
    return peak + math.log(total)


@njit(cache=True)
def adapting_mixture_scores(qd, r, dt, stats, packed, gate, time_constant, reg):  # pragma: no cover
    """-log rho of each sample and joint (n x joints) of one episode under per-joint 2-D mixtures that follow the
    data: after each sample whose largest score over joints is at or below ``gate``, an online EM step (Cappe and
    Moulines, J. R. Stat. Soc. B 71(3), 2009) with step dt / ``time_constant`` moves each component's sufficient
    statistics ``stats`` (joints x K x 6: weight, weighted mean (2), weighted second moment (3)) towards the
    sample, by its responsibility, and ``packed`` (joints x K x 6: m0, m1, u00, u01, u11, const as ``GMMDetector._pack``
    stores them) follows. Both advance in place; ``reg`` is added to the variances (scikit-learn's reg_covar).
    tests/detectors/test_adaptive.py checks it."""
    n, joints = qd.shape
    components = packed.shape[1]
    out = np.empty((n, joints))
    lp = np.empty((joints, components))
    log_rho = np.empty(joints)
    for i in range(n):
        worst = -np.inf
        for j in range(joints):
            log_rho[j] = mixture_log_density(qd[i, j], r[i, j], packed[j], lp[j])
            out[i, j] = -log_rho[j]
            worst = max(worst, -log_rho[j])
        if worst > gate or dt[i] <= 0.0:
            continue
        eta = min(1.0, dt[i] / time_constant)
        for j in range(joints):
            x0, x1 = qd[i, j], r[i, j]
            for k in range(components):
                s = stats[j, k]
                g = math.exp(lp[j, k] - log_rho[j])
                s[0] += eta * (g - s[0])
                s[1] += eta * (g * x0 - s[1])
                s[2] += eta * (g * x1 - s[2])
                s[3] += eta * (g * x0 * x0 - s[3])
                s[4] += eta * (g * x0 * x1 - s[4])
                s[5] += eta * (g * x1 * x1 - s[5])
                if s[0] <= 1e-300:
                    continue
                w = s[0]
                mu0, mu1 = s[1] / w, s[2] / w
                a = s[3] / w - mu0 * mu0 + reg
                b = s[4] / w - mu0 * mu1
                c = s[5] / w - mu1 * mu1 + reg
                l00 = math.sqrt(a)
                l10 = b / l00
                l11 = math.sqrt(max(c - l10 * l10, reg))
                u00, u01, u11 = 1.0 / l00, -l10 / (l00 * l11), 1.0 / l11
                p = packed[j, k]
                p[0], p[1] = mu0, mu1
                p[2], p[3], p[4] = u00 * HALF_SQRT, u01 * HALF_SQRT, u11 * HALF_SQRT
                p[5] = math.log(w) - LOG_2PI + math.log(u00) + math.log(u11)
    return out


@njit(cache=True)
def release_sample_score(qd, r, slow, fast, a_slow, a_fast, slow_packed, fast_packed, units,
                         advance_fast_residual):  # pragma: no cover - compiled; tests/detectors/test_release.py checks it
    """``detectors.release.FastRelease``'s score of one sample for two low-passed GMMs (the registered rows): advance
    each filter's (qd, r) (``slow``, ``fast``: 2 x joints) in place by its coefficient (0 at an episode's first
    sample; the fast residual's only if ``advance_fast_residual``, else the caller has set it), then the largest over
    joints of min(z_slow, z_fast), each z from a mixture's -log rho (``GMMDetector._pack``'s arrays, stacked
    joints x K x 6); ``units``: the four (median, unit) numbers of ``units_``."""
    worst = -np.inf
    finite = True
    lp = np.empty(max(slow_packed.shape[1], fast_packed.shape[1]))
    for j in range(qd.shape[0]):
        for state, a, residual in ((slow, a_slow, True), (fast, a_fast, advance_fast_residual)):
            state[0, j] = a * state[0, j] + (1.0 - a) * qd[j]
            if residual:
                state[1, j] = a * state[1, j] + (1.0 - a) * r[j]
        z_slow = (-mixture_log_density(slow[0, j], slow[1, j], slow_packed[j], lp) - units[0]) / units[1]
        z_fast = (-mixture_log_density(fast[0, j], fast[1, j], fast_packed[j], lp) - units[2]) / units[3]
        finite = finite and math.isfinite(z_slow) and math.isfinite(z_fast)
        worst = max(worst, min(z_slow, z_fast))
    # a NaN in a filter stays there until reset, as in LowPassed's update: say so (max and min would drop it)
    return worst if finite else np.nan


@njit(cache=True)
def free_decay_step(r, t, previous, b, gain, windows, variance, level, target, out):  # pragma: no cover - compiled
    """One sample of ``detectors.free_decay``'s residual filter, every joint: ``r`` (m x joints) and ``t`` (m) the
    episode's samples up to the present (the last row), ``previous`` the filter's value at the sample before, ``b``
    its low-pass coefficient for this step. The low-passed value goes into ``out``, unless over one of the trailing
    ``windows`` (s) the observer's free decay c exp(-gain (t - t_start)) fits the samples better than a constant by
    a log-likelihood ratio above ``level`` (white noise of ``variance`` per joint): then the decay fit's present
    value, if that is nearer zero (``target`` 0). With ``target`` 1 the decay runs to a fitted level instead of zero,
    b + c exp(...) (the observer's response to a step of the disturbance to b), and the filter restarts at b, the
    disturbance now. With ``target`` 2 the test is the first one and the filter restarts at zero, the disturbance that
    the free decay implies."""
    m, joints = r.shape
    last = t[m - 1]
    best, present = np.full(joints, -np.inf), np.zeros(joints)
    weights = np.empty(m)
    for width in windows:  # a window's start and weights depend on the times only: once for every joint
        start = m - 1
        while start > 0 and last - t[start - 1] < width - 1e-9:
            start -= 1
        if start == 0 or m - start < 2:  # a window must lie inside the episode, with an earlier sample
            continue
        for i in range(start, m):
            weights[i] = math.exp(-gain * (t[i] - t[start]))
        count, weight_sum, norm = m - start, 0.0, 0.0
        for i in range(start, m):
            weight_sum += weights[i]
            norm += weights[i] * weights[i]
        spread = norm - weight_sum * weight_sum / count  # the decay's own variation about its mean, times count
        to_level = target == 1
        if to_level and not spread > 0.0:
            continue
        for j in range(joints):
            total, along = 0.0, 0.0
            for i in range(start, m):
                total += r[i, j]
                along += r[i, j] * weights[i]
            if to_level:  # least squares of b + c w against the constant: the RSS falls by c^2 times the spread
                c = (along - weight_sum * total / count) / spread
                ratio, restart = c * c * spread / (2.0 * variance[j]), (total - c * weight_sum) / count
            else:  # c w against the constant
                ratio = (along * along / norm - total * total / count) / (2.0 * variance[j])
                restart = along / norm * weights[m - 1] if target == 0 else 0.0
            if ratio > best[j]:
                best[j], present[j] = ratio, restart
    for j in range(joints):
        value = b * previous[j] + (1.0 - b) * r[m - 1, j]
        out[j] = present[j] if best[j] > level and abs(present[j]) < abs(value) else value


@njit(cache=True)
def free_decay_low_pass(r, t, coefficient, gain, windows, variance, level, target):  # pragma: no cover - compiled
    """``free_decay_step`` over whole episodes (rows in order; ``coefficient`` per row, -1 at an episode's first
    row, where the filter starts at the sample)."""
    n, joints = r.shape
    y = np.empty_like(r)
    begin = 0
    for k in range(n):
        if coefficient[k] < 0.0:
            begin = k
            y[k] = r[k]
            continue
        free_decay_step(r[begin : k + 1], t[begin : k + 1], y[k - 1], coefficient[k], gain, windows, variance, level,
                        target, y[k])
    return y


@njit(cache=True)
def tree_ensemble_sum(x, feature, threshold, left, right, leaf, value, roots, baseline):  # pragma: no cover - compiled
    """``detectors.supervised.BoostedClassifier``'s log-odds of one sample ``x`` (its features): the baseline plus each
    tree's leaf value, a node sending x left where x[feature] <= threshold, as scikit-learn's predictor does for
    numerical splits; tests/detectors/test_supervised.py checks it against ``decision_function``."""
    total = baseline
    for root in roots:
        node = root
        while not leaf[node]:
            node = left[node] if x[feature[node]] <= threshold[node] else right[node]
        total += value[node]
    return total


@njit(cache=True)
def supervised_sample_score(r, filtered, a, first, spread, numbers, feature, threshold, left, right, leaf, value, roots,
                            baseline):  # pragma: no cover - compiled; tests/detectors/test_supervised.py checks it
    """One sample of ``BoostedClassifier.update``: advance the residual's low-passes ``filtered`` (time constants x
    joints, in place; coefficients ``a``, or start them at ``r`` where ``first``), build each joint's features as
    ``BoostedClassifier._features`` does and return the largest joint's log-odds."""
    levels, joints = filtered.shape[0] + 1, r.shape[0]
    raw = np.empty(levels)
    x = np.empty(2 * levels)
    best = -np.inf
    for j in range(joints):
        raw[0] = r[j]
        for k in range(levels - 1):
            filtered[k, j] = r[j] if first else a[k] * filtered[k, j] + (1.0 - a[k]) * r[j]
            raw[k + 1] = filtered[k, j]
        factor = (-1.0 if raw[levels - 1] < 0 else 1.0) / spread[j]
        for k in range(levels):
            x[k] = raw[k] * factor
        for k in range(levels - 1):
            x[levels + k] = x[k] - x[k + 1]
        x[2 * levels - 1] = numbers[j]
        best = max(best, tree_ensemble_sum(x, feature, threshold, left, right, leaf, value, roots, baseline))
    return best
