"""detectors.smoothed: the low-pass wrapper is the first-order recursion, at any sample rate, online as offline."""

import numpy as np
import pandas as pd
import pytest

import gmmcd_env  # noqa: F401  (registers the env id)
from detectors import (
    REGISTRY,
    AdaptiveGMM,
    LowPassed,
    TotalResidual,
)
from gmmcd_env.core.constants import CONTROL_DT as DT
from tests.detectors.support import LOW_PASSED, synthetic


@pytest.mark.parametrize("name", LOW_PASSED)
def test_low_passed_detectors_are_unsupervised_wrappers(name):
    """TR-lp, ID-f-lp, GMM-lp wrap the paper detector of the same name, GMM-lp-adapt the adapting GMM, on the
    unsupervised track."""
    det = REGISTRY[name]().fit(synthetic())
    assert REGISTRY[name].track == "unsupervised"
    inner = AdaptiveGMM if name == "GMM-lp-adapt" else REGISTRY[name.removesuffix("-lp")]
    assert type(det.detector_) is inner


def test_low_pass_is_the_first_order_recursion():
    """The wrapped detector sees y_k = a y_(k-1) + (1 - a) x_k with a = exp(-dt / tau), per episode."""
    data = synthetic(n_joints=1, n=400, seed=7)
    data["episode"] = np.repeat([0, 1], 200)
    det = REGISTRY["TR-lp"](time_constant=0.02).fit(data)
    smoothed = det._smooth(data)
    a = np.exp(-DT / 0.02)
    for episode in (0, 1):
        x = data.loc[data.episode == episode, "r1"].to_numpy()
        y = [x[0]]
        for v in x[1:]:
            y.append(a * y[-1] + (1 - a) * v)
        np.testing.assert_allclose(smoothed.loc[data.episode == episode, "r1"], y, rtol=0, atol=1e-12)
    np.testing.assert_allclose(det.score_samples(data), np.abs(smoothed["r1"]) / det.detector_.scale_[0], atol=1e-12)


def test_low_pass_follows_the_sample_rate():
    """The same continuous signal sampled at 500 Hz and at 2 kHz is smoothed alike (time constant in s)."""
    def sampled(rate):
        t = np.arange(0, 2.0, 1 / rate)
        return pd.DataFrame({"t": t, "qd1": np.sin(3 * t), "r1": np.sign(np.sin(5 * t))})

    det = REGISTRY["TR-lp"]()
    slow, fast = det._smooth(sampled(500.0)), det._smooth(sampled(2000.0))
    np.testing.assert_allclose(fast["r1"].to_numpy()[::4], slow["r1"].to_numpy(), atol=0.03)


def test_low_passed_uneven_sampling_matches_online():
    """With uneven sample times, online updates (reading info["t"]) equal offline scores."""
    data = synthetic(n_joints=2, n=600, seed=8)
    data["t"] = np.cumsum(np.random.default_rng(0).uniform(0.001, 0.004, 600))
    det = REGISTRY["ID-f-lp"]().fit(data)
    det.reset()
    online = [det.update(None, {"t": row.t, "qd": np.array([row.qd1, row.qd2]), "residual": np.array([row.r1, row.r2])})
              for row in data.itertuples()]
    np.testing.assert_allclose(online, det.score_samples(data), rtol=0, atol=1e-12)


def test_low_passed_keeps_the_wrapped_detectors_settings():
    """A wrapper left at its defaults keeps the wrapped detector's threshold and fit_quantile."""
    data = synthetic(seed=9)
    assert LowPassed(TotalResidual(threshold=5.0)).fit(data).threshold_ == 5.0
    quantile = LowPassed(TotalResidual(fit_quantile=0.5)).fit(data)
    assert abs(np.mean(quantile.score_samples(data) <= quantile.threshold_) - 0.5) < 0.01
    assert LowPassed(TotalResidual(threshold=5.0), threshold=2.0).fit(data).threshold_ == 2.0


def test_low_passed_needs_t():
    """Without a t column a low-passed detector says so."""
    with pytest.raises(ValueError, match="'t'"):
        REGISTRY["GMM-lp"]().fit(synthetic().drop(columns="t"))
