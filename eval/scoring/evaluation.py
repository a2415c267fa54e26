"""One detector on one arm: fit it on collision-free data, score it on pushed runs, and sum up.

The headline is the FP rate at 90 % TP of the duration-weighted ROC (Eq. 14), with the threshold
chosen on this test set. Event figures use the same threshold, and again (``events_fp5``) the threshold
that keeps the FP rate at 5 %, where alarms are rare enough for delays to mean something.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
from sklearn.base import clone

from detectors.base import sample_scores
from eval.scoring.attribution import false_alarm_joints, observability_scores, observable
from eval.scoring.events import alarm_summary, breakdown, events_of
from eval.scoring.metrics import TARGET_TP, Roc, roc
from gmmcd_env.core.durations import sample_durations

LOW_FP = 0.05  # the secondary operating point: TP rate at 5 % FP
REQUIRED = ("t", "in_collision")
# The headline's positive class: every collision sample (the paper's), or only those a proprioceptive detector
# could see (eval.scoring.attribution.observable), unobservable collision time then in neither class.
HEADLINES = ("all", "observable")


@dataclass
class Evaluation:
    """One detector on one test set: its ROC (collinear points dropped), headline figures and the fitted model."""

    detector: str
    track: str
    roc: Roc
    threshold: float
    summary: dict[str, float]
    events: pd.DataFrame
    by_kind: pd.DataFrame
    by_target: pd.DataFrame
    events_fp5: pd.DataFrame  # the same pushes at the 5 % FP threshold
    model: Any = None  # the fitted detector
    false_alarm_joints: dict[str, float] = field(default_factory=dict)

    def row(self) -> dict[str, float | str]:
        return {"detector": self.detector, "track": self.track, **self.summary}


# The test columns that the headline's figures (ROC, events, breakdowns, alarm summary) read.
SCORED_COLUMNS = ("t", "episode", "in_collision", "push_id", "push_kind", "push_target")


def check_test_data(data: pd.DataFrame) -> None:
    """Clear errors for test data a ROC cannot be computed from."""
    missing = [c for c in REQUIRED if c not in data.columns]
    if missing:
        raise ValueError(f"test data lacks column(s) {missing}")
    checked = [c for c in (*REQUIRED, "episode") if c in data.columns]
    bad = data[checked].isna().any(axis=1)
    if bad.any():
        raise ValueError(f"test data has {int(bad.sum())} row(s) with NaN in {checked}")
    truth = data["in_collision"].astype(bool)
    if truth.all() or not truth.any():
        raise ValueError("test data has a single class of labels (in_collision is all "
                         f"{bool(truth.iloc[0])}): need both collision and collision-free time")


def thin(curve: Roc) -> Roc:
    """The same piecewise-linear ROC without its collinear interior points (as scikit-learn's
    ``drop_intermediate``), so that it travels cheaply between processes."""
    keep = np.r_[True, np.logical_or(np.diff(curve.fpr, 2), np.diff(curve.tpr, 2)), True]
    return Roc(curve.fpr[keep], curve.tpr[keep], curve.thresholds[keep])


def evaluate(name: str, detector, fit: pd.DataFrame, test: pd.DataFrame, headline: str = "all",
             labelled: pd.DataFrame | None = None) -> Evaluation:
    """Fit a fresh copy of ``detector`` on ``fit`` (collision-free) and score it on ``test``; the headline's
    positive class is every collision sample (``headline="all"``, the paper's) or only the observable ones
    (``"observable"``, see ``eval.scoring.attribution.observable``). A detector of the "supervised" track learns
    from ``labelled`` pushed runs instead (``supervised_training``), which must not be ``test``'s."""
    if headline not in HEADLINES:
        raise ValueError(f"headline: expected one of {HEADLINES}, got {headline!r}")
    check_test_data(test)
    if "in_collision" in fit.columns and fit["in_collision"].astype(bool).any():
        raise ValueError(f"fitting data holds {int(fit['in_collision'].astype(bool).sum())} collision sample(s); "
                         "detectors are fitted on collision-free data only")
    try:
        model = clone(detector)
    except TypeError:  # not a scikit-learn estimator: a deep copy is the next best fresh start
        model = copy.deepcopy(detector)
    if is_supervised(model):
        if labelled is None:
            raise ValueError(f"{name} is a supervised detector: it learns from labelled pushed runs, and none were "
                             "given (a benchmark gives them with labelled_episodes > 0)")
        model.fit(*supervised_training(labelled, fit, headline))
    else:
        model.fit(fit)
    score, per_joint = _test_scores(model, test)
    if score.shape != (len(test),):
        raise ValueError(f"{name}.score_samples returned shape {score.shape}, expected ({len(test)},)")
    weight = sample_durations(test["t"].to_numpy(), test["episode"].to_numpy() if "episode" in test else None)
    counted, extra = _headline_rows(test, fit, headline, score, weight)
    if counted is not None:  # the headline, its threshold and its events on observable collision time only
        rows = counted.rows
        # Only the columns the figures below read: filtering bench-v2's whole test frame costs 10x more.
        scored = test[[column for column in test.columns if column in SCORED_COLUMNS]]
        test, score, weight = scored.assign(in_collision=counted.positive)[rows], score[rows], weight[rows]
        per_joint = per_joint[rows] if per_joint is not None else None
    truth = test["in_collision"].to_numpy(bool)
    curve = roc(score, truth, weight)
    threshold = curve.threshold_at_tp(TARGET_TP)
    alarm = score >= threshold
    events = events_of(test, alarm)
    quiet = events_of(test, score >= curve.threshold_at_fp(LOW_FP))
    has_kinds = "push_kind" in test and "push_target" in test and len(events)
    summary = {"fp_at_tp90": curve.fp_at_tp(TARGET_TP), "tp_at_fp5": curve.tp_at_fp(LOW_FP), "auc": curve.auc,
               "threshold_tp90": threshold, **alarm_summary(test, alarm, weight, events),
               **(observability_scores(score, test, fit, weight) if counted is None else extra)}
    joints = {} if per_joint is None else false_alarm_joints(per_joint, list(model.joints_), alarm, truth, weight,
                                                              threshold)
    return Evaluation(name, getattr(model, "track", "unsupervised"), thin(curve), threshold, summary, events,
                      breakdown(test, alarm, weight, events, "kind") if has_kinds else pd.DataFrame(),
                      breakdown(test, alarm, weight, events, "target") if has_kinds else pd.DataFrame(), quiet,
                      model, joints)


def is_supervised(detector: object) -> bool:
    """Whether ``detector`` is of the "supervised" track, which learns from labelled runs."""
    return getattr(detector, "track", None) == "supervised"


def supervised_training(labelled: pd.DataFrame, fit: pd.DataFrame, headline: str, with_fitting_runs: bool = True
                        ) -> tuple[pd.DataFrame, np.ndarray, np.ndarray]:
    """(data, labels, sample weights) a supervised detector learns from: the ``labelled`` pushed runs, each row
    labelled with the headline's positive class, so that it learns what it is scored on; with the observable headline
    (judged against the ``fit`` runs' residual spread), unobservable collision rows are in neither class (weight 0)
    but stay in the data, whose filters need every sample. With ``with_fitting_runs`` the collision-free ``fit`` runs
    follow, every row free, as episodes of their own: free motion that the labelled runs' free time may not show
    (where GB-sup's first version, learnt from the labelled runs alone, had most of its false positives)."""
    check_test_data(labelled)
    truth = labelled["in_collision"].to_numpy(bool)
    if headline == "all":
        positive, weight = truth, np.ones(len(labelled))
    else:
        positive = observable(labelled, fit)
        if positive is None or not positive.any():
            raise ValueError("headline 'observable': the labelled runs need tau_ext{i} columns and some observable "
                             "collision time")
        weight = (positive | ~truth).astype(float)
    if not with_fitting_runs:
        return labelled, positive, weight
    episodes = labelled["episode"] if "episode" in labelled.columns else pd.Series(0, index=labelled.index)
    free = fit.assign(episode=(fit["episode"] if "episode" in fit.columns else 0) + int(episodes.max()) + 1,
                      in_collision=False)
    data = pd.concat([labelled.assign(episode=episodes), free], ignore_index=True)
    return data, np.r_[positive, np.zeros(len(free), bool)], np.r_[weight, np.ones(len(free))]


def _test_scores(model, test: pd.DataFrame) -> tuple[np.ndarray, np.ndarray | None]:
    """The fitted model's row scores of ``test`` and its per-joint scores (None for one that scores the arm whole):
    in one call for a ``detectors.base.Detector``, which scores the frame once where it can; a plug-in's through
    ``score_samples`` (or its old per-row ``score``) and ``joint_scores``."""
    if callable(getattr(model, "score_samples_with_joints", None)):
        score, per_joint = model.score_samples_with_joints(test)
        return np.asarray(score, dtype=float), None if per_joint is None else np.asarray(per_joint, dtype=float)
    return sample_scores(model, test), _joint_scores(model, test)


def _joint_scores(model, test: pd.DataFrame) -> np.ndarray | None:
    """The fitted model's per-joint scores of ``test`` (rows x joints), or None for one that scores the arm whole."""
    if not callable(getattr(model, "joint_scores", None)):
        return None
    try:
        return np.asarray(model.joint_scores(test), dtype=float)
    except NotImplementedError:  # a plug-in detector that scores the arm as a whole
        return None


@dataclass(frozen=True)
class _Counted:
    """The test rows an observable headline counts (``rows``) and their positive class (``positive``, all rows)."""

    rows: np.ndarray
    positive: np.ndarray


def _headline_rows(test: pd.DataFrame, fit: pd.DataFrame, headline: str, score: np.ndarray,
                   weight: np.ndarray) -> tuple[_Counted | None, dict[str, float]]:
    """For ``headline="observable"``: the rows it counts (unobservable collision time belongs to neither
    class) and the figures over every collision sample beside it (``fp_at_tp90_all``, ``auc_all``,
    ``observable_share``); for ``"all"``: (None, {})."""
    if headline == "all":
        return None, {}
    truth = test["in_collision"].to_numpy(bool)
    positive = observable(test, fit)
    if positive is None or not positive.any():
        raise ValueError("headline 'observable': the test data needs tau_ext{i} columns, the fitting data r{i} "
                         "columns, and some observable collision time")
    every = roc(score, truth, weight)  # the paper's definition: every collision sample
    return _Counted(positive | ~truth, positive), {
        "fp_at_tp90_all": every.fp_at_tp(TARGET_TP), "auc_all": every.auc,
        "observable_share": float(weight[positive].sum() / weight[truth].sum())}
