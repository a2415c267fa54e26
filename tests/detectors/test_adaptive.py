"""Online adaptation: the mixtures follow a shifted arm at the pace of their time constant, and learn nothing from
samples that alarm."""

import numpy as np
import pandas as pd
import pytest

from detectors import AdaptiveGMM, GMMDetector
from detectors.kernels import adapting_mixture_scores

DT = 0.002


def gaussian_frame(n, shift=0.0, seed=0, start=0.0):
    """One joint, qd and r independent N(0, 0.1^2), r shifted by ``shift``, sampled at 500 Hz from ``start``."""
    rng = np.random.default_rng(seed)
    return pd.DataFrame({"t": start + np.arange(n) * DT, "qd1": rng.normal(0, 0.1, n),
                         "r1": shift + rng.normal(0, 0.1, n)})


def test_a_single_component_mean_follows_at_the_time_constant():
    """One component fed the same sample x over and over: its mean approaches x as (1 - dt / tau)^n, exactly the
    exponential forgetting online EM gives with a constant responsibility of 1."""
    detector = AdaptiveGMM(n_components=1, time_constant=0.5).fit(gaussian_frame(5000))
    stats, packed = detector._stats0.copy(), detector._packed0.copy()
    start = packed[0, 0, 1]
    n = 250  # 0.5 s, one time constant
    x = np.full((n, 1), 0.05)
    dt = np.full(n, DT)
    adapting_mixture_scores(x, x, dt, stats, packed, np.inf, 0.5, 1e-6)
    expected = 0.05 + (start - 0.05) * (1 - DT / 0.5) ** n
    assert packed[0, 0, 1] == pytest.approx(expected, rel=1e-9)


def test_follows_a_shifted_arm_and_the_fixed_gmm_does_not():
    """Fitted on r ~ N(0, 0.1^2), then run for 6 time constants on r ~ N(0.15, 0.1^2) (1.5 standard deviations,
    mostly below the alarm threshold): over the last time constant the adapting detector's mean score is back
    within 0.05 of its score on unshifted data; the fixed GMM's stays more than 0.5 above it."""
    fit = gaussian_frame(20000, seed=1)
    adapting, fixed = AdaptiveGMM(n_components=1, time_constant=2.0).fit(fit), GMMDetector(n_components=1).fit(fit)
    shifted = gaussian_frame(6000, shift=0.15, seed=2)  # 12 s
    late = shifted["t"].to_numpy() >= 10.0
    level = fixed.score_samples(gaussian_frame(6000, seed=3)).mean()
    assert abs(adapting.score_samples(shifted)[late].mean() - level) < 0.05
    assert fixed.score_samples(shifted)[late].mean() > level + 0.5


def test_learns_nothing_from_samples_that_alarm():
    """A run of samples far beyond the threshold leaves the mixtures as they were: the scores after it equal (to
    rounding of the sample times) those of the same run with the loud samples cut out and the clock closed over
    the gap."""
    detector = AdaptiveGMM(n_components=2, time_constant=0.1).fit(gaussian_frame(5000))  # 0.1 s: it learns fast
    loud = gaussian_frame(400, seed=4)
    loud.loc[100:199, "r1"] += 5.0  # 50 standard deviations: every one of them alarms
    assert (detector.score_samples(loud)[100:200] > detector.threshold_).all()
    cut = loud.drop(index=range(100, 200)).reset_index(drop=True).assign(t=np.arange(300) * DT)
    np.testing.assert_allclose(detector.score_samples(loud)[200:], detector.score_samples(cut)[100:], rtol=1e-12)


def test_each_episode_starts_from_the_fitted_mixtures():
    """Two episodes in one frame: the second one's scores equal those of the same episode scored alone."""
    detector = AdaptiveGMM(n_components=1, time_constant=1.0).fit(gaussian_frame(5000))
    first, second = gaussian_frame(1000, shift=0.2, seed=5), gaussian_frame(1000, seed=6)
    both = pd.concat([first.assign(episode=0), second.assign(episode=1)], ignore_index=True)
    np.testing.assert_array_equal(detector.score_samples(both)[1000:], detector.score_samples(second))


def test_time_constant_must_be_positive():
    with pytest.raises(ValueError, match="time_constant"):
        AdaptiveGMM(time_constant=0.0).fit(gaussian_frame(100))
