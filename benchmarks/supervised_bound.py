"""A supervised upper bound for bench-v2: a classifier trained on labelled pushed runs of other arms.

    python benchmarks/supervised_bound.py [--train-arms 900-905] [--arms 32] [--leaderboard out/leaderboard]

How much do the unsupervised detectors leave? A gradient-boosted classifier (scikit-learn's
``HistGradientBoostingClassifier``) learns "observable collision or free" from the labelled pushed test runs of
as-built arms 900-905 (bench-v2's protocol with their own seeds; bench-v2 never runs them), and scores bench-v2's
arms, whose runs it never saw. Its features per joint: qd_i and the residual r_i, r_i low-passed at 10 ms and at
50 ms, each residual divided by the standard deviation of r_i on the scored arm's own collision-free fitting runs
(what any detector of the benchmark may know of the arm). Scored as bench-v2's headline (FP at 90 % TP on
observable collision time), per arm, paired with a leaderboard's per-arm rows (``per_arm.csv`` of ``gmmcd
leaderboard --out DIR``): the difference to each of its detectors with a 95 % bootstrap CI over arms.

The leaderboard itself fits every detector on collision-free data only, so this bound is a script, not a row.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.stats import bootstrap
from sklearn.ensemble import HistGradientBoostingClassifier

from detectors.base import sample_steps
from detectors.smoothed import low_pass
from eval.bench.rollouts import arm_frames
from eval.bench.specs import BENCHMARKS, TUNING_ARMS, tuning_spec
from eval.cache_dirs import rollout_cache
from eval.cli.common import seed_list
from eval.scoring.attribution import observable
from eval.scoring.metrics import TARGET_TP, roc
from gmmcd_env.core.constants import N_JOINTS
from gmmcd_env.core.durations import sample_durations

TIME_CONSTANTS = (0.01, 0.05)  # s: the low-passes of the residual among the features
MAX_TRAINING_ROWS = 200_000


def features(fit: pd.DataFrame, test: pd.DataFrame) -> np.ndarray:
    """The classifier's inputs for ``test``'s rows, the residuals in units of the arm's own free spread."""
    joints = range(1, N_JOINTS + 1)
    spread = np.array([fit[f"r{j}"].std() for j in joints])
    r = test[[f"r{j}" for j in joints]].to_numpy() / spread
    step = sample_steps(test, "supervised bound", "sample times set the filter")
    return np.column_stack([test[[f"qd{j}" for j in joints]].to_numpy(), r,
                            *(low_pass(r, step, tau) for tau in TIME_CONSTANTS)])


def labelled(fit: pd.DataFrame, test: pd.DataFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(features, label, weight) of the rows the headline counts: observable collision (1) and free (0) time."""
    positive = observable(test, fit)
    counted = positive | ~test["in_collision"].to_numpy(bool)
    weight = sample_durations(test["t"].to_numpy(), test["episode"].to_numpy())
    return features(fit, test)[counted], positive[counted], weight[counted]


def paired(difference: np.ndarray) -> str:
    ci = bootstrap((difference,), np.mean, n_resamples=2000, random_state=0, method="percentile").confidence_interval
    return f"{difference.mean():+.2f} [{ci.low:+.2f}, {ci.high:+.2f}]"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--train-arms", type=seed_list, default=TUNING_ARMS, metavar="A-B")
    parser.add_argument("--arms", type=int, default=32, help="bench-v2's first N arms to score")
    parser.add_argument("--leaderboard", type=Path, default=Path("out/leaderboard"),
                        help="a bench-v2 leaderboard's output directory (its per_arm.csv)")
    parser.add_argument("--jobs", type=int, default=0)
    args = parser.parse_args()
    per_arm_path = args.leaderboard / "per_arm.csv"
    if not per_arm_path.exists():
        raise SystemExit(f"{per_arm_path} not found: run `gmmcd leaderboard --out {args.leaderboard}` first")
    bench = BENCHMARKS["bench-v2"]
    training = tuning_spec(args.train_arms)
    parts = [labelled(fit, test) for _, fit, test in arm_frames(training.arms(), rollout_cache(), args.jobs)]
    x, y, w = (np.concatenate(p) for p in zip(*parts))
    rows = np.random.default_rng(0).choice(len(x), min(len(x), MAX_TRAINING_ROWS), replace=False)
    model = HistGradientBoostingClassifier(random_state=0).fit(x[rows], y[rows], sample_weight=w[rows])
    scores = []
    for arm, fit, test in arm_frames(bench.with_arms(args.arms).arms(), rollout_cache(), args.jobs):
        features_, truth, weight = labelled(fit, test)
        curve = roc(model.predict_proba(features_)[:, 1], truth, weight)
        scores.append({"arm_seed": arm.arm_seed, "fp_at_tp90": curve.fp_at_tp(TARGET_TP)})
    bound = pd.DataFrame(scores).set_index("arm_seed")["fp_at_tp90"]
    per_arm = pd.read_csv(per_arm_path).pivot(index="arm_seed", columns="detector", values="fp_at_tp90")
    per_arm = per_arm.loc[bound.index]
    print(f"Supervised bound, trained on arms {list(args.train_arms)}, scored on bench-v2's first {args.arms} arms: "
          f"FP at 90 % TP (observable) {100 * bound.mean():.2f} % (mean over arms)\n")
    table = [{"detector": name, "FP@TP90 % (mean over arms)": round(100 * per_arm[name].mean(), 2),
              "detector - bound (points)": paired(100 * (per_arm[name] - bound).to_numpy())}
             for name in per_arm.mean().sort_values().index]
    print(pd.DataFrame(table).to_markdown(index=False))


if __name__ == "__main__":
    main()
