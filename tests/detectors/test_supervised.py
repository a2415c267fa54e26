"""The supervised track's row: a classifier that learns collision against free time from labels."""

import numpy as np
import pandas as pd
import pytest

from detectors import SUPERVISED_REGISTRY, BoostedClassifier, load_detector
from tests.detectors.support import DT, synthetic


def labelled(n=6000, seed=0, step=1.5):
    """Two joints of free motion with held contacts: joint 1's residual steps by ``step`` Nm (ten times its noise
    is 0.5) over each contact, labelled ``in_collision``, with the observer's 20 ms rise."""
    frame = synthetic(n=n, seed=seed)
    contact = (np.arange(n) // 250) % 4 == 1  # 0.5 s contacts every 2 s
    rise = np.zeros(n)
    for k in range(1, n):
        rise[k] = rise[k - 1] + (DT / 0.02) * (step * contact[k] - rise[k - 1])
    return frame.assign(r1=frame["r1"] + rise, in_collision=contact, tau_ext1=step * contact, tau_ext2=0.0)


def test_it_is_the_supervised_tracks_row():
    assert SUPERVISED_REGISTRY == {"GB-sup": BoostedClassifier}
    name, detector = load_detector("GB-sup")
    assert name == "GB-sup" and detector.track == "supervised"


def test_it_learns_a_contact_the_labels_show():
    """Held contacts of ten noise levels: scored on new data, the alarm covers the contacts and little else."""
    detector = BoostedClassifier().fit(labelled())
    test = labelled(seed=1)
    assert detector.joints_ == [1, 2]
    alarm = detector.predict(test)
    truth = test["in_collision"].to_numpy()
    settled = truth & np.r_[np.zeros(25, bool), truth[:-25]]  # 50 ms into a contact: the residual has risen
    assert alarm[settled].mean() > 0.98
    assert alarm[~truth].mean() < 0.03
    assert detector.score(test) > 0.97


def test_a_push_on_one_joint_teaches_every_joint():
    """One classifier for all joints, in units of each one's spread and either sign: learnt from contacts on joint 1
    alone, it finds a contact of the opposite sign on joint 2, whose noise is twice joint 1's."""
    detector = BoostedClassifier().fit(labelled())
    test = labelled(seed=4, step=0.0)
    contact = (np.arange(len(test)) // 250) % 4 == 1
    test = test.assign(r2=test["r2"] - 3.0 * contact, in_collision=contact)
    settled = contact & np.r_[np.zeros(25, bool), contact[:-25]]
    scores = detector.joint_scores(test)
    assert (scores[settled, 1] > detector.threshold_).mean() > 0.95
    assert (scores[~contact, 1] > detector.threshold_).mean() < 0.03


def test_the_online_update_matches_the_offline_scores():
    """The compiled trees and the filters online give decision_function's log-odds, sample by sample."""
    detector = BoostedClassifier().fit(labelled())
    test = labelled(n=600, seed=2)
    offline = detector.score_samples(test)
    detector.reset()
    online = [detector.update(None, {"t": row.t, "residual": np.array([row.r1, row.r2])}) for row in test.itertuples()]
    np.testing.assert_allclose(online, offline, rtol=0, atol=1e-9)
    assert np.ptp(offline) > 1.0  # the scores move: the comparison is not of constants


def test_rows_of_zero_weight_are_in_neither_class():
    """Flipping the labels of rows weighted 0 changes nothing; flipping them at weight 1 does."""
    data = labelled()
    weight = np.ones(len(data))
    weight[1000:1400] = 0.0
    flipped = data.assign(in_collision=np.where(weight == 0, ~data["in_collision"], data["in_collision"]))
    test = labelled(n=1000, seed=3)
    a = BoostedClassifier().fit(data, sample_weight=weight).score_samples(test)
    b = BoostedClassifier().fit(flipped, sample_weight=weight).score_samples(test)
    c = BoostedClassifier().fit(flipped).score_samples(test)
    np.testing.assert_array_equal(a, b)
    assert np.abs(a - c).max() > 1e-3


@pytest.mark.parametrize("change, message", [
    (lambda d: d.drop(columns="in_collision"), "learns from labels"),
    (lambda d: d.assign(in_collision=False), "single class"),
    (lambda d: d.drop(columns="t"), "sample times"),
    (lambda d: d.drop(columns=["r1", "r2"]), "no joint"),
    (lambda d: d.drop(columns="tau_ext2"), "tau_ext2"),
    (lambda d: d.assign(tau_ext1=0.0), "no joint's external torque"),
])
def test_bad_training_data_is_refused_clearly(change, message):
    with pytest.raises(ValueError, match=message):
        BoostedClassifier().fit(change(labelled(n=1000)))


@pytest.mark.parametrize("weight, message", [(np.full(1000, -1.0), "sample_weight"), (np.ones(3), "sample_weight"),
                                             (np.zeros(1000), "single class")])
def test_bad_weights_are_refused_clearly(weight, message):
    with pytest.raises(ValueError, match=message):
        BoostedClassifier().fit(labelled(n=1000), sample_weight=weight)


def test_bad_time_constants_are_refused():
    with pytest.raises(ValueError, match="time_constants"):
        BoostedClassifier(time_constants=(0.01, 0.0)).fit(labelled(n=1000))


def test_it_is_a_scikit_learn_estimator():
    from sklearn.base import clone

    detector = BoostedClassifier(max_iter=20)
    assert clone(detector).get_params() == detector.get_params()
    with pytest.raises(Exception, match="not fitted"):
        detector.score_samples(pd.DataFrame({"t": [0.0], "qd1": [0.0], "r1": [0.0]}))
