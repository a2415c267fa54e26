"""How far a short residual run may end below its base: the tolerance of the residual-training test.

    python benchmarks/residual_tolerance.py [--seeds 0 1 2 3 4] [--timesteps 300]

Repeats the test's run (SAC, a residual on admittance, hand, trigger "truth", the curve's seeds 5000-5002) for
several training seeds and prints the final mean return minus the base's. The test's seed is fixed; its tolerance
is three times the worst dip over these repetitions.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import pandas as pd

from eval.reaction.training import TrainingConfig, train


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    parser.add_argument("--timesteps", type=int, default=300)
    args = parser.parse_args()
    dips = []
    for seed in args.seeds:
        config = TrainingConfig("sac", args.timesteps, seed, "hand", env={"trigger": "truth"}, residual="admittance",
                                curve_seeds=(5000, 5001, 5002), curve_every=args.timesteps)
        with tempfile.TemporaryDirectory() as tmp:
            train(config, Path(tmp) / "agent", progress=False)
            curve = pd.read_csv(Path(tmp) / "agent" / "learning_curve.csv")
        change = curve["return_mean"].iloc[-1] - curve["reference_return"].iloc[0]
        dips.append(change)
        print(f"training seed {seed}: final - base = {change:+.4f}", flush=True)
    print(f"worst: {min(dips):+.4f}; three times the worst dip: {3 * max(0.0, -min(dips)):.4f}")


if __name__ == "__main__":
    main()
