"""detectors.release: the slow filter starts an alarm, the fast one ends it, at the times the filters' decays give."""

import numpy as np
import pandas as pd
import pytest

from detectors import REGISTRY, FastRelease, GMMDetector, LowPassedAdaptiveGMM, LowPassedGMM, LowPassedTR
from detectors.base import shared_fits_key
from gmmcd_env.core.constants import CONTROL_DT as DT
from tests.detectors.support import synthetic

FIT = synthetic(n_joints=2, n=5000, seed=3)


def contact(step: float, start: float = 1.0, duration: float = 1.0, n: int = 1500) -> pd.DataFrame:
    """Two joints at rest without noise, and a residual step of ``step`` Nm on joint 1 during the contact."""
    t = np.arange(n) * DT
    r1 = np.where((t >= start) & (t < start + duration), step, 0.0)
    return pd.DataFrame({"t": t, "qd1": 0.0, "r1": r1, "qd2": 0.0, "r2": 0.0})


def alarm_end(detector, data: pd.DataFrame, after: float) -> float:
    """Time of the last alarm of ``data`` (s after ``after``)."""
    alarm = detector.predict(data)
    return float(data["t"][alarm].max()) - after


@pytest.fixture(scope="module")
def release():
    return FastRelease().fit(FIT)


def test_the_registered_row_ends_its_alarm_sooner_than_gmm_lp(release):
    """After a contact ends, GMM-lp-release's alarm ends at least 20 ms before GMM-lp's (its fast filter's 15 ms
    against the slow one's 50), and it covers the contact as GMM-lp does."""
    data = contact(1.0)
    gmm_lp = LowPassedGMM().fit(FIT)
    assert alarm_end(release, data, after=2.0) < alarm_end(gmm_lp, data, after=2.0) - 0.02
    during = (data["t"] >= 1.0) & (data["t"] < 2.0)
    assert release.predict(data)[during].mean() > 0.95 and gmm_lp.predict(data)[during].mean() > 0.95


def levels(det: FastRelease) -> tuple[float, float]:
    """The joint-1 residual (Nm, low-passed) at which a release detector of two TRs meets its threshold, slow and fast."""
    return tuple(part.detector_.scale_[0] * (median + det.threshold_ * unit)
                 for part, (median, unit) in zip((det.slow_, det.fast_), det.units_))


TWO_TRS = {"slow": LowPassedTR(time_constant=0.05), "fast": LowPassedTR(time_constant=0.02)}


def test_onset_follows_the_slow_filter_and_the_end_the_fast_one():
    """With two TRs, whose levels are closed-form: the alarm starts when the slow filter's rise A (1 - exp(-(t + dt) /
    tau_s)) reaches its level and ends when the fast filter's decay reaches its own (within one sample each)."""
    det = FastRelease(**TWO_TRS).fit(FIT)
    slow_level, fast_level = levels(det)
    step = 1.0
    alarm_times = contact(step)["t"][det.predict(contact(step))]
    onset = -det.slow_.time_constant * np.log(1 - slow_level / step) - DT
    end = det.fast_.time_constant * np.log(step / fast_level) - DT
    assert onset < end
    assert onset <= alarm_times.min() - 1.0 < onset + DT
    assert end - DT < alarm_times.max() - 2.0 <= end


def test_a_burst_the_slow_filter_does_not_reach_raises_no_alarm():
    """A 6 ms burst that takes the fast filter past its level but not the slow one past its own: no alarm, where
    the fast detector alone alarms."""
    det = FastRelease(**TWO_TRS).fit(FIT)
    slow_level, fast_level = levels(det)
    duration = 0.006
    rise_slow, rise_fast = (1 - np.exp(-duration / tc) for tc in (det.slow_.time_constant, det.fast_.time_constant))
    amplitude = 0.5 * (fast_level / rise_fast + slow_level / rise_slow)  # between the two filters' needs
    assert fast_level / rise_fast < amplitude < slow_level / rise_slow
    burst = contact(amplitude, duration=duration)
    assert det.fast_.predict(burst).any()
    assert not det.predict(burst).any()


def test_joint_scores_name_the_pushed_joint(release):
    """The alarm's joint is the pushed one, and the largest joint score is the row's score."""
    data = contact(1.0)
    joints = release.joint_scores(data)
    np.testing.assert_allclose(joints.max(axis=1), release.score_samples(data), rtol=0, atol=1e-12)
    alarm = release.predict(data)
    assert (joints[alarm].argmax(axis=1) == 0).all()


@pytest.mark.parametrize("part", [GMMDetector(), LowPassedAdaptiveGMM(), "not a detector"])
def test_parts_must_be_low_passed_memoryless_detectors(part):
    """A part that is no low-pass wrapper, or wraps a detector with memory, is refused with a clear error."""
    with pytest.raises(ValueError, match="low-pass wrapper"):
        FastRelease(slow=part).fit(FIT)


@pytest.mark.parametrize("parts", [{}, {"slow": LowPassedTR(), "fast": LowPassedGMM(time_constant=0.02)}])
def test_online_equals_offline(parts):
    """The compiled update of the registered parts, and each part's own update for other parts, give the offline
    scores (to 1e-12, relative where a contact's -log density reaches the hundreds: compiled exp and log differ from
    numpy's in the last bits)."""
    det = FastRelease(**parts).fit(FIT)
    assert det._compiled == (not parts)
    data = pd.concat([contact(1.0), contact(-0.7, start=0.5)], ignore_index=True)
    data["t"] = np.arange(len(data)) * DT
    data["qd1"] = np.sin(data["t"])
    data["episode"] = np.repeat([0, 1], len(data) // 2)
    det.reset()
    online = []
    for episode in (0, 1):
        det.reset()
        rows = data[data["episode"] == episode]
        online += [det.update(None, {"t": row.t, "qd": np.array([row.qd1, row.qd2]), "residual": np.array([row.r1, row.r2])})
                   for row in rows.itertuples()]
    np.testing.assert_allclose(online, det.score_samples(data), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("parts", [{}, TWO_TRS])
def test_a_nan_sample_makes_the_update_nan_until_reset(parts):
    """As GMM-lp's own update: a NaN residual gives NaN from then on (the filter holds it), not a silent score
    without that joint; reset starts afresh."""
    det = FastRelease(**parts).fit(FIT)
    info = {"qd": np.zeros(2), "residual": np.zeros(2)}
    det.reset()
    assert np.isfinite(det.update(None, {**info, "t": 0.0}))
    assert np.isnan(det.update(None, {**info, "t": DT, "residual": np.array([np.nan, 0.0])}))
    assert np.isnan(det.update(None, {**info, "t": 2 * DT, "residual": np.array([5.0, 0.0])}))
    det.reset()
    assert np.isfinite(det.update(None, {**info, "t": 0.0}))


def test_a_part_that_cannot_fit_is_named():
    """Both parts are low-passed GMMs: a fitting error says which part raised it."""
    with pytest.raises(ValueError, match=r"FastRelease \(slow part\).*'t'"):
        FastRelease().fit(FIT.drop(columns="t"))


def test_registered_row_shares_gmm_lps_fits():
    """GMM-lp-release is evaluated beside GMM-lp, whose mixtures it reuses."""
    assert REGISTRY["GMM-lp-release"].track == "unsupervised"
    assert shared_fits_key(REGISTRY["GMM-lp-release"]()) == shared_fits_key(LowPassedGMM())
