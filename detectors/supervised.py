"""A supervised reference: a classifier of contact against free motion, learnt from labelled pushed runs.

Every other row learns the arm's collision-free behaviour only. How much does that leave? ``BoostedClassifier``
learns from labels: scikit-learn's ``HistGradientBoostingClassifier``, joint by joint as every registered row (the
score is the largest joint's), on the joint's residual r_i, r_i low-passed at 10 and 50 ms (about the time scales
of GMM-lp-release's and GMM-lp's filters) and the difference of each from the next slower (r_i - lp10, lp10 - lp50:
whether the residual still rises or decays, which trees split on poorly from the levels alone), each in units of
the joint's free spread and turned to the sign of its 50 ms level, and the joint's number. One classifier serves
every joint, learnt from all joints' samples: a joint is in contact where the row is labelled a collision and the
joint's true external torque exceeds its free spread (the benchmark's rule of observable collision time, per joint).
Pooled so, a push on one joint teaches every joint, and the joint's number lets the trees keep what differs
between joints. It is trained on labelled pushed runs of the arm whose seeds no test run uses and, as free motion, on
the arm's collision-free fitting runs, which every row is fitted on (``eval.scoring.evaluation.supervised_training``:
on tuning arms 900-915, 0.53 % FP at 90 % TP against 0.68 % from the labelled runs alone, whose free time missed
free motion the test runs held); its score is the log-odds of a contact. The design was chosen learning from the
labelled runs alone, on tuning arms 900 and 901 (``benchmarks/supervised_features.py``, FP at 90 % TP from one
labelled minute and from three; GMM-lp 0.93 and 0.78 %, GMM-lp-decay 0.41 and 0.23 %): one classifier on every
joint's signals at once 2.22 and 15.9 %, 1.06 and 1.25 % with the joint velocities (the trees learnt where in the
motion the labelled pushes came), 2.05 and 15.2 %, 1.01 and 1.45 % without; pooled over joints without the joint's
number 15.5 and 13.7 %, 19.6 and 15.6 % (the wrist joints' free tails then score above the others'); with it 0.77
and 0.98 %, 0.23 and 0.26 %; with the joint's velocity too 0.95 and 0.91 %, 0.29 and 0.32 %. It is the
``supervised`` track's row, ``GB-sup``: no real arm comes with such labels, so it says what labels would buy, not
what a detector can do on an unlabelled arm.

Online, the filters and the trees run in a compiled kernel (``detectors.kernels.supervised_sample_score``) on the
fitted classifier's tree arrays: scikit-learn's ``decision_function`` on one row costs milliseconds, more than the
500 Hz loop's 2 ms, and scikit-learn exposes its trees only through the private ``_predictors`` (a test
checks the kernel against ``decision_function``, so a change there fails loudly).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd
from sklearn.ensemble import HistGradientBoostingClassifier
from threadpoolctl import threadpool_limits

from detectors.base import (
    Detector,
    check_finite,
    collision_labels,
    joint_indices,
    largest_joint_score,
    sample_steps,
)
from detectors.smoothed import low_pass
from gmmcd_env.core.durations import sample_durations

TIME_CONSTANTS = (0.01, 0.05)  # s: the residual's low-passes among the features


class BoostedClassifier(Detector):
    """Gradient-boosted trees, one classifier for every joint, on the joint's (r_i, r_i low-passed at each of
    ``time_constants``, each minus the next slower), in units of its free spread and to the sign of its slowest
    level; learnt from the rows labelled ``in_collision`` and the true ``tau_ext{i}`` of the fitting data. A joint's
    score is the log-odds of its contact, the row's the largest."""

    track = "supervised"
    signals = ("r",)

    def __init__(self, time_constants: tuple[float, ...] = TIME_CONSTANTS, max_iter: int = 100,
                 learning_rate: float = 0.1, max_leaf_nodes: int = 31, random_state: int = 0,
                 threshold: float | None = None, fit_quantile: float = 0.99):
        super().__init__(threshold, fit_quantile)
        self.time_constants = time_constants
        self.max_iter = max_iter
        self.learning_rate = learning_rate
        self.max_leaf_nodes = max_leaf_nodes
        self.random_state = random_state

    def fit(self, data: pd.DataFrame, y: Any = None, sample_weight: Any = None) -> BoostedClassifier:
        """Learn contact against free motion from ``data``: its rows labelled a collision (``y``, or the column
        ``in_collision``) and free, its columns ``t``, ``r{i}`` and the true ``tau_ext{i}`` (which joints felt the
        contact), each row weighted by its duration times ``sample_weight`` (0 leaves a row out of both classes
        but in the filters); ``threshold_`` is ``threshold`` or the ``fit_quantile`` of the free rows' scores."""
        if not 0.0 < self.fit_quantile < 1.0:
            raise ValueError(f"fit_quantile: expected a fraction in (0, 1), got {self.fit_quantile!r}")
        if not self.time_constants or any(not tau > 0 for tau in self.time_constants):
            raise ValueError(f"time_constants: expected one or more durations > 0 s, got {self.time_constants!r}")
        self._check_frame(data)
        truth = self._labels(data, y)
        self.joints_ = joint_indices(data, self.signals)
        if not self.joints_:
            raise ValueError(f"{type(self).__name__}.fit: data has no joint with a column r<i>")
        missing = [f"tau_ext{j}" for j in self.joints_ if f"tau_ext{j}" not in data.columns]
        if missing:
            raise ValueError(f"{type(self).__name__}.fit: data lacks {missing}, the true external torques that say "
                             "which joints felt each contact")
        self._joint_index = np.asarray(self.joints_) - 1
        self._joint_numbers = np.asarray(self.joints_, dtype=float)
        self._time_constants = np.asarray(self.time_constants, dtype=float)
        step = sample_steps(data, type(self).__name__, "its low-passes need the sample times")
        weight = self._weights(data, sample_weight)
        free = ~truth & (weight > 0)
        if not truth[weight > 0].any() or not free.any():
            raise ValueError(f"{type(self).__name__}.fit: the rows of nonzero weight hold a single class")
        r = self._arrays(data)["r"]
        self.spread_ = r[free].std(axis=0)
        if not (self.spread_ > 0).all():
            raise ValueError(f"{type(self).__name__}.fit: a joint's residual does not vary over the free rows")
        torque = np.abs(data[[f"tau_ext{j}" for j in self.joints_]].to_numpy(dtype=float))
        contact = truth[:, None] & (torque > self.spread_)  # per joint, as eval.scoring.attribution.observable
        joint_weight = weight[:, None] * (contact | ~truth[:, None])  # a collision the joint does not feel: neither
        x = self._features(r, step)
        counted = joint_weight.T.ravel() > 0
        if not contact.T.ravel()[counted].any():
            raise ValueError(f"{type(self).__name__}.fit: no joint's external torque exceeds its free spread in the "
                             "rows labelled a collision")
        classifier = HistGradientBoostingClassifier(max_iter=self.max_iter, learning_rate=self.learning_rate,
                                                    max_leaf_nodes=self.max_leaf_nodes, random_state=self.random_state)
        with _one_thread():
            self.classifier_ = classifier.fit(x[counted], contact.T.ravel()[counted],
                                              sample_weight=joint_weight.T.ravel()[counted])
        self._trees = _tree_arrays(self.classifier_)
        self.threshold_ = (float(self.threshold) if self.threshold is not None
                           else float(np.quantile(self._joint_log_odds(x).max(axis=1)[free], self.fit_quantile)))
        self.reset()
        return self

    @largest_joint_score
    def score_samples(self, data: pd.DataFrame) -> np.ndarray:
        """The log-odds of a contact of the likeliest joint, at every row."""
        return self.joint_scores(data).max(axis=1)

    def joint_scores(self, data: pd.DataFrame) -> np.ndarray:
        """Each joint's log-odds of a contact (n x joints, columns in ``joints_`` order)."""
        self._check_fitted()
        self._check_frame(data)
        self._warn_unfitted_joints(data)
        step = sample_steps(data, type(self).__name__, "its low-passes need the sample times")
        return self._joint_log_odds(self._features(self._arrays(data)["r"], step))

    def reset(self) -> None:
        self._filtered: np.ndarray | None = None  # (time constants, joints)
        self._t: float | None = None

    def update(self, obs: np.ndarray, info: dict[str, Any]) -> float:
        from detectors.kernels import supervised_sample_score

        self._check_fitted()
        step = self._sample_step(info)
        r = np.asarray(info["residual"], dtype=float)[self._joint_index]
        first = self._filtered is None
        if first:
            self._filtered = np.empty((len(self.time_constants), len(r)))
        return supervised_sample_score(r, self._filtered, np.exp(-step / self._time_constants), first, self.spread_,
                                       self._joint_numbers, *self._trees)

    def _joint_log_odds(self, x: np.ndarray) -> np.ndarray:
        """Each joint's log-odds (rows x joints) from the joints' stacked features ``x`` (``_features``)."""
        with _one_thread():
            return self.classifier_.decision_function(x).reshape(len(self.joints_), -1).T

    def _labels(self, data: pd.DataFrame, y: Any) -> np.ndarray:
        if y is None and "in_collision" not in data.columns:
            raise ValueError(f"{type(self).__name__}.fit: it learns from labels: give y or a column in_collision")
        return collision_labels(f"{type(self).__name__}.fit", data, y, "it needs labelled collision and free rows")

    def _weights(self, data: pd.DataFrame, sample_weight: Any) -> np.ndarray:
        """Each row's duration (``t``, checked by the caller; uneven sampling counts as it should) times its
        ``sample_weight``."""
        weight = sample_durations(data["t"].to_numpy(), data["episode"].to_numpy() if "episode" in data else None)
        if sample_weight is None:
            return weight
        factor = np.asarray(sample_weight, dtype=float)
        if factor.shape != weight.shape or not np.isfinite(factor).all() or (factor < 0).any():
            raise ValueError(f"{type(self).__name__}.fit: sample_weight must hold one finite weight >= 0 per row")
        return weight * factor

    def _features(self, r: np.ndarray, step: np.ndarray) -> np.ndarray:
        """Every joint's features, joint after joint (joints x rows samples), from the residuals ``r`` (rows x joints)
        and the rows' ``sample_steps``: the residual's levels (itself and each low-pass) in units of the joint's free
        spread, to the sign of the slowest, each minus the next slower, and the joint's number."""
        levels = np.stack([r, *(low_pass(r, step, tau) for tau in self.time_constants)])  # (levels, rows, joints)
        levels *= _sign(levels[-1]) / self.spread_
        joint = np.broadcast_to(self._joint_numbers, levels.shape[1:])[None]
        features = np.concatenate([levels, levels[:-1] - levels[1:], joint])  # (features, rows, joints)
        return features.transpose(2, 1, 0).reshape(-1, features.shape[0])


def _sign(x: np.ndarray) -> np.ndarray:
    """+1 or -1 by the sign of ``x`` (+1 at 0), so that a push of either sign gives the same features."""
    return np.where(x < 0, -1.0, 1.0)


def _one_thread() -> threadpool_limits:
    """The trees' OpenMP on one thread: the leaderboard's workers already fill the cores, and OpenMP threads that
    wait for a busy core spin (a fit took ten times as long beside another process on 2 cores)."""
    return threadpool_limits(1, user_api="openmp")


def _tree_arrays(classifier: HistGradientBoostingClassifier) -> tuple[np.ndarray, ...]:
    """The fitted trees as flat arrays for ``tree_ensemble_sum``: each node's feature, threshold, children (global
    indices), whether it is a leaf and its value; each tree's root; the baseline log-odds."""
    nodes = [predictor.nodes for (predictor,) in classifier._predictors]  # one tree per iteration (binary)
    offsets = np.cumsum([0, *(len(n) for n in nodes[:-1])])
    every = np.concatenate(nodes)
    shift = np.repeat(offsets, [len(n) for n in nodes])
    left, right = every["left"].astype(np.int64) + shift, every["right"].astype(np.int64) + shift
    if every["is_categorical"].any():
        raise ValueError("BoostedClassifier: categorical splits are not supported online")
    check_finite("BoostedClassifier's trees", every["value"][:, None], ["value"])
    return (every["feature_idx"].astype(np.int64), every["num_threshold"].astype(float), left, right,
            every["is_leaf"].astype(np.bool_), every["value"].astype(float), offsets.astype(np.int64),
            float(classifier._baseline_prediction.ravel()[0]))
