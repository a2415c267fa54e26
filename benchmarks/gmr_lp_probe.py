"""GMR on low-passed signals (GMR-lp, not registered), per hardware tier, paired with a tier map's rows.

    python benchmarks/gmr_lp_probe.py --tier-map out/tiers [--arms 8]

GMR wins the ``fine`` tier and GMM-lp the cheap ones; GMR-lp joins the two: ``detectors.smoothed.LowPassed``
around ``detectors.gmr.GMRDetector``, the 50 ms filter of GMM-lp. It is not in the registry (a row there re-fits
every cached evaluation and lengthens every leaderboard), so this measures it first, on the arms and runs of a
``gmmcd leaderboard --tier all --arms N --out DIR`` run (its ``TIER/per_arm.csv``), with bench-v2's headline,
and prints its FP at 90 % TP per tier beside the best row of that tier, with the paired difference and its 95 %
bootstrap CI over arms.
"""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.stats import bootstrap

from detectors.gmr import GMRDetector
from detectors.smoothed import LowPassed
from eval.bench.rollouts import arm_frames
from eval.bench.specs import BENCHMARKS
from eval.cache_dirs import rollout_cache
from eval.scoring.evaluation import evaluate
from gmmcd_env.sim.tiers import TIERS


class LowPassedGMR(LowPassed):
    """GMR-lp: GMR on low-passed velocities and residuals."""

    base = GMRDetector


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tier-map", type=Path, required=True, help="a `gmmcd leaderboard --tier all` output dir")
    parser.add_argument("--arms", type=int, default=8)
    parser.add_argument("--jobs", type=int, default=0)
    args = parser.parse_args()
    bench = BENCHMARKS["bench-v2"].with_arms(args.arms)
    rows = []
    for tier in [t for t in TIERS if (args.tier_map / t / "per_arm.csv").exists()]:
        spec = bench.with_tier(tier)
        probe = {}
        for arm, fit, test in arm_frames(spec.arms(), rollout_cache(), args.jobs):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                probe[arm.arm_seed] = evaluate("GMR-lp", LowPassedGMR(), fit, test, spec.headline).row()["fp_at_tp90"]
        per_arm = pd.read_csv(args.tier_map / tier / "per_arm.csv").pivot(index="arm_seed", columns="detector",
                                                                           values="fp_at_tp90")
        ours = pd.Series(probe).loc[per_arm.index]
        best = per_arm.mean().idxmin()
        difference = 100 * (ours - per_arm[best]).to_numpy()
        ci = bootstrap((difference,), np.mean, n_resamples=2000, random_state=0, method="percentile").confidence_interval
        rows.append({"tier": tier, "GMR-lp FP@TP90 %": round(100 * ours.mean(), 2), "best row": best,
                     "its FP@TP90 %": round(100 * per_arm[best].mean(), 2),
                     "GMR-lp - best (points)": f"{difference.mean():+.2f} [{ci.low:+.2f}, {ci.high:+.2f}]"})
        print(f"tier {tier} done", flush=True)
    print(pd.DataFrame(rows).to_markdown(index=False))


if __name__ == "__main__":
    main()
