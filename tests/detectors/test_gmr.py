"""GMR: the paper's mixture as a regression of the residual on the velocity (hand-built data with a known answer)."""

import numpy as np
import pandas as pd
import pytest

from detectors import GMRDetector


def friction_like(v):
    """A known conditional mean: Coulomb-like (smoothed) plus viscous, of the sign a residual shows."""
    return -0.5 * np.tanh(5.0 * v) - 0.3 * v


NOISE = 0.03  # Nm, the known conditional standard deviation


@pytest.fixture(scope="module")
def known():
    """20000 samples of r = friction_like(qd) + N(0, NOISE^2), qd uniform over +-1.5 rad/s."""
    rng = np.random.default_rng(0)
    qd = rng.uniform(-1.5, 1.5, 20000)
    return pd.DataFrame({"qd1": qd, "r1": friction_like(qd) + rng.normal(0.0, NOISE, len(qd))})


GRID = np.linspace(-1.2, 1.2, 101)


def on_grid(detector):
    return detector.predict_residual(pd.DataFrame({"qd1": GRID, "r1": np.zeros_like(GRID)}))[:, 0]


def test_recovers_a_known_conditional_mean(known):
    """E[r | qd] follows the nonlinear mean within the noise (RMS error below NOISE over the grid); a single
    component, a straight line, cannot (its error is more than three times as large)."""
    error = np.sqrt(np.mean((on_grid(GMRDetector().fit(known)) - friction_like(GRID)) ** 2))
    line = np.sqrt(np.mean((on_grid(GMRDetector(n_components=1).fit(known)) - friction_like(GRID)) ** 2))
    assert error < NOISE
    assert line > 3 * NOISE


def test_conditional_spread_is_the_noise_away_from_the_switch(known):
    """Where the mean is smooth (|qd| > 0.5), the conditional standard deviation is the known noise within a half."""
    detector = GMRDetector().fit(known)
    _, var = detector.conditional(GRID[:, None])
    sd = np.sqrt(var[np.abs(GRID) > 0.5, 0])
    assert 0.5 * NOISE < np.median(sd) < 1.5 * NOISE


def test_single_component_is_least_squares(known):
    """With one component GMR is the linear regression of r on qd: slope and intercept equal numpy's fit (to
    1e-5: scikit-learn adds 1e-6 to each variance)."""
    detector = GMRDetector(n_components=1).fit(known)
    slope, intercept = np.polyfit(known["qd1"], known["r1"], 1)
    predicted = on_grid(detector)
    np.testing.assert_allclose(predicted, intercept + slope * GRID, rtol=0, atol=1e-5)


def test_deviation_is_signed_and_normalised(known):
    """A residual 4 noise deviations above the mean has deviation about +4 and score about 4; below, about -4."""
    detector = GMRDetector().fit(known)
    qd = np.array([-0.9, 0.8])
    mean = friction_like(qd)
    rows = pd.DataFrame({"qd1": np.r_[qd, qd], "r1": np.r_[mean + 4 * NOISE, mean - 4 * NOISE]})
    z = detector.deviation(rows)[:, 0]
    np.testing.assert_allclose(z, [4, 4, -4, -4], rtol=0.5)
    assert np.all(np.sign(z) == [1, 1, -1, -1])
    np.testing.assert_array_equal(detector.score_samples(rows), np.abs(z))


def test_compiled_update_equals_the_offline_deviation(known):
    """The 500 Hz update's compiled closed form gives the offline scores (1e-12) of random samples."""
    detector = GMRDetector().fit(known)
    rows = known.sample(200, random_state=1).reset_index(drop=True)
    online = [detector.update(None, {"qd": np.array([row.qd1]), "residual": np.array([row.r1])})
              for row in rows.itertuples()]
    np.testing.assert_allclose(online, detector.score_samples(rows), rtol=0, atol=1e-12)


def test_shares_the_gmm_mixtures(known):
    """GMR conditions the paper's GMM's own mixtures: the same K per joint and the same means."""
    from detectors import GMMDetector

    gmm, gmr = GMMDetector().fit(known), GMRDetector().fit(known)
    assert gmm.n_components_ == gmr.n_components_
    np.testing.assert_array_equal(gmm.mixtures_[0].means_, gmr.mixtures_[0].means_)
