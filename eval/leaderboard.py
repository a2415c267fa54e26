"""Fit detectors on collision-free data, score them on pushed runs, and rank them.

Per arm, each detector is fitted on that arm's fitting runs and scored on its test runs; the
headline is the FP rate at 90 % TP of the duration-weighted ROC (threshold chosen per arm), then
averaged over arms with its spread. Event figures use the same per-arm threshold, and again (the
``*_fp5`` columns) the threshold that keeps the FP rate at 5 %, where alarms are rare enough for
delays to mean something.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from sklearn.base import clone

from eval.benchmark import BenchmarkSpec, ensure_rollouts, load
from eval.events import alarm_summary, breakdown, event_stats, events_of
from eval.metrics import Roc, roc, sample_durations

TARGET_TP = 0.9
LOW_FP = 0.05  # the secondary operating point: TP rate at 5 % FP
REQUIRED = ("t", "in_collision")


@dataclass
class Evaluation:
    """One detector on one test set."""

    detector: str
    track: str
    roc: Roc
    threshold: float
    summary: dict[str, float]
    events: pd.DataFrame
    by_kind: pd.DataFrame
    by_target: pd.DataFrame
    events_fp5: pd.DataFrame  # the same pushes at the 5 % FP threshold

    def row(self) -> dict[str, float | str]:
        return {"detector": self.detector, "track": self.track, "fp_at_tp90": self.roc.fp_at_tp(TARGET_TP),
                "tp_at_fp5": self.roc.tp_at_fp(LOW_FP), "auc": self.roc.auc, "threshold_tp90": self.threshold,
                **self.summary}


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


def evaluate(name: str, detector, fit: pd.DataFrame, test: pd.DataFrame) -> Evaluation:
    """Fit a fresh copy of ``detector`` on ``fit`` (collision-free) and score it on ``test``."""
    check_test_data(test)
    if "in_collision" in fit.columns and fit["in_collision"].astype(bool).any():
        raise ValueError(f"fitting data holds {int(fit['in_collision'].astype(bool).sum())} collision sample(s); "
                         "detectors are fitted on collision-free data only")
    try:
        model = clone(detector)
    except TypeError:  # not a scikit-learn estimator: a deep copy is the next best fresh start
        model = copy.deepcopy(detector)
    model.fit(fit)
    score = np.asarray(model.score(test), dtype=float)
    if score.shape != (len(test),):
        raise ValueError(f"{name}.score returned shape {score.shape}, expected ({len(test)},)")
    weight = sample_durations(test["t"].to_numpy(), test["episode"].to_numpy() if "episode" in test else None)
    truth = test["in_collision"].to_numpy(bool)
    curve = roc(score, truth, weight)
    threshold = curve.threshold_at_tp(TARGET_TP)
    alarm = score >= threshold
    events = events_of(test, alarm)
    quiet = events_of(test, score >= curve.threshold_at_fp(LOW_FP))
    has_kinds = "push_kind" in test and "push_target" in test and len(events)
    return Evaluation(name, getattr(model, "track", "unsupervised"), curve, threshold,
                      alarm_summary(test, alarm, weight, events), events,
                      breakdown(test, alarm, weight, events, "kind") if has_kinds else pd.DataFrame(),
                      breakdown(test, alarm, weight, events, "target") if has_kinds else pd.DataFrame(), quiet)


@dataclass
class LeaderboardResult:
    """Per-arm evaluations and their aggregate table; ``name`` and ``description`` say what data."""

    name: str
    description: str
    evaluations: dict[tuple[str, int], Evaluation]  # (detector, arm_seed)

    def per_arm(self) -> pd.DataFrame:
        return pd.DataFrame([{"arm_seed": arm, **ev.row()} for (_, arm), ev in self.evaluations.items()])

    def table(self) -> pd.DataFrame:
        """One row per detector, best (lowest FP at 90 % TP) first."""
        arms = self.per_arm()
        rows = []
        for name, g in arms.groupby("detector", sort=False):
            events = pd.concat([ev.events for (d, _), ev in self.evaluations.items() if d == name], ignore_index=True)
            quiet = pd.concat([ev.events_fp5 for (d, _), ev in self.evaluations.items() if d == name],
                              ignore_index=True)
            rows.append({
                "detector": name, "track": g.track.iloc[0],
                "fp_at_tp90": g.fp_at_tp90.mean(), "fp_at_tp90_std": g.fp_at_tp90.std(ddof=0),
                "fp_at_tp90_min": g.fp_at_tp90.min(), "fp_at_tp90_max": g.fp_at_tp90.max(),
                "tp_at_fp5": g.tp_at_fp5.mean(), "auc": g.auc.mean(), "auc_std": g.auc.std(ddof=0),
                **event_stats(events), "false_alarms_per_min": g.false_alarms_per_min.mean(),
                **{f"{k}_fp5": v for k, v in event_stats(quiet).items()}, "arms": len(g),
            })
        return pd.DataFrame(rows).sort_values("fp_at_tp90", kind="stable").reset_index(drop=True)

    def breakdown(self, by: str) -> pd.DataFrame:
        """Per detector and push kind / target, pooled over arms."""
        frames = []
        for (name, arm), ev in self.evaluations.items():
            part = ev.by_kind if by == "kind" else ev.by_target
            if len(part):
                frames.append(part.assign(detector=name, arm_seed=arm))
        if not frames:
            return pd.DataFrame()
        both = pd.concat(frames, ignore_index=True)
        both["tp_s"] = both.tp_rate * both.collision_s
        out = both.groupby(["detector", by], sort=False).agg(collision_s=("collision_s", "sum"), tp_s=("tp_s", "sum"),
                                                               pushes=("pushes", "sum")).reset_index()
        out["tp_rate"] = out.tp_s / out.collision_s
        events = pd.concat([ev.events.assign(detector=d) for (d, _), ev in self.evaluations.items()], ignore_index=True)
        stats = events.groupby(["detector", by]).agg(event_recall=("detected", "mean"),
                                                     median_delay_ms=("delay_ms", "median")).reset_index()
        return out.drop(columns="tp_s").merge(stats, on=["detector", by], how="left")


def run_leaderboard(spec: BenchmarkSpec, detectors: Sequence[tuple[str, object]], cache: Path, jobs: int = 0,
                    progress: bool = True) -> LeaderboardResult:
    """Simulate (or load from ``cache``) the benchmark's rollouts and evaluate every detector on every arm."""
    from tqdm.auto import tqdm

    if len({name for name, _ in detectors}) != len(detectors):
        raise ValueError("detectors: two detectors share a name")
    arms = spec.arms()
    runs = [run for arm in arms for run in (*arm.fit, *arm.test)]
    with tqdm(total=len(runs), desc="rollouts (cached ones are instant)", disable=not progress, leave=False) as bar:
        paths = ensure_rollouts(runs, cache, jobs, progress=bar.update)
    evaluations = {}
    with tqdm(total=len(arms) * len(detectors), desc="detectors x arms", disable=not progress, leave=False) as bar:
        for arm in arms:
            fit, test = load(arm.fit, paths), load(arm.test, paths)
            for name, detector in detectors:
                evaluations[(name, arm.arm_seed)] = evaluate(name, detector, fit, test)
                bar.update(1)
    return LeaderboardResult(spec.name, spec.describe(), evaluations)
