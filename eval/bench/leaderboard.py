"""Fit detectors on collision-free data, score them on pushed runs, and rank them.

Per arm, each detector is fitted on that arm's fitting runs and scored on its test runs
(``eval.scoring.evaluation``); the headline, the FP rate at 90 % TP with the threshold chosen per arm,
is then averaged over arms with its 95 % bootstrap CI. The arm is the unit of the statistics (``eval.stats``): every
detector is scored on the same arms, so pairs are compared by their paired differences, and the
``rank`` and ``group`` columns say which detectors the tests can and cannot separate.
"""

from __future__ import annotations

import hashlib
import os
import time
import warnings
from collections.abc import Hashable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np
import pandas as pd

from detectors.base import shared_fits_key
from detectors.mixture_cache import MIXTURES
from eval import stats
from eval.bench.rollouts import CacheWarning, ensure_rollouts, load
from eval.bench.specs import ArmRuns, BenchmarkSpec, Run
from eval.parallel import parallel_map
from eval.scoring.evaluation import Evaluation, evaluate, is_supervised
from eval.scoring.events import event_stats
from eval.scoring.fingerprint import detector_classes, scoring_digest
from gmmcd_env.utils.files import read_checksummed_pickle, write_checksummed_pickle

MIN_ARMS_TO_RANK = 8  # below this many arms the table says it cannot rank (see eval/bench/specs.py)
# Fewer arms to evaluate than this many per worker: each arm's detectors are split into jobs (evaluation_groups).
# With 3 arms on 2 workers (the quick benchmark) whole arms leave one worker idle for the third arm's fits.
ARMS_PER_WORKER_TO_SPLIT = 2
# More arms: the last this many of each worker are still split, so that no worker ends on a whole arm alone.
TAIL_ARMS_PER_WORKER_TO_SPLIT = 1


def spread(values: pd.Series) -> float:
    """The standard deviation over arms (ddof 0); NaN for a single arm, where there is no spread to show."""
    return float(values.std(ddof=0)) if len(values) > 1 else np.nan


@dataclass
class LeaderboardResult:
    """Per-arm evaluations and their aggregate tables; ``name`` and ``description`` say what data, and
    ``paths`` where each arm's rollouts are cached (for the figures of one run). Not to be changed once made: its
    tables are computed once."""

    name: str
    description: str
    evaluations: dict[tuple[str, int], Evaluation]  # (detector, arm_seed)
    arms: tuple[ArmRuns, ...] = ()
    paths: dict[Run, Path] = field(default_factory=dict)
    tier: str | None = None  # the hardware tier, when the benchmark names one: the tables then carry it
    # wall seconds of the run's phases ("rollouts", "evaluations"), for the time a reader can check; not compared
    seconds: dict[str, float] = field(default_factory=dict, compare=False)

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
        frame = pd.DataFrame([{"arm_seed": arm, **ev.row()} for (_, arm), ev in self.evaluations.items()])
        return frame if self.tier is None else frame.assign(tier=self.tier)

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
        return self._table.copy()  # computed once: its bootstrap CIs take a while on many arms

    @cached_property
    def _table(self) -> pd.DataFrame:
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
                "detector": name, "track": g.track.iloc[0], **({} if self.tier is None else {"tier": self.tier}),
                "fp_at_tp90": fp_mean, "fp_at_tp90_ci_low": fp_low, "fp_at_tp90_ci_high": fp_high,
                "fp_at_tp90_std": spread(g.fp_at_tp90),
                "fp_at_tp90_min": g.fp_at_tp90.min(), "fp_at_tp90_max": g.fp_at_tp90.max(),
                "tp_at_fp5": g.tp_at_fp5.mean(), "tp_at_fp5_ci_low": tp_low, "tp_at_fp5_ci_high": tp_high,
                "auc": g.auc.mean(), "auc_std": spread(g.auc),
                **event_stats(events), "false_alarms_per_min": g.false_alarms_per_min.mean(),
                **{f"{k}_fp5": v for k, v in event_stats(quiet).items()},
                **self._beside_the_headline(g), "observable_share": g.observable_share.mean(), "arms": len(g),
            })
        table = pd.DataFrame(rows).sort_values("fp_at_tp90", kind="stable").reset_index(drop=True)
        ranks, groups = stats.ranks_and_groups(list(table.detector), self.pairwise)
        table.insert(2, "rank", ranks)
        table.insert(3, "group", groups)
        return table

    @staticmethod
    def _beside_the_headline(g: pd.DataFrame) -> dict[str, float]:
        """The other positive class's figures, over arms: with the paper's headline (all collision time), FP at
        90 % TP on observable time only; with the observable headline, the paper's over all time, with its CI."""
        if "fp_at_tp90_all" not in g:
            return {"fp_at_tp90_observable": g.fp_at_tp90_observable.mean()}
        mean, low, high = stats.mean_ci(g.fp_at_tp90_all.to_numpy())
        return {"fp_at_tp90_all": mean, "fp_at_tp90_all_ci_low": low, "fp_at_tp90_all_ci_high": high,
                "auc_all": g.auc_all.mean()}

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


def evaluation_key(name: str, detector: object, arm: ArmRuns, paths: dict[Run, Path], headline: str = "all"
                   ) -> str | None:
    """Cache key of one detector's evaluation on one arm: its name, class, parameters and code, the arm's
    rollout files (whose names key the simulation) and the headline's positive class; None for a detector
    without ``get_params``, whose settings cannot be told apart (it is always evaluated afresh)."""
    if not callable(getattr(detector, "get_params", None)):
        return None
    digest = hashlib.sha256()
    cls = type(detector)
    runs = (*arm.fit, *arm.test, *(arm.labelled if is_supervised(detector) else ()))
    digest.update(repr((name, cls.__module__, cls.__qualname__, sorted(detector.get_params(deep=True).items()),
                        [paths[r].name for r in runs], headline)).encode())
    digest.update(scoring_digest(*detector_classes(detector)))
    return digest.hexdigest()[:24]


def _read_evaluation(path: Path, name: str) -> Evaluation | None:
    """The cached evaluation of ``name`` at ``path`` (None: not cached). A file that fails its checksum
    (its first 32 bytes: the SHA-256 of the rest) or holds something else is reported and ignored."""
    if not path.exists():
        return None
    try:
        evaluation = read_checksummed_pickle(path)
        if not isinstance(evaluation, Evaluation) or evaluation.detector != name:
            raise ValueError(f"holds no evaluation of {name}")
        return evaluation
    except Exception as err:  # a damaged or foreign file (unpickling raises many kinds): evaluate again
        warnings.warn(f"evaluation cache: could not read {path.name} ({err}); evaluating {name} again", CacheWarning,
                      stacklevel=2)
        return None


def _write_evaluation(path: Path, evaluation: Evaluation) -> None:
    """Write ``evaluation`` behind its checksum, so that the file appears whole or not at all."""
    write_checksummed_pickle(path, evaluation)


def evaluation_groups(detectors: Sequence[tuple]) -> list[list[tuple]]:
    """One arm's (name, detector, ...) items in groups, each one job: those whose ``shared_fits`` keys are equal
    together, so that the mixture cache serves their common fits in one process; those that share nothing
    (no key) with the group of fewest detectors. Grouping places work only: every evaluation is the same."""
    groups: dict[Hashable, list[tuple]] = {}
    alone = []
    for item in detectors:
        key = shared_fits_key(item[1])
        (alone if key is None else groups.setdefault(key, [])).append(item)
    parts = list(groups.values())
    if not parts:
        return [alone] if alone else []
    min(parts, key=len).extend(alone)
    return parts


def evaluation_jobs(todo: Sequence[tuple[ArmRuns, list[tuple]]], workers: int) -> list[tuple[ArmRuns, list[tuple]]]:
    """The (arm, its detectors' items) to evaluate as (arm, items) jobs for ``workers``, in the order they run.
    Few arms for the workers: each arm's detectors in groups of their own (``evaluation_groups``), so that no
    worker waits idle while another fits a whole arm. Many arms: one job per arm, which loads its data once,
    except the last ``TAIL_ARMS_PER_WORKER_TO_SPLIT`` of each worker, split so that the workers finish together
    (a whole bench-v2 arm is about 20 s of fits). Placing work changes no evaluation."""
    if workers <= 1:
        split_from = len(todo)
    elif len(todo) < ARMS_PER_WORKER_TO_SPLIT * workers:
        split_from = 0
    else:
        split_from = len(todo) - TAIL_ARMS_PER_WORKER_TO_SPLIT * workers
    return [(arm, group) for i, (arm, items) in enumerate(todo)
            for group in (evaluation_groups(items) if i >= split_from else [items])]


def _evaluate_arm(arm: ArmRuns, paths: dict[Run, Path], detectors: Sequence[tuple[str, object, Path | None]],
                  headline: str = "all", mixtures: Path | None = None) -> list[Evaluation]:
    """Each (name, detector, cache file or None) of ``detectors`` on one arm: a unit of work for the workers; the
    mixtures fitted are kept in and read from ``mixtures`` (``detectors.mixture_cache``; None: in memory only)."""
    fit, test = load(arm.fit, paths), load(arm.test, paths)
    labelled = load(arm.labelled, paths) if any(is_supervised(d) for _, d, _ in detectors) else None
    evaluations = []
    with MIXTURES.on_disk(mixtures):
        for name, detector, path in detectors:
            evaluations.append(evaluate(name, detector, fit, test, headline, labelled))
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
    supervised = [name for name, detector in detectors if is_supervised(detector)]
    if supervised and not spec.labelled_episodes:
        raise ValueError(f"{spec.name} has no labelled runs (labelled_episodes 0), which the supervised detector(s) "
                         f"{supervised} learn from")
    arms = spec.arms()
    runs = [run for arm in arms for run in (*arm.fit, *arm.test, *(arm.labelled if supervised else ()))]
    start = time.perf_counter()
    with tqdm(total=len(runs), desc="rollouts (cached ones are instant)", disable=not progress, leave=False) as bar:
        paths = ensure_rollouts(runs, cache, jobs, progress=bar.update, backend=backend)
    seconds = {"rollouts": time.perf_counter() - start}
    start = time.perf_counter()
    store = Path(cache) / "evaluations"
    store.mkdir(parents=True, exist_ok=True)
    found, todo = {}, []
    for arm in arms:
        missing = []
        for name, detector in detectors:
            key = evaluation_key(name, detector, arm, paths, spec.headline)
            path = store / f"{key}.pkl" if key is not None else None
            if path is not None and (cached := _read_evaluation(path, name)) is not None:
                found[(name, arm.arm_seed)] = cached
            else:
                missing.append((name, detector, path))
        if missing:
            todo.append((arm, missing))
    work = [(arm, paths, group, spec.headline, Path(cache) / "mixtures")
            for arm, group in evaluation_jobs(todo, jobs or os.cpu_count() or 1)]
    with tqdm(total=len(work), desc=f"evaluations ({len(todo)} arms x {len(detectors)} detectors, in {len(work)} jobs)",
              disable=not progress, leave=False) as bar:
        for (arm, *_), arm_evaluations in zip(work, parallel_map(_evaluate_arm, work, jobs, backend, bar.update)):
            found.update({(ev.detector, arm.arm_seed): ev for ev in arm_evaluations})
    evaluations = {(name, arm.arm_seed): found[(name, arm.arm_seed)] for arm in arms for name, _ in detectors}
    seconds["evaluations"] = time.perf_counter() - start
    return LeaderboardResult(spec.name, spec.describe(), evaluations, tuple(arms), paths, spec.env.get("tier"), seconds)
