"""Which physical effect sets the FP rate at 90 % TP? The leaderboard pipeline with one effect removed
at a time, and with a push protocol restricted to observable pushes on the upper arm, forearm and
end effector.

Every variant simulates the same arms with the same seeds; only the named setting differs. Rollouts
go to the usual cache, so a rerun only recomputes what changed.

    python benchmarks/ablation.py [--arms 0 1 2] [--detector TR --detector GMM] [--cache DIR]
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

import pandas as pd

from detectors import REGISTRY, load_detector
from eval.benchmark import BENCHMARKS, default_cache
from eval.leaderboard import run_leaderboard
from gmmcd_env import Fidelity, PushConfig

LOW_COST = Fidelity()
VARIANTS = {
    "low_cost (bench-v0)": {},
    "no encoder quantisation": {"fidelity": LOW_COST.with_(quantization=False)},
    "true velocity (no differentiation/filter)": {"fidelity": LOW_COST.with_(velocity_estimation=False)},
    "quantisation and velocity ideal": {"fidelity": LOW_COST.with_(quantization=False, velocity_estimation=False)},
    "no friction": {"fidelity": LOW_COST.with_(friction=False)},
    "no model error, no cable": {"fidelity": LOW_COST.with_(model_error=False, cable=False)},
    "ideal": {"fidelity": Fidelity.ideal()},
    # the fitting runs keep pushes=False: a push protocol only reaches the test runs
    "low_cost, observable pushes on link3/link4/ee": {
        "pushes": PushConfig(unobservable_fraction=0.0, target_weights=(0.0, 0.0, 1.0, 1.0, 1.0))},
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--arms", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--detector", action="append", help="default: all registered")
    parser.add_argument("--cache", default=None)
    parser.add_argument("--jobs", type=int, default=0)
    args = parser.parse_args()
    detectors = [load_detector(d) for d in (args.detector or list(REGISTRY))]
    base = replace(BENCHMARKS["bench-v0"], arm_seeds=tuple(args.arms), fit_excitation_seeds=(0, 1), test_episodes=2)
    cache = Path(args.cache) if args.cache else default_cache()
    rows = []
    for label, change in VARIANTS.items():
        spec = replace(base, name=label, env=change)
        table = run_leaderboard(spec, detectors, cache, jobs=args.jobs, progress=False).table()
        for _, row in table.iterrows():
            rows.append({"variant": label, "detector": row.detector, "fp_at_tp90": 100 * row.fp_at_tp90,
                         "std": 100 * row.fp_at_tp90_std, "auc": row.auc})
        print(f"done: {label}", flush=True)
    frame = pd.DataFrame(rows)
    print(f"\nFP rate at 90 % TP (%), mean over arms {args.arms} (fit: excitation 0, 1 x 40 s; test: 2 x 60 s)")
    print(frame.pivot(index="variant", columns="detector", values="fp_at_tp90").loc[list(VARIANTS)].round(1)
          .to_markdown())
    print("\nAUC")
    print(frame.pivot(index="variant", columns="detector", values="auc").loc[list(VARIANTS)].round(3).to_markdown())


if __name__ == "__main__":
    main()
