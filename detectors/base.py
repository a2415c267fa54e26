"""The detector protocol: fitted on collision-free data, scoring samples offline and online.

A detector follows scikit-learn's conventions: the constructor only stores parameters,
``fit(data)`` returns the detector, fitted attributes end in ``_``, ``get_params`` /
``set_params`` come from ``sklearn.base.BaseEstimator``. Data is a DataFrame in the layout of
``gmmcd_env.collect`` (columns ``qd1, r1, qd2, r2, ...`` and optionally ``q{i}``, ``tau_cmd{i}``,
``t``, ``episode``): any number of joints, any sample rate. ``score_samples`` gives one number per row,
larger meaning more likely a collision; online, ``reset()`` then ``update(obs, info)`` gives the
same numbers step by step inside the control loop. ``joint_scores`` gives one number per row and
joint, whose largest is ``score_samples``: which joint raised an alarm. It is optional for plug-in
detectors. ``score_samples_with_joints`` gives both, scoring the frame once where the row score is the largest joint
score by construction: what the leaderboard reads of a test run.

``score(data, y=None)`` is one number per data set, as scikit-learn's model selection expects of an
estimator (``GridSearchCV`` maximises it): the ROC AUC of ``score_samples`` against the collision labels
(``y``, or ``data["in_collision"]``), each row weighted by the duration it stands for (Eq. 14), the
leaderboard's ``auc``. Until 0.1 ``score`` returned the per-row scores; a plug-in detector that still
does (without ``score_samples``) is scored through it, with a ``DeprecationWarning``.

``fit`` on data with rows labelled ``in_collision`` warns (``CollisionInFitDataWarning``) and fits on
every row all the same: which rows are collision-free enough is the caller's choice (typically
``data[~data["in_collision"]]``); detectors of the "supervised" track, which learn from the labels,
do not warn. Scoring data that holds joints besides the fitted ones warns (``UnfittedJointsWarning``,
naming both) and scores the fitted joints only.
"""

from __future__ import annotations

import re
import warnings
from collections.abc import Hashable
from typing import Any, ClassVar

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator
from sklearn.exceptions import NotFittedError
from sklearn.metrics import roc_auc_score

from gmmcd_env.core.durations import sample_durations
from gmmcd_env.core.signals import DETECTOR_SIGNALS


class CollisionInFitDataWarning(UserWarning):
    """``fit`` was given rows labelled ``in_collision``."""


class UnfittedJointsWarning(UserWarning):
    """Data to score holds joints the detector was not fitted on (they are ignored)."""


def check_finite(owner: str, values: np.ndarray, columns: list[str]) -> None:
    """Raise a ValueError naming ``owner``, the number of rows and the columns if ``values`` (rows x
    columns) holds NaN or inf."""
    finite = np.isfinite(values)
    if not finite.all():
        bad = [c for c, ok in zip(columns, finite.all(axis=0)) if not ok]
        raise ValueError(f"{owner}: {int((~finite.all(axis=1)).sum())} row(s) hold NaN or inf in {bad}; "
                         "drop or fill them first")


def sample_scores(detector: Any, data: pd.DataFrame) -> np.ndarray:
    """``detector.score_samples(data)`` as floats; a plug-in detector of the protocol before 0.2 (per-row
    ``score``, no ``score_samples``) is scored through its ``score``, with a ``DeprecationWarning``."""
    if callable(getattr(detector, "score_samples", None)):
        return np.asarray(detector.score_samples(data), dtype=float)
    warnings.warn(f"{type(detector).__name__}: per-row scores are score_samples(df) now (score is one number per "
                  "data set, as in scikit-learn); scoring through its score(df)", DeprecationWarning, stacklevel=2)
    return np.asarray(detector.score(data), dtype=float)


def sample_steps(data: pd.DataFrame, owner: str, why: str) -> np.ndarray:
    """Each row's duration since the previous row of its episode (s; the ``episode`` column, else one episode),
    0 at each episode's first row; a clear error naming ``owner`` and ``why`` it needs ``t`` if ``t`` is missing,
    not finite or not increasing within an episode."""
    if "t" not in data.columns:
        raise ValueError(f"{owner}: data lacks the column 't' ({why})")
    t = data["t"].to_numpy(dtype=float)
    episode = data["episode"].to_numpy() if "episode" in data.columns else np.zeros(len(data))
    start = np.r_[True, episode[1:] != episode[:-1]]
    step = np.diff(t, prepend=t[:1])
    if not np.all(np.isfinite(t)) or np.any(step[~start] <= 0):
        raise ValueError(f"{owner}: the column 't' must be finite and increase within each episode")
    step[start] = 0.0
    return step


def collision_labels(owner: str, data: pd.DataFrame, y: Any, why: str) -> np.ndarray:
    """Each row's collision label, as booleans: ``y``, or else ``data``'s column ``in_collision``; a ValueError naming
    ``owner`` where there is not one per row or they hold a single class (``why`` says what needs both)."""
    truth = np.asarray(data["in_collision"] if y is None and "in_collision" in data.columns else y)
    if truth.ndim != 1 or len(truth) != len(data):
        raise ValueError(f"{owner}: needs one collision label per row (y, or the column in_collision); {why}")
    truth = truth.astype(bool)
    if truth.all() or not truth.any():
        raise ValueError(f"{owner}: the labels hold a single class ({int(truth.sum())} of {len(truth)} rows in "
                         f"collision); {why}")
    return truth


def shared_fits_key(detector: Any) -> Hashable | None:
    """``detector.shared_fits()`` if it has one and the key can be hashed, else None (shares nothing): a plug-in
    detector need not implement it, and a key it gets wrong only costs it the sharing."""
    shared_fits = getattr(detector, "shared_fits", None)
    key = shared_fits() if callable(shared_fits) else None
    try:
        hash(key)
    except TypeError:
        return None
    return key


def joint_indices(data: pd.DataFrame, prefixes: tuple[str, ...]) -> list[int]:
    """The joints i (1-based) for which every column ``{prefix}{i}`` is present, in order."""
    found = None
    for prefix in prefixes:
        pattern = re.compile(rf"^{re.escape(prefix)}(\d+)$")
        joints = {int(m.group(1)) for c in data.columns if (m := pattern.match(str(c)))}
        found = joints if found is None else found & joints
    return sorted(found or ())


def largest_joint_score(method):
    """Mark a ``score_samples`` that is ``self.joint_scores(data).max(axis=1)`` by construction (the protocol's rule),
    so that ``Detector.score_samples_with_joints`` scores a frame once rather than twice. A subclass that overrides
    the marked method scores rows its own way, and gets both scores from their own methods again."""
    method.largest_joint_score = True
    return method


class Detector(BaseEstimator):
    """Base class. Subclasses set ``signals`` (the per-joint column prefixes they read) and
    implement ``_fit(x)`` and either ``_joint_scores(x)`` (n x joints; ``_score`` is then its max
    over joints) or ``_score(x)`` alone (no ``joint_scores`` then), on
    ``x = {prefix: (n, joints) array}``; detectors with memory override ``update`` and ``reset`` and
    keep ``score_samples`` sequential per episode."""

    track: ClassVar[str] = "unsupervised"
    signals: ClassVar[tuple[str, ...]] = ("qd", "r")

    def __init__(self, threshold: float | None = None, fit_quantile: float = 0.99):
        self.threshold = threshold
        self.fit_quantile = fit_quantile

    # --- offline -----------------------------------------------------------------------------
    def fit(self, data: pd.DataFrame, y: Any = None) -> Detector:
        """Learn from collision-free ``data``; set ``threshold_`` to ``threshold`` or else to the
        ``fit_quantile`` of the detector's own scores on that data."""
        if not 0.0 < self.fit_quantile < 1.0:
            raise ValueError(f"fit_quantile: expected a fraction in (0, 1), got {self.fit_quantile!r}")
        self._check_frame(data)
        self._warn_collisions(data)
        joints = joint_indices(data, self.signals)
        if not joints:
            raise ValueError(f"{type(self).__name__}.fit: data has no joint with all of the columns "
                             + ", ".join(f"{p}<i>" for p in self.signals))
        self.joints_ = joints
        self._joint_index = np.asarray(joints) - 1  # positions in the env's per-joint info arrays
        x = self._arrays(data)
        self._fit(x)
        self.threshold_ = (float(self.threshold) if self.threshold is not None
                           else float(np.quantile(self._score(x), self.fit_quantile)))
        self.reset()
        return self

    def score_samples(self, data: pd.DataFrame) -> np.ndarray:
        """Collision score of every row (larger = more likely a collision)."""
        self._check_fitted()
        return self._score(self._arrays(data))

    def score(self, data: pd.DataFrame, y: Any = None) -> float:
        """The duration-weighted ROC AUC of ``score_samples(data)`` against ``y`` (default: the column
        ``in_collision``): one number for the data set, larger = better, for scikit-learn's model selection."""
        truth = collision_labels(f"{type(self).__name__}.score", data, y,
                                 "an AUC needs both (per-row scores are score_samples)")
        weight = (sample_durations(data["t"].to_numpy(), data["episode"].to_numpy() if "episode" in data.columns
                                   else None) if "t" in data.columns else None)
        return float(roc_auc_score(truth, self.score_samples(data), sample_weight=weight))

    def joint_scores(self, data: pd.DataFrame) -> np.ndarray:
        """Each joint's score of every row (n x joints, columns in ``joints_`` order); ``score`` is
        the largest of a row. Raises NotImplementedError for a detector that scores only whole rows."""
        self._check_fitted()
        return self._joint_scores(self._arrays(data))

    def score_samples_with_joints(self, data: pd.DataFrame) -> tuple[np.ndarray, np.ndarray | None]:
        """``score_samples(data)`` and ``joint_scores(data)`` (None for a detector that scores whole rows only): what
        the leaderboard reads of a test run. One pass where the row score is the largest joint score by construction,
        two otherwise; the same numbers either way."""
        if self._row_score_is_largest_joint():
            joints = self.joint_scores(data)
            return joints.max(axis=1), joints
        scores = self.score_samples(data)
        try:
            return scores, self.joint_scores(data)
        except NotImplementedError:
            return scores, None

    def _row_score_is_largest_joint(self) -> bool:
        cls = type(self)
        if cls.score_samples is Detector.score_samples:  # _score over _joint_scores, unless a subclass changed either
            return cls._score is Detector._score and cls.joint_scores is Detector.joint_scores
        return getattr(cls.score_samples, "largest_joint_score", False)

    def predict(self, data: pd.DataFrame) -> np.ndarray:
        """The alarm of every row: score above ``threshold_``."""
        return self.score_samples(data) > self.threshold_

    def shared_fits(self) -> Hashable | None:
        """What this detector fits that others may fit too (``detectors.mixture_cache`` serves the repeats within
        a process), or None if nothing: the leaderboard evaluates an arm's detectors with equal keys in one
        process. A key only places work; any two detectors give the same results wherever they run."""
        return None

    # --- online ------------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget the past (start of an episode). Memoryless detectors have nothing to forget."""

    def update(self, obs: np.ndarray, info: dict[str, Any]) -> float:
        """Score of the sample the env just returned (reads ``info``; ``obs`` for policies)."""
        self._check_fitted()
        x = {p: np.asarray(info[DETECTOR_SIGNALS[p]], dtype=float)[self._joint_index][None, :] for p in self.signals}
        return float(self._score(x)[0])

    def _sample_step(self, info: dict[str, Any]) -> float:
        """Online ``sample_steps`` for detectors with memory: seconds since this episode's previous sample
        (``info["t"]``), 0 at its first (their ``reset`` sets ``_t`` to None)."""
        t = float(info["t"])
        step = 0.0 if self._t is None else t - self._t
        self._t = t
        return step

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> int:
        """The alarm as an action of the env's ``monitor`` task."""
        return int(self.update(obs, info) > self.threshold_)

    # --- for subclasses ----------------------------------------------------------------------
    def _fit(self, x: dict[str, np.ndarray]) -> None:
        raise NotImplementedError

    def _joint_scores(self, x: dict[str, np.ndarray]) -> np.ndarray:
        raise NotImplementedError(f"{type(self).__name__} gives no per-joint scores: it does not implement "
                                  "_joint_scores, which joint_scores needs (and score too, unless _score is overridden)")

    def _score(self, x: dict[str, np.ndarray]) -> np.ndarray:
        return self._joint_scores(x).max(axis=1)

    def _check_fitted(self) -> None:
        if not hasattr(self, "threshold_"):
            raise NotFittedError(f"{type(self).__name__} is not fitted yet: call fit(collision_free_data) first")

    def _warn_collisions(self, data: pd.DataFrame) -> None:
        """Warn if fitting ``data`` holds rows labelled ``in_collision`` (not for supervised detectors)."""
        if self.track != "supervised" and "in_collision" in data.columns:
            n = int(data["in_collision"].astype(bool).sum())
            if n:
                warnings.warn(f"{type(self).__name__}.fit: {n} of {len(data)} row(s) are labelled in_collision, and a "
                              "detector learns collision-free behaviour; fit on data[~data['in_collision']]",
                              CollisionInFitDataWarning, stacklevel=3)

    def _warn_unfitted_joints(self, data: pd.DataFrame) -> None:
        """Warn if ``data`` holds joints besides the fitted ones."""
        extra = sorted(set(joint_indices(data, self.signals)) - set(self.joints_))
        if extra:
            warnings.warn(f"{type(self).__name__}: data holds joint(s) {extra} besides the fitted {self.joints_}; "
                          f"only joints {self.joints_} are scored", UnfittedJointsWarning, stacklevel=4)

    def _check_frame(self, data: pd.DataFrame) -> None:
        if not isinstance(data, pd.DataFrame):
            raise ValueError(f"{type(self).__name__}: expected a pandas DataFrame, got {type(data).__name__}")

    def _arrays(self, data: pd.DataFrame) -> dict[str, np.ndarray]:
        """The per-joint signal arrays of ``data`` (n x joints) for the fitted joints, after checking them."""
        self._check_frame(data)
        joints = self.joints_
        columns = [f"{p}{i}" for p in self.signals for i in joints]
        missing = [c for c in columns if c not in data.columns]
        if missing:
            raise ValueError(f"{type(self).__name__}: data lacks column(s) {missing} (fitted on joints {joints})")
        if len(data) == 0:
            raise ValueError(f"{type(self).__name__}: data has no rows")
        self._warn_unfitted_joints(data)
        values = data[columns].to_numpy(dtype=float)
        check_finite(type(self).__name__, values, columns)
        n = len(joints)
        return {p: values[:, k * n : (k + 1) * n] for k, p in enumerate(self.signals)}
