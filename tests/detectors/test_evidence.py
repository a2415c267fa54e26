"""Evidence over time: the two-sided CUSUM's delay on steps of known size, its resets, and GMR-cusum on a push."""

import math

import numpy as np
import pytest

from detectors import GMRCusum
from detectors.kernels import cusum, cusum_step
from tests.detectors.support import synthetic

DT = 0.002


def steps_to_cross(shift, reference, threshold, dt=DT):
    """Samples after a step of ``shift`` for the CUSUM to exceed ``threshold``: each adds (shift - k) dt."""
    return math.floor(threshold / ((shift - reference) * dt)) + 1


@pytest.mark.parametrize("shift", [1.0, 2.0, 4.0])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_delay_on_a_step_of_known_size(shift, sign):
    """Noise-free z: 0 for 100 samples, then sign * shift; the statistic first exceeds h exactly h / ((shift - k)
    dt) samples after the step, on either sign (h = 0.1003, off the multiples of an increment)."""
    z = np.zeros((600, 2))
    z[100:, 1] = sign * shift
    dt = np.full(600, DT)
    dt[0] = 0.0
    statistic = cusum(z, dt, 0.5)
    assert statistic.shape == (600, 2) and not statistic[:, 0].any()
    first = int(np.argmax(statistic[:, 1] > 0.1003))
    assert first - 99 == steps_to_cross(shift, 0.5, 0.1003)


def test_a_shift_below_the_reference_never_accumulates():
    """A sustained shift smaller than k leaves the statistic at 0."""
    z = np.full((1000, 1), 0.4)
    assert not cusum(z, np.full(1000, DT), 0.5).any()


def test_an_episode_start_resets():
    """dt = 0 marks an episode's first sample: the sums start afresh there."""
    z = np.full((10, 1), 3.0)
    dt = np.full(10, DT)
    dt[[0, 5]] = 0.0
    statistic = cusum(z, dt, 0.5)[:, 0]
    np.testing.assert_allclose(statistic[:5], statistic[5:])


def test_the_online_step_is_the_offline_recursion():
    """cusum_step, sample by sample, gives cusum's statistics on random deviations."""
    rng = np.random.default_rng(0)
    z, dt = rng.normal(0, 1.5, (300, 3)), rng.uniform(0.001, 0.003, 300)
    dt[0] = 0.0
    up, down = np.zeros(3), np.zeros(3)
    online = [cusum_step(up, down, row, step, 0.5) for row, step in zip(z, dt)]
    np.testing.assert_allclose(online, cusum(z, dt, 0.5).max(axis=1), rtol=0, atol=1e-15)


def test_delay_does_not_depend_on_the_sample_rate():
    """The same 3-sd step sampled at 500 Hz and at 2 kHz crosses the same threshold at the same time (within a
    sample of the slower rate): the statistic is in standard deviations x seconds."""
    times = []
    for rate in (500.0, 2000.0):
        t = np.arange(int(rate)) / rate
        z = np.where(t >= 0.5, 3.0, 0.0)[:, None]
        dt = np.diff(t, prepend=0.0)
        times.append(t[np.argmax(cusum(z, dt, 0.5)[:, 0] > 0.05)])
    assert abs(times[0] - times[1]) <= 1 / 500.0 + 1e-12


def test_gmr_cusum_alarms_on_a_push_after_the_expected_delay():
    """On synthetic friction data, a push adding 3 conditional standard deviations to joint 2's residual from
    t = 1 s raises the statistic above h = 0.1 after about h / (3 - k) = 40 ms (within 20 %: the noise adds to
    the sums); before the push the statistic stays below h."""
    detector = GMRCusum(reference=0.5).fit(synthetic(n=6000, seed=1))
    test = synthetic(n=1000, seed=2)
    _, var = detector.conditional(test[["qd1", "qd2"]].to_numpy())
    push = test["t"] >= 1.0
    test.loc[push, "r2"] += 3.0 * np.sqrt(var[push.to_numpy(), 1])
    score = detector.score_samples(test)
    threshold = 0.1
    assert score[~push.to_numpy()].max() < threshold
    delay = test["t"].to_numpy()[np.argmax(score > threshold)] - 1.0
    expected = threshold / (3.0 - detector.reference)
    assert abs(delay - expected) <= 0.2 * expected


def test_reference_must_be_non_negative():
    with pytest.raises(ValueError, match="reference"):
        GMRCusum(reference=-1.0).fit(synthetic())


def test_needs_time():
    """Without the column t there is no time to accumulate over: a clear error."""
    with pytest.raises(ValueError, match="'t'"):
        GMRCusum().fit(synthetic().drop(columns="t"))
