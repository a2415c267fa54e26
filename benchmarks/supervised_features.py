"""How GB-sup's features and bench-v2's labelled minutes were chosen: on tuning arms, never on a test score.

    python benchmarks/supervised_features.py [--arms 900-901] [--jobs 0]

``detectors.supervised.BoostedClassifier`` learns contact against free motion from labelled pushed runs of the arm
(the benchmark's ``labelled_episodes``, seeds no test run uses). This runs bench-v2's protocol (the paper tier, its
pushes, the observable headline) on as-built tuning arms that bench-v2 never runs, with 1 and 3 labelled episodes of
60 s, and prints FP at 90 % TP per arm of
- "all joints at once": one classifier on every joint's (qd, r, r low-passed at 10 and 50 ms), without or with the
  joint velocities (a probe's classifier, written out below);
- "pooled": the registered design, one classifier for every joint on the joint's own features in units of its free
  spread and to the sign of its 50 ms level, without the joint's number, with it (registered), and with it and the
  joint's velocity (to the same sign);
beside GMM-lp and GMM-lp-decay on the same arms.

These designs were chosen learning from the labelled runs alone, as GB-sup's first version did. With ``--free`` it
runs instead, from 3 labelled minutes on tuning arms 900-915, the registered design learnt from the labelled runs
alone and from them and the fitting runs' collision-free motion (3 x 40 s of excitation more of the free class; on
bench-v2's arms 8 and 28 the first version's false positives lay in free motion that the labelled runs' free time
did not show), with GMM-lp and GMM-lp-decay. The second is registered.
"""

from __future__ import annotations

import argparse
import warnings
from dataclasses import replace

import numpy as np
import pandas as pd
from sklearn.ensemble import HistGradientBoostingClassifier

from detectors import REGISTRY, BoostedClassifier
from detectors.base import sample_steps
from detectors.smoothed import low_pass
from eval.bench.rollouts import ensure_rollouts, load
from eval.bench.specs import tuning_spec
from eval.cache_dirs import rollout_cache
from eval.cli.common import seed_list
from eval.scoring.attribution import observable
from eval.scoring.evaluation import evaluate, supervised_training
from eval.scoring.metrics import TARGET_TP, roc
from gmmcd_env.core.constants import N_JOINTS
from gmmcd_env.core.durations import sample_durations

LABELLED_EPISODES = (1, 3)


class AllJoints:
    """One classifier on every joint's signals at once (qd optional): the first design, not registered."""

    def __init__(self, velocities: bool):
        self.velocities = velocities

    def features(self, data: pd.DataFrame) -> np.ndarray:
        r = data[[f"r{j}" for j in range(1, N_JOINTS + 1)]].to_numpy()
        step = sample_steps(data, "AllJoints", "its low-passes need the sample times")
        parts = [r, low_pass(r, step, 0.01), low_pass(r, step, 0.05)]
        if self.velocities:
            parts.insert(0, data[[f"qd{j}" for j in range(1, N_JOINTS + 1)]].to_numpy())
        return np.column_stack(parts)

    def fp_at_tp90(self, labelled: pd.DataFrame, fit: pd.DataFrame, test: pd.DataFrame) -> float:
        data, positive, weight = supervised_training(labelled, fit, "observable", with_fitting_runs=False)
        weight = weight * sample_durations(data["t"].to_numpy(), data["episode"].to_numpy())
        model = HistGradientBoostingClassifier(random_state=0).fit(self.features(data), positive, sample_weight=weight)
        return _scored(model.decision_function(self.features(test)), fit, test)


class Pooled(BoostedClassifier):
    """The registered design, without the joint's number or with the joint's velocity (to the level's sign) too."""

    def __init__(self, variant: str = "registered", **kwargs):
        super().__init__(**kwargs)
        self.variant = variant

    def _arrays(self, data: pd.DataFrame) -> dict[str, np.ndarray]:
        self._qd = data[[f"qd{j}" for j in self.joints_]].to_numpy()  # the rows _features is given next
        return super()._arrays(data)

    def _features(self, r: np.ndarray, step: np.ndarray) -> np.ndarray:
        x = super()._features(r, step)
        if self.variant == "no joint number":
            return x[:, :-1]
        if self.variant == "with qd":
            sign = np.where(low_pass(r, step, self.time_constants[-1]) < 0, -1.0, 1.0)
            return np.column_stack([x, (self._qd * sign).T.ravel()])
        return x


def design_rows(labelled: pd.DataFrame, fit: pd.DataFrame, test: pd.DataFrame) -> dict[str, float]:
    """The designs' figures on one arm (the module docstring's list)."""
    row = {"all joints, with qd": AllJoints(velocities=True).fp_at_tp90(labelled, fit, test),
           "all joints, no qd": AllJoints(velocities=False).fp_at_tp90(labelled, fit, test)}
    for variant in ("no joint number", "registered", "with qd"):
        model = Pooled(variant).fit(*supervised_training(labelled, fit, "observable", with_fitting_runs=False))
        row[f"pooled, {variant}"] = _scored(model.score_samples(test), fit, test)
    return row


def free_rows(labelled: pd.DataFrame, fit: pd.DataFrame, test: pd.DataFrame) -> dict[str, float]:
    """``--free``'s figures on one arm: the registered design learnt from the labelled runs alone and with the
    fitting runs (registered)."""
    alone = BoostedClassifier().fit(*supervised_training(labelled, fit, "observable", with_fitting_runs=False))
    registered = BoostedClassifier().fit(*supervised_training(labelled, fit, "observable"))
    return {"labelled runs alone": _scored(alone.score_samples(test), fit, test),
            "with the fitting runs (registered)": _scored(registered.score_samples(test), fit, test)}


def _scored(score: np.ndarray, fit: pd.DataFrame, test: pd.DataFrame) -> float:
    positive = observable(test, fit)
    counted = positive | ~test["in_collision"].to_numpy(bool)
    weight = sample_durations(test["t"].to_numpy(), test["episode"].to_numpy())
    return roc(score[counted], positive[counted], weight[counted]).fp_at_tp(TARGET_TP)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--arms", type=seed_list, default=(900, 901), metavar="A-B")
    parser.add_argument("--jobs", type=int, default=0)
    parser.add_argument("--free", action="store_true", help="instead, the registered design with the fitting runs")
    args = parser.parse_args()
    specs = {n: replace(tuning_spec(tuple(args.arms)), labelled_episodes=n)
             for n in ((3,) if args.free else LABELLED_EPISODES)}
    runs = {run for spec in specs.values() for arm in spec.arms() for run in (*arm.fit, *arm.test, *arm.labelled)}
    paths = ensure_rollouts(sorted(runs, key=repr), rollout_cache(), args.jobs)
    rows = []
    for n, spec in specs.items():
        for arm in spec.arms():
            fit, test, labelled = load(arm.fit, paths), load(arm.test, paths), load(arm.labelled, paths)
            row = {"labelled minutes": n, "arm": arm.arm_seed}
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                for name in ("GMM-lp", "GMM-lp-decay"):
                    row[name] = evaluate(name, REGISTRY[name](), fit, test, "observable").summary["fp_at_tp90"]
                row.update((free_rows if args.free else design_rows)(labelled, fit, test))
            rows.append(row)
            print({k: (round(100 * v, 2) if isinstance(v, float) else v) for k, v in row.items()}, flush=True)
    table = pd.DataFrame(rows)
    rates = table.columns[2:]
    table[rates] = (100 * table[rates]).round(2)
    print("\nFP at 90 % TP (%), observable collision time, per tuning arm:\n")
    print(table.to_markdown(index=False))
    print("\nmean over arms:\n")
    print(table.drop(columns="arm").groupby("labelled minutes").mean().round(2).to_markdown())


if __name__ == "__main__":
    main()
