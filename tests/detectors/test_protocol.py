"""The detector protocol, for every registered detector: fit, score_samples, thresholds, online updates, joints."""

import numpy as np
import pytest
from scipy.special import logsumexp
from sklearn.base import clone
from sklearn.exceptions import NotFittedError

import gmmcd_env  # noqa: F401  (registers the env id)
from detectors import (
    REGISTRY,
    AdaptiveGMM,
    Detector,
    FastRelease,
    GMMDetector,
    GMRCusum,
    GMRDetector,
    IdentifiedFriction,
    LowPassed,
    LowPassedGMM,
    NominalFriction,
    TotalResidual,
)
from tests.detectors.support import LOW_PASSED, MEMORYLESS, NAMES, PAPER, frame_from_infos, synthetic, with_t

# The adapting GMM's online EM written out in Python costs about 1 ms a sample and joint: its reference runs on the
# first 2.5 s of the test run, which hold its alarm-free updates, alarms and the first push (1.0-3.3 s).
ADAPTING_REFERENCE_ROWS = 1250

FITTED_ATTRIBUTES = {
    "TR": {"joints_", "threshold_", "scale_"},
    "Nom-f": {"joints_", "threshold_", "scale_"},
    "ID-f": {"joints_", "threshold_", "scale_", "friction_"},
    "GMM": {"joints_", "threshold_", "mixtures_", "n_components_", "bic_"},
    "GMM-bic": {"joints_", "threshold_", "mixtures_", "n_components_", "bic_"},
    "GMM-cv": {"joints_", "threshold_", "mixtures_", "n_components_", "bic_", "cv_loglik_"},
    "TR-lp": {"joints_", "threshold_", "detector_"},
    "ID-f-lp": {"joints_", "threshold_", "detector_"},
    "GMM-lp": {"joints_", "threshold_", "detector_"},
    "GMR": {"joints_", "threshold_", "mixtures_", "n_components_", "bic_"},
    "GMR-cusum": {"joints_", "threshold_", "mixtures_", "n_components_", "bic_"},
    "GMM-lp-adapt": {"joints_", "threshold_", "detector_"},
    "GMM-lp-release": {"joints_", "threshold_", "slow_", "fast_", "units_"},
    "GMM-lp-decay": {"joints_", "threshold_", "slow_", "fast_", "units_"},
}


def test_registry_holds_the_paper_detectors():
    """REGISTRY maps TR, Nom-f, ID-f, GMM to Detector subclasses whose track is "paper"."""
    assert {"TR": TotalResidual, "Nom-f": NominalFriction, "ID-f": IdentifiedFriction,
            "GMM": GMMDetector}.items() <= REGISTRY.items()
    for name in PAPER:
        assert issubclass(REGISTRY[name], Detector)
        assert REGISTRY[name].track == "paper"


@pytest.mark.parametrize("name", NAMES)
def test_constructs_with_defaults_and_fit_returns_self(name):
    """Every detector constructs without arguments, sets no fitted attribute, and fit returns the detector."""
    det = REGISTRY[name]()
    assert not [a for a in vars(det) if a.endswith("_")]
    assert det.fit(synthetic()) is det


@pytest.mark.parametrize("name", NAMES)
def test_fitted_attributes_end_in_underscore(name):
    """After fit the documented fitted attributes exist, and every public attribute fit adds ends in '_'."""
    det = REGISTRY[name]()
    before = set(vars(det))
    det.fit(synthetic())
    added = {a for a in set(vars(det)) - before if not a.startswith("_")}
    assert FITTED_ATTRIBUTES[name] <= added
    assert all(a.endswith("_") for a in added), sorted(added)
    assert det.joints_ == [1, 2]
    for attr in FITTED_ATTRIBUTES[name] - {"joints_", "threshold_", "detector_", "slow_", "fast_", "units_"}:  # per joint
        assert len(getattr(det, attr)) == 2, attr


@pytest.mark.parametrize("name", NAMES)
def test_get_params_round_trips_through_clone(name):
    """get_params of a clone equals the original's (defaults and non-defaults), and a clone is unfitted."""
    det = REGISTRY[name]()
    assert clone(det).get_params() == det.get_params()
    det.set_params(threshold=3.0, fit_quantile=0.95)
    copy = clone(det)
    assert copy.get_params() == det.get_params()
    assert copy.get_params()["threshold"] == 3.0 and copy.get_params()["fit_quantile"] == 0.95
    det.fit(synthetic())
    assert not hasattr(clone(det), "threshold_")


@pytest.mark.parametrize("name", NAMES)
def test_score_one_finite_value_per_row(name, fitted, test_data):
    """score gives a 1-D array of one finite float per row of real test data."""
    scores = fitted[name].score_samples(test_data)
    assert isinstance(scores, np.ndarray)
    assert scores.shape == (len(test_data),)
    assert np.isfinite(scores).all()


@pytest.mark.parametrize("name", NAMES)
def test_unfitted_score_raises_not_fitted(name, test_data):
    """score and predict before fit raise NotFittedError naming the detector and telling to call fit."""
    det = REGISTRY[name]()
    for method in (det.score, det.predict):
        with pytest.raises(NotFittedError, match=rf"{type(det).__name__}.*fit"):
            method(test_data)


@pytest.mark.parametrize("name", NAMES)
def test_unfitted_update_raises_not_fitted(name, online_run):
    """update (and act) before fit raise NotFittedError naming the detector and telling to call fit."""
    det = REGISTRY[name]()
    obs, info = online_run[0]
    det.reset()
    for method in (det.update, det.act):
        with pytest.raises(NotFittedError, match=rf"{type(det).__name__}.*fit"):
            method(obs, info)


@pytest.mark.parametrize("name", NAMES)
def test_online_equals_offline(name, fitted, online_run):
    """reset then update per env step gives the offline scores of the same infos (1e-12); act equals predict."""
    det = fitted[name]
    frame = frame_from_infos([info for _, info in online_run])
    det.reset()
    online = np.array([det.update(obs, info) for obs, info in online_run])
    np.testing.assert_allclose(online, det.score_samples(frame), rtol=0, atol=1e-12)
    det.reset()
    actions = [det.act(obs, info) for obs, info in online_run]
    assert all(type(a) is int for a in actions)
    np.testing.assert_array_equal(actions, det.predict(frame).astype(int))


@pytest.mark.parametrize("name", NAMES)
def test_predict_is_score_above_threshold(name, fitted, test_data):
    """predict is the boolean array score > threshold_, and some test rows raise an alarm."""
    det = fitted[name]
    alarms = det.predict(test_data)
    assert alarms.dtype == bool
    np.testing.assert_array_equal(alarms, det.score_samples(test_data) > det.threshold_)
    assert alarms.any()


def assert_is_quantile(scores, threshold, q, tolerance=0.005):
    """``threshold`` is the q-quantile of ``scores``: at most q of them below it, at least q at or below it (within
    ``tolerance``; ties matter for a score with a point mass, as a CUSUM's zeros)."""
    assert np.mean(scores < threshold) <= q + tolerance
    assert np.mean(scores <= threshold) >= q - tolerance


@pytest.mark.parametrize("name", NAMES)
def test_default_threshold_is_fit_quantile(name, fitted, fit_data):
    """With threshold=None, fit_quantile (0.99) of the fitting data's scores lie at or below threshold_."""
    det = fitted[name]
    quantile = det.detector_.fit_quantile if name in LOW_PASSED else det.fit_quantile  # wrappers inherit it
    assert det.threshold is None and quantile == 0.99
    assert_is_quantile(det.score_samples(fit_data), det.threshold_, 0.99)


@pytest.mark.parametrize("name", NAMES)
def test_other_fit_quantile(name):
    """fit_quantile=0.9 puts the threshold at the 90 % quantile of the fitting data's scores."""
    data = synthetic()
    det = REGISTRY[name](fit_quantile=0.9).fit(data)
    assert_is_quantile(det.score_samples(data), det.threshold_, 0.9)


@pytest.mark.parametrize("name", NAMES)
def test_explicit_threshold_is_kept(name):
    """With an explicit threshold, threshold_ equals it (as a float) and predict uses it."""
    data = synthetic()
    det = REGISTRY[name](threshold=2.5).fit(data)
    assert det.threshold_ == 2.5 and isinstance(det.threshold_, float)
    np.testing.assert_array_equal(det.predict(data), det.score_samples(data) > 2.5)


def score_the_old_way(det, data):
    """The score by each detector's formula as it stood before joint_scores: max_i |r_i - expected_i| / s_i,
    -min_i log rho_i, and for a low-passed detector the wrapped one's on the smoothed data; for the detectors
    that came later, their formula written out: the GMR's largest |deviation|, its CUSUM's recursion in Python."""
    if hasattr(det, "detector_"):
        return score_the_old_way(det.detector_, det._smooth(data))
    if isinstance(det, FastRelease):  # min over the two parts' units, per joint, then the largest
        (slow_median, slow_unit), (fast_median, fast_unit) = det.units_
        return np.minimum((det.slow_.joint_scores(data) - slow_median) / slow_unit,
                          (det.fast_.joint_scores(data) - fast_median) / fast_unit).max(axis=1)
    qd = data[[f"qd{j}" for j in det.joints_]].to_numpy()
    r = data[[f"r{j}" for j in det.joints_]].to_numpy()
    if isinstance(det, AdaptiveGMM):
        return adapting_the_slow_way(det, qd, r, np.diff(data["t"].to_numpy(), prepend=data["t"].iloc[0]))
    if isinstance(det, GMRCusum):
        z, dt = det.deviation(data), np.diff(data["t"].to_numpy(), prepend=data["t"].iloc[0])
        up, down, out = np.zeros(z.shape[1]), np.zeros(z.shape[1]), []
        for zi, step in zip(z, dt):
            up = np.maximum(0.0, up + (zi - det.reference) * step)
            down = np.maximum(0.0, down + (-zi - det.reference) * step)
            out.append(max(up.max(), down.max()))
        return np.array(out)
    if isinstance(det, GMRDetector):
        return np.abs(det.deviation(data)).max(axis=1)
    if isinstance(det, GMMDetector):
        return -det.log_density(qd, r).min(axis=1)
    return (np.abs(r - det._expected(qd)) / det.scale_).max(axis=1)


def adapting_the_slow_way(det, qd, r, dt):
    """AdaptiveGMM's scores of one episode written out in numpy: score each sample under the present mixtures,
    then, if no joint alarms, move each component's weight, mean and second moment towards the sample by its
    responsibility, with step dt / time_constant (online EM)."""
    mixtures = [[{"w": w, "mu": mu.copy(), "second": cov - 1e-6 * np.eye(2) + np.outer(mu, mu)}
                 for w, mu, cov in zip(m.weights_, m.means_, m.covariances_)] for m in det.mixtures_]
    out = []
    for i in range(len(qd)):
        scores, responsibilities = [], []
        for j, components in enumerate(mixtures):
            x = np.array([qd[i, j], r[i, j]])
            log_densities = []  # in logs, as the kernel: far from every component a density underflows to 0
            for c in components:
                mu = c["mu"]
                cov = c["second"] - np.outer(mu, mu) + 1e-6 * np.eye(2)
                d = x - mu
                log_normal = -0.5 * d @ np.linalg.solve(cov, d) - np.log(2 * np.pi * np.sqrt(np.linalg.det(cov)))
                log_densities.append(np.log(c["w"]) + log_normal)
            log_total = logsumexp(log_densities)
            scores.append(-log_total)
            responsibilities.append(np.exp(np.array(log_densities) - log_total))
        out.append(max(scores))
        if max(scores) <= det.threshold_ and dt[i] > 0:
            eta = min(1.0, dt[i] / det.time_constant)
            for j, components in enumerate(mixtures):
                x = np.array([qd[i, j], r[i, j]])
                for c, g in zip(components, responsibilities[j]):
                    moment_sum = c["w"] * c["mu"]
                    c["second"] = (c["w"] * c["second"] + eta * (g * np.outer(x, x) - c["w"] * c["second"]))
                    moment_sum = moment_sum + eta * (g * x - moment_sum)
                    c["w"] = c["w"] + eta * (g - c["w"])
                    c["mu"], c["second"] = moment_sum / c["w"], c["second"] / c["w"]
    return np.array(out)


@pytest.mark.parametrize("name", NAMES)
def test_both_scores_in_one_call_are_each_methods_own(name, fitted, test_data):
    """score_samples_with_joints (what the leaderboard reads, in one pass where it can) gives score_samples and
    joint_scores bit for bit."""
    det = fitted[name]
    score, per_joint = det.score_samples_with_joints(test_data)
    assert score.tobytes() == det.score_samples(test_data).tobytes()
    assert per_joint.tobytes() == det.joint_scores(test_data).tobytes()


@pytest.mark.parametrize("name", NAMES)
def test_every_registered_detector_scores_a_frame_once(name, fitted):
    """The one pass applies to every registered row (through a low-pass wrapper, to the wrapped detector), so the
    leaderboard computes no joint score twice."""
    det = fitted[name]
    inner = det.detector_ if isinstance(det, LowPassed) else det
    assert inner._row_score_is_largest_joint()


class _MeanOfJoints(GMMDetector):
    """A plug-in whose row score is not the largest joint score."""

    def score_samples(self, data):
        return self.joint_scores(data).mean(axis=1)


class _LowPassedMean(LowPassedGMM):
    def score_samples(self, data):
        return self.joint_scores(data).mean(axis=1)


@pytest.mark.parametrize("plug_in", [_MeanOfJoints, _LowPassedMean])
def test_a_subclass_that_scores_rows_its_own_way_keeps_its_row_score(plug_in, fit_data, test_data):
    """A subclass overriding score_samples inherits no one-pass shortcut: both scores come from its own methods."""
    det = plug_in(n_components=1) if plug_in is _MeanOfJoints else plug_in(GMMDetector(n_components=1))
    det.fit(fit_data)
    score, per_joint = det.score_samples_with_joints(test_data)
    np.testing.assert_array_equal(score, per_joint.mean(axis=1))
    assert not np.array_equal(score, per_joint.max(axis=1))


@pytest.mark.parametrize("name", NAMES)
def test_joint_scores_max_is_score(name, fitted, test_data):
    """joint_scores gives one column per fitted joint whose row maximum is score, exactly, on real test data;
    score is bit for bit the formula it had before joint_scores existed."""
    det = fitted[name]
    per_joint = det.joint_scores(test_data)
    assert per_joint.shape == (len(test_data), len(det.joints_))
    score = det.score_samples(test_data)
    assert per_joint.max(axis=1).tobytes() == score.tobytes()
    if name == "GMM-lp-adapt":  # compiled against numpy's linear algebra: the same to rounding
        head = test_data.iloc[:ADAPTING_REFERENCE_ROWS]  # its scores are causal: the head's are the whole run's head
        np.testing.assert_allclose(score[: len(head)], score_the_old_way(det, head), rtol=1e-9)
    else:
        assert score.tobytes() == score_the_old_way(det, test_data).tobytes()


@pytest.mark.parametrize("name", NAMES)
def test_joint_scores_follow_joints_order(name):
    """Column k of joint_scores is joint joints_[k]: a huge residual on joint 4 raises only the second column
    (at row 5: a CUSUM's first sample of an episode is 0 whatever it holds; an adapting mixture learns nothing
    from a sample that alarms on any joint, so there the other joint is untouched until row 5 only)."""
    det = REGISTRY[name]().fit(synthetic(joints=[2, 4], seed=1))
    test = synthetic(joints=[2, 4], n=50, seed=2)
    before = det.joint_scores(test)
    test.loc[5, "r4"] += 5000.0
    after = det.joint_scores(test)
    assert after[5, 1] > before[5, 1] + 10
    untouched = slice(0, 6) if name == "GMM-lp-adapt" else slice(None)
    np.testing.assert_array_equal(after[untouched, 0], before[untouched, 0])


def test_unfitted_joint_scores_raises_not_fitted(test_data):
    """joint_scores before fit raises NotFittedError."""
    with pytest.raises(NotFittedError, match="fit"):
        GMMDetector().joint_scores(test_data)


@pytest.mark.parametrize("n_joints", [2, 6])
@pytest.mark.parametrize("name", NAMES)
def test_any_number_of_joints(name, n_joints):
    """A frame with only qd{i}, r{i} columns for 2 or 6 joints fits and scores; joints_ lists them."""
    det = REGISTRY[name]().fit(synthetic(n_joints, seed=1))
    assert det.joints_ == list(range(1, n_joints + 1))
    scores = det.score_samples(synthetic(n_joints, n=300, seed=2))
    assert scores.shape == (300,) and np.isfinite(scores).all()


@pytest.mark.parametrize("name", NAMES)
def test_joints_need_not_start_at_one(name):
    """A frame with joints 2 and 4 only fits on [2, 4]; online update picks those joints of the info arrays."""
    det = REGISTRY[name]().fit(synthetic(joints=[2, 4], seed=1))
    assert det.joints_ == [2, 4]
    test = synthetic(joints=[2, 4], n=50, seed=2)
    offline = det.score_samples(test)
    det.reset()
    online = []
    for _, row in test.iterrows():
        info = {"t": row["t"], "qd": np.array([9.0, row["qd2"], 9.0, row["qd4"]]),
                "residual": np.array([9.0, row["r2"], 9.0, row["r4"]])}
        online.append(det.update(np.zeros(1), info))
    np.testing.assert_allclose(online, offline, rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", MEMORYLESS)
def test_scores_independent_of_t(name):
    """Memoryless detectors: the same data with t at 100 Hz, at 1 kHz, or without t gives identical
    thresholds and scores."""
    train, test = synthetic(seed=3), synthetic(n=500, seed=4)
    results = []
    for rate in (100.0, 1000.0, None):
        tr, te = with_t(train, rate), with_t(test, rate)
        det = REGISTRY[name]().fit(tr)
        results.append((det.threshold_, det.score_samples(te)))
    for threshold, scores in results[1:]:
        assert threshold == results[0][0]
        np.testing.assert_array_equal(scores, results[0][1])


@pytest.mark.parametrize("name", NAMES)
def test_incomplete_joint_is_ignored(name):
    """A frame with qd1, r1, qd2 but no r2 uses joint 1 only (same scores as on qd1, r1 alone)."""
    full = synthetic(seed=5)
    partial = full[["t", "qd1", "r1", "qd2"]]
    det = REGISTRY[name]().fit(partial)
    assert det.joints_ == [1]
    alone = REGISTRY[name]().fit(full[["t", "qd1", "r1"]])
    np.testing.assert_array_equal(det.score_samples(partial), alone.score_samples(full[["t", "qd1", "r1"]]))
