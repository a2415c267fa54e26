"""Collision isolation on bench-v2: which link each push hit, from the most distal joint above its level.

    python benchmarks/isolation.py [--arms 32] [--detectors GMM-lp GMR TR-lp]

On bench-v2's arms (the paper tier; its cached rollouts), each detector is fitted on the arm's collision-free
excitation runs; each joint's level is the 0.99 quantile of the joint's own score there (``eval.scoring.
isolation``). Each push of the test runs is isolated to the link of the most distal joint above its level
(the most frequent answer over the push's samples). Prints the accuracy per true link (mean over arms of each
arm's share, with its 95 % bootstrap CI over arms), beside the same rule on the true external joint torques
(``truth``: what a noise-free residual would isolate under bench-v2's observability levels), and the
confusion matrix of the first detector, pooled over arms.
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np
import pandas as pd
from scipy.stats import bootstrap

from detectors import load_detector
from eval.bench.rollouts import arm_frames
from eval.bench.specs import BENCHMARKS
from eval.cache_dirs import rollout_cache
from eval.scoring.isolation import distal_joint, isolate_pushes, levels_of, torque_levels


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--arms", type=int, default=32, help="bench-v2's first N arms")
    parser.add_argument("--detectors", nargs="+", default=["GMM-lp", "GMR", "TR-lp"])
    parser.add_argument("--jobs", type=int, default=0)
    args = parser.parse_args()
    arms = BENCHMARKS["bench-v2"].with_arms(args.arms).arms()
    pushes = []
    for arm, fit, test in arm_frames(arms, rollout_cache(), args.jobs):
        torque, noise = torque_levels(fit, test)
        found = {"truth": isolate_pushes(distal_joint(torque, noise), test)}
        for name in args.detectors:
            _, detector = load_detector(name)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                detector.fit(fit)
                levels = levels_of(detector.joint_scores(fit))
                found[name] = isolate_pushes(distal_joint(detector.joint_scores(test), levels), test)
        for name, frame in found.items():
            pushes.append(frame.assign(arm=arm.arm_seed, detector=name))
    frame = pd.concat(pushes, ignore_index=True).assign(right=lambda f: f["isolated"] == f["link"])
    per_arm = frame.groupby(["detector", "link", "arm"])["right"].mean().reset_index()
    rows = []
    for (name, link), part in per_arm.groupby(["detector", "link"], sort=False):
        shares = 100.0 * part["right"].to_numpy()
        ci = bootstrap((shares,), np.mean, n_resamples=2000, random_state=0, method="percentile").confidence_interval
        rows.append({"detector": name, "link": int(link), "accuracy %": f"{shares.mean():.0f} [{ci.low:.0f}, {ci.high:.0f}]",
                     "pushes": int((frame["detector"].eq(name) & frame["link"].eq(link)).sum())})
    table = pd.DataFrame(rows).pivot(index="detector", columns="link", values="accuracy %")
    table.columns = [f"link {c}" for c in table.columns]
    print(f"Isolation on bench-v2's first {args.arms} arms: accuracy per true link, % of its pushes "
          "(mean over arms, 95 % bootstrap CI over arms):")
    print(table.loc[["truth", *args.detectors]].to_markdown())
    first = frame[frame["detector"] == args.detectors[0]]
    confusion = pd.crosstab(first["link"], first["isolated"], rownames=["true link"], colnames=["isolated to"])
    print(f"\n{args.detectors[0]}, pooled over arms (0: no joint above its level):")
    print(confusion.to_markdown())


if __name__ == "__main__":
    main()
