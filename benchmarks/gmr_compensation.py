"""The GMR as friction compensation: the external-torque estimate r - E[r | qd] against the true tau_ext.

    python benchmarks/gmr_compensation.py [--arms 32]

On bench-v2's arms (its cached rollouts; the paper tier), the GMR fitted on each arm's collision-free
excitation runs predicts the residual a free arm shows at each velocity, E[r_i | qd_i] (``detectors.gmr``).
Subtracting it from the observer's residual is a friction (and model-error) compensation of the external-torque
estimate. Prints, per joint, the RMS error of the estimate against the true external joint torque on the test
runs, with and without the compensation, on collision-free time and on collision time: medians over arms, and
the paired difference (compensated - raw) with its 95 % bootstrap CI over arms.
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np
import pandas as pd
from scipy.stats import bootstrap

from detectors import GMRDetector
from eval.bench.rollouts import arm_frames
from eval.bench.specs import BENCHMARKS
from eval.cache_dirs import rollout_cache


def rms(x: np.ndarray) -> np.ndarray:
    return np.sqrt(np.mean(x * x, axis=0))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--arms", type=int, default=32, help="bench-v2's first N arms")
    parser.add_argument("--jobs", type=int, default=0)
    args = parser.parse_args()
    arms = BENCHMARKS["bench-v2"].with_arms(args.arms).arms()
    rows = []
    for arm, fit, test in arm_frames(arms, rollout_cache(), args.jobs):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            gmr = GMRDetector().fit(fit)
        joints = gmr.joints_
        r = test[[f"r{j}" for j in joints]].to_numpy()
        truth = test[[f"tau_ext{j}" for j in joints]].to_numpy()
        compensated = r - gmr.predict_residual(test)
        for where, mask in (("free", ~test["in_collision"].to_numpy(bool)), ("collision", test["in_collision"].to_numpy(bool))):
            raw_error, new_error = rms((r - truth)[mask]), rms((compensated - truth)[mask])
            for j, a, b in zip(joints, raw_error, new_error):
                rows.append({"arm": arm.arm_seed, "time": where, "joint": j, "raw": a, "compensated": b})
    frame = pd.DataFrame(rows)
    table = []
    for (where, joint), part in frame.groupby(["time", "joint"], sort=False):
        difference = (part["compensated"] - part["raw"]).to_numpy()
        ci = bootstrap((difference,), np.median, n_resamples=2000, random_state=0, method="percentile").confidence_interval
        table.append({"time": where, "joint": joint, "RMS error raw (Nm)": round(part["raw"].median(), 3),
                      "RMS error compensated (Nm)": round(part["compensated"].median(), 3),
                      "compensated - raw (Nm)": f"{np.median(difference):+.3f} [{ci.low:+.3f}, {ci.high:+.3f}]"})
    print(f"bench-v2's first {args.arms} arms (test runs; medians over arms, paired 95 % bootstrap CI over arms):")
    print(pd.DataFrame(table).to_markdown(index=False))


if __name__ == "__main__":
    main()
