"""Fit detectors on collision-free data, score them on pushed runs, and rank them.

Per arm, each detector is fitted on that arm's fitting runs and scored on its test runs; the
headline is the FP rate at 90 % TP of the duration-weighted ROC (threshold chosen per arm), then
averaged over arms with its 95 % bootstrap CI. Event figures use the same per-arm threshold, and
again (the ``*_fp5`` columns) the threshold that keeps the FP rate at 5 %, where alarms are rare
enough for delays to mean something. The arm is the unit of the statistics (``eval.stats``): every
detector is scored on the same arms, so pairs are compared by their paired differences, and the
``rank`` and ``group`` columns say which detectors the tests can and cannot separate.
"""

from __future__ import annotations

import copy
import functools
import hashlib
import inspect
import os
import pickle
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from sklearn.base import clone

from eval import stats
from eval.attribution import false_alarm_joints, observability_scores
from eval.benchmark import ArmRuns, BenchmarkSpec, CacheWarning, Run, ensure_rollouts, load
from eval.events import alarm_summary, breakdown, event_stats, events_of
from eval.metrics import TARGET_TP, Roc, roc, sample_durations
from eval.parallel import parallel_map

LOW_FP = 0.05  # the secondary operating point: TP rate at 5 % FP
REQUIRED = ("t", "in_collision")
MIN_ARMS_TO_RANK = 8  # below this many arms the table says it cannot rank (see eval/benchmark.py)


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


def spread(values: pd.Series) -> float:
    """The standard deviation over arms (ddof 0); NaN for a single arm, where there is no spread to show."""
    return float(values.std(ddof=0)) if len(values) > 1 else np.nan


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
    summary = {"fp_at_tp90": curve.fp_at_tp(TARGET_TP), "tp_at_fp5": curve.tp_at_fp(LOW_FP), "auc": curve.auc,
               "threshold_tp90": threshold, **alarm_summary(test, alarm, weight, events),
               **observability_scores(score, test, fit, weight)}
    joints = {}
    if callable(getattr(model, "joint_scores", None)):
        try:
            per_joint = np.asarray(model.joint_scores(test), dtype=float)
        except NotImplementedError:  # a plug-in detector that scores the arm as a whole
            per_joint = None
        if per_joint is not None:
            joints = false_alarm_joints(per_joint, list(model.joints_), alarm, truth, weight, threshold)
    return Evaluation(name, getattr(model, "track", "unsupervised"), thin(curve), threshold, summary, events,
                      breakdown(test, alarm, weight, events, "kind") if has_kinds else pd.DataFrame(),
                      breakdown(test, alarm, weight, events, "target") if has_kinds else pd.DataFrame(), quiet,
                      model, joints)


@dataclass
class LeaderboardResult:
    """Per-arm evaluations and their aggregate tables; ``name`` and ``description`` say what data, and
    ``paths`` where each arm's rollouts are cached (for the figures of one run)."""

    name: str
    description: str
    evaluations: dict[tuple[str, int], Evaluation]  # (detector, arm_seed)
    arms: tuple[ArmRuns, ...] = ()
    paths: dict[Run, Path] = field(default_factory=dict)

    @property
    def detectors(self) -> list[str]:
        return list(dict.fromkeys(d for d, _ in self.evaluations))

    @property
    def arm_seeds(self) -> list[int]:
        return sorted({a for _, a in self.evaluations})

    @property
    def can_rank(self) -> bool:
        """Whether there are enough arms for the statistics to separate detectors at all."""
        return len(self.arm_seeds) >= MIN_ARMS_TO_RANK

    def per_arm(self) -> pd.DataFrame:
        return pd.DataFrame([{"arm_seed": arm, **ev.row()} for (_, arm), ev in self.evaluations.items()])

    def arm_data(self, arm_seed: int) -> tuple[pd.DataFrame, pd.DataFrame]:
        """(fitting data, test data) of one arm, from the cache."""
        runs = {a.arm_seed: a for a in self.arms}
        if arm_seed not in runs:
            raise ValueError(f"arm_seed: expected one of {sorted(runs)}, got {arm_seed!r}")
        return load(runs[arm_seed].fit, self.paths), load(runs[arm_seed].test, self.paths)

    @cached_property
    def pairwise(self) -> pd.DataFrame:
        """Every pair of detectors: paired differences over arms, their CIs and Holm-adjusted Wilcoxon p."""
        return stats.pairwise(self.per_arm(), self.detectors)

    def ranks(self, metric: str = "fp_at_tp90") -> pd.Series:
        """Mean rank over arms (1 = best) of every detector."""
        return stats.mean_ranks(self.per_arm(), metric, self.detectors)

    def friedman(self, metric: str = "fp_at_tp90") -> tuple[float, float]:
        return stats.friedman(self.per_arm(), metric, self.detectors)

    def table(self) -> pd.DataFrame:
        """One row per detector, best (lowest FP at 90 % TP) first, with CIs over arms, rank and group."""
        arms = self.per_arm()
        rows = []
        for name, g in arms.groupby("detector", sort=False):
            events = pd.concat([ev.events for (d, _), ev in self.evaluations.items() if d == name], ignore_index=True)
            quiet = pd.concat([ev.events_fp5 for (d, _), ev in self.evaluations.items() if d == name],
                              ignore_index=True)
            g = g.sort_values("arm_seed")
            fp_mean, fp_low, fp_high = stats.mean_ci(g.fp_at_tp90.to_numpy())
            _, tp_low, tp_high = stats.mean_ci(g.tp_at_fp5.to_numpy())
            rows.append({
                "detector": name, "track": g.track.iloc[0],
                "fp_at_tp90": fp_mean, "fp_at_tp90_ci_low": fp_low, "fp_at_tp90_ci_high": fp_high,
                "fp_at_tp90_std": spread(g.fp_at_tp90),
                "fp_at_tp90_min": g.fp_at_tp90.min(), "fp_at_tp90_max": g.fp_at_tp90.max(),
                "tp_at_fp5": g.tp_at_fp5.mean(), "tp_at_fp5_ci_low": tp_low, "tp_at_fp5_ci_high": tp_high,
                "auc": g.auc.mean(), "auc_std": spread(g.auc),
                **event_stats(events), "false_alarms_per_min": g.false_alarms_per_min.mean(),
                **{f"{k}_fp5": v for k, v in event_stats(quiet).items()},
                "fp_at_tp90_observable": g.fp_at_tp90_observable.mean(), "observable_share": g.observable_share.mean(),
                "arms": len(g),
            })
        table = pd.DataFrame(rows).sort_values("fp_at_tp90", kind="stable").reset_index(drop=True)
        ranks, groups = stats.ranks_and_groups(list(table.detector), self.pairwise)
        table.insert(2, "rank", ranks)
        table.insert(3, "group", groups)
        return table

    def false_alarm_joints(self) -> pd.DataFrame:
        """Per detector: the share of its false-positive time each joint's score is above threshold, over arms."""
        rows = [{"detector": d, "arm_seed": a, **ev.false_alarm_joints} for (d, a), ev in self.evaluations.items()
                if ev.false_alarm_joints]
        if not rows:
            return pd.DataFrame()
        return pd.DataFrame(rows).drop(columns="arm_seed").groupby("detector", sort=False).mean().reset_index()

    def chosen_components(self) -> pd.DataFrame:
        """Each mixture detector's components per joint (its ``n_components_``), arm by arm."""
        rows = []
        for (name, arm), ev in self.evaluations.items():
            model = getattr(ev.model, "detector_", ev.model)  # a low-passed wrapper's inner detector
            if hasattr(model, "n_components_"):
                rows.append({"detector": name, "arm_seed": arm,
                             **{f"joint{j}": k for j, k in zip(model.joints_, model.n_components_)}})
        return pd.DataFrame(rows)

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
        stats_ = events.groupby(["detector", by]).agg(event_recall=("detected", "mean"),
                                                      median_delay_ms=("delay_ms", "median")).reset_index()
        return out.drop(columns="tp_s").merge(stats_, on=["detector", by], how="left")


EVALUATION_CODE = ("leaderboard.py", "metrics.py", "events.py", "attribution.py")  # in eval/: what an Evaluation holds


@functools.cache
def _source_digest(cls: type) -> bytes:
    """Hash of the source files the results of a detector class depend on: the ``detectors`` package,
    the files of its classes, and the evaluation code here (read once per class and process)."""
    import detectors

    files = set(Path(detectors.__file__).parent.glob("*.py"))
    files |= {Path(f) for base in cls.__mro__ if (f := _source_file(base)) is not None}
    here = Path(__file__).parent
    digest = hashlib.sha256()
    for path in sorted(files | {here / name for name in EVALUATION_CODE}):
        digest.update(path.read_bytes())
    return digest.digest()


def _source_file(cls: type) -> str | None:
    try:
        return inspect.getsourcefile(cls)
    except TypeError:  # a built-in class
        return None


def evaluation_key(name: str, detector: object, arm: ArmRuns, paths: dict[Run, Path]) -> str | None:
    """Cache key of one detector's evaluation on one arm: its name, class, parameters and code, and the
    arm's rollout files (whose names key the simulation); None for a detector without ``get_params``,
    whose settings cannot be told apart (it is always evaluated afresh)."""
    if not callable(getattr(detector, "get_params", None)):
        return None
    digest = hashlib.sha256()
    cls = type(detector)
    digest.update(repr((name, cls.__module__, cls.__qualname__, sorted(detector.get_params(deep=True).items()),
                        [paths[r].name for r in (*arm.fit, *arm.test)])).encode())
    digest.update(_source_digest(cls))
    return digest.hexdigest()[:24]


def _read_evaluation(path: Path, name: str) -> Evaluation | None:
    """The cached evaluation of ``name`` at ``path`` (None: not cached). A file that fails its checksum
    (its first 32 bytes: the SHA-256 of the rest) or holds something else is reported and ignored."""
    if not path.exists():
        return None
    try:
        data = path.read_bytes()
        if hashlib.sha256(data[32:]).digest() != data[:32]:
            raise ValueError("checksum differs")
        evaluation = pickle.loads(data[32:])
        if not isinstance(evaluation, Evaluation) or evaluation.detector != name:
            raise ValueError(f"holds no evaluation of {name}")
        return evaluation
    except Exception as err:  # a damaged or foreign file (unpickling raises many kinds): evaluate again
        warnings.warn(f"evaluation cache: could not read {path.name} ({err}); evaluating {name} again", CacheWarning,
                      stacklevel=2)
        return None


def _write_evaluation(path: Path, evaluation: Evaluation) -> None:
    """Write ``evaluation`` behind its checksum, so that the file appears whole or not at all."""
    data = pickle.dumps(evaluation, protocol=pickle.HIGHEST_PROTOCOL)
    partial = path.with_name(f".{path.name}.{os.getpid()}.partial")
    partial.write_bytes(hashlib.sha256(data).digest() + data)
    partial.replace(path)


def _evaluate_arm(arm: ArmRuns, paths: dict[Run, Path], detectors: Sequence[tuple[str, object, Path | None]]
                  ) -> list[Evaluation]:
    """Each (name, detector, cache file or None) of ``detectors`` on one arm: a unit of work for the workers."""
    fit, test = load(arm.fit, paths), load(arm.test, paths)
    evaluations = []
    for name, detector, path in detectors:
        evaluations.append(evaluate(name, detector, fit, test))
        if path is not None:
            _write_evaluation(path, evaluations[-1])
    return evaluations


def run_leaderboard(spec: BenchmarkSpec, detectors: Sequence[tuple[str, object]], cache: Path, jobs: int = 0,
                    progress: bool = True, backend: str = "local") -> LeaderboardResult:
    """Simulate (or load from ``cache``) the benchmark's rollouts and evaluate every detector on every arm,
    arms in parallel on ``jobs`` workers of ``backend`` (see ``eval.parallel``; 0 = one per core).
    Evaluations are cached too (under ``cache/evaluations``), keyed by the detector's name, class,
    parameters and source code and by the arm's rollouts, so a rerun re-fits only what changed."""
    from tqdm.auto import tqdm

    if len({name for name, _ in detectors}) != len(detectors):
        raise ValueError("detectors: two detectors share a name")
    arms = spec.arms()
    runs = [run for arm in arms for run in (*arm.fit, *arm.test)]
    with tqdm(total=len(runs), desc="rollouts (cached ones are instant)", disable=not progress, leave=False) as bar:
        paths = ensure_rollouts(runs, cache, jobs, progress=bar.update, backend=backend)
    store = Path(cache) / "evaluations"
    store.mkdir(parents=True, exist_ok=True)
    found, todo = {}, []
    for arm in arms:
        missing = []
        for name, detector in detectors:
            key = evaluation_key(name, detector, arm, paths)
            path = store / f"{key}.pkl" if key is not None else None
            if path is not None and (cached := _read_evaluation(path, name)) is not None:
                found[(name, arm.arm_seed)] = cached
            else:
                missing.append((name, detector, path))
        if missing:
            todo.append((arm, paths, missing))
    with tqdm(total=len(todo), desc=f"arms x {len(detectors)} detectors", disable=not progress, leave=False) as bar:
        for (arm, _, _), arm_evaluations in zip(todo, parallel_map(_evaluate_arm, todo, jobs, backend, bar.update)):
            found.update({(ev.detector, arm.arm_seed): ev for ev in arm_evaluations})
    evaluations = {(name, arm.arm_seed): found[(name, arm.arm_seed)] for arm in arms for name, _ in detectors}
    return LeaderboardResult(spec.name, spec.describe(), evaluations, tuple(arms), paths)
