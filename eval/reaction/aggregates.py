"""rliable's two aggregates, the interquartile mean and the probability of improvement, to the same bits.

rliable computes them through scipy (``scipy.stats.trim_mean`` and ``scipy.stats.mannwhitneyu``), whose
array-API and axis/NaN-policy wrappers cost about 0.4 ms a call here however small the matrix, and the
stratified bootstrap calls the aggregate once per resample: 2000 resamples x policies x metrics made the CIs
of ``evaluate-reaction --quick`` about 90 s of its run, 17 s with these (``benchmarks/reaction_statistics_speed.py``). These
are the same operations in numpy on the bare arrays; rliable's bootstrap still resamples, and a test
compares both with rliable's own to the bit.
"""

from __future__ import annotations

import numpy as np

IQM_CUT = 0.25  # rliable's aggregate_iqm: a 25 % trimmed mean


def interquartile_mean(scores: np.ndarray) -> float:
    """The mean of the middle half of every score (``rliable.metrics.aggregate_iqm``: scipy's ``trim_mean`` with
    0.25 cut, over the flattened runs x tasks matrix)."""
    flat = np.asarray(scores, dtype=float).ravel()
    low = int(IQM_CUT * flat.size)
    high = flat.size - low
    return np.mean(np.partition(flat, (low, high - 1))[low:high])


def improvement_probability(scores_x: np.ndarray, scores_y: np.ndarray) -> float:
    """P(X > Y) for a run of each on the same task, ties counting a half, averaged over tasks
    (``rliable.metrics.probability_of_improvement``: the Mann-Whitney U of x over the pairs, 0.5 where the two
    columns are equal)."""
    pairs = scores_x.shape[0] * scores_y.shape[0]
    probabilities = []
    for x, y in zip(scores_x.T, scores_y.T):
        if np.array_equal(x, y):
            probabilities.append(0.5)
            continue
        greater = np.count_nonzero(x[:, None] > y[None, :])
        ties = np.count_nonzero(x[:, None] == y[None, :])
        probabilities.append(np.float64(greater + 0.5 * ties) / pairs)  # U, a half-integer: exact, as scipy's
    return np.mean(probabilities)
