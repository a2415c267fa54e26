"""GMR-cusum's reference value k, chosen on tuning arms that bench-v2 never runs, never on its own scores.

    python benchmarks/cusum_reference.py [--arms 900-905] [--references 0.5 1 1.5 2 2.5 3 4]

The GMR's deviation z of a free arm is far from white noise: it drifts with the state the mixture does not see
(50 ms low-passed, |z| > 0.5 for 57-64 % of the fitting time on joints 3 and 4 of arm 0), so Page's textbook
k = half the shift to detect makes the sums grow without a collision. This runs bench-v2's protocol (the paper
tier, its pushes, the observable headline) on as-built arms 900-905 with their own seeds and prints, per k,
FP at 90 % TP (observable time) and the median delay over the arms, beside GMM-lp and GMR on the same runs.
"""

from __future__ import annotations

import warnings

import pandas as pd

from detectors import GMRCusum, GMRDetector, LowPassedGMM
from eval.bench.rollouts import arm_frames
from eval.bench.specs import tuning_spec
from eval.cache_dirs import rollout_cache
from eval.cli.common import tuning_parser
from eval.scoring.evaluation import evaluate


def main() -> None:
    parser = tuning_parser(__doc__.splitlines()[0])
    parser.add_argument("--references", type=float, nargs="+", default=[0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0])
    args = parser.parse_args()
    spec = tuning_spec(args.arms)
    detectors = {"GMM-lp": LowPassedGMM(), "GMR": GMRDetector(),
                 **{f"GMR-cusum k={k:g}": GMRCusum(reference=k) for k in args.references}}
    rows = []
    for arm, fit, test in arm_frames(spec.arms(), rollout_cache(), args.jobs):
        for name, detector in detectors.items():
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                row = evaluate(name, detector, fit, test, spec.headline).row()
            rows.append({"arm": arm.arm_seed, "detector": name, "fp_at_tp90": row["fp_at_tp90"],
                         "median_delay_ms": row["median_delay_ms"], "auc": row["auc"]})
        print(f"arm {arm.arm_seed} done", flush=True)
    table = pd.DataFrame(rows).groupby("detector", sort=False)[["fp_at_tp90", "median_delay_ms", "auc"]].median()
    print(f"bench-v2's protocol on arms {list(args.arms)} (medians over arms; FP at 90 % TP on observable time, %):")
    print(table.round(3).to_markdown())


if __name__ == "__main__":
    main()
