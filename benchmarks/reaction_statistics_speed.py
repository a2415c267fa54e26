"""The reaction evaluation's statistics with rliable's own aggregates and with ``eval.reaction.aggregates``, side by side.

    python benchmarks/reaction_statistics_speed.py [--rounds 3] [--quick]

The frame has the shape of the full evaluation's (README, *Measured: baselines and SAC residual agents*): 3
scenarios, the 6 baselines and one agent of 3 training seeds, arms 1-3, 30 seeds each; ``--quick`` that of
``evaluate-reaction --quick``: 3 scenarios, 7 policies, one arm, 8 seeds. Random scores (the cost does not depend on
them), ties included. Each round runs both in turn, in alternating order; the table shows the median over rounds of
the IQM CIs of the 4 summary metrics and of the probability of improvement, and checks both give the same bits.
"""

from __future__ import annotations

import argparse
import statistics
import time
from contextlib import contextmanager

import numpy as np
import pandas as pd
from rliable import metrics

from eval.reaction import evaluation
from gmmcd_env.policies.reaction import BASELINES


def frame_of(scenarios: int, arms: int, seeds: int, train_seeds: int) -> pd.DataFrame:
    rng = np.random.default_rng(0)
    rows = []
    for scenario in ("obstacle", "hand", "clamp")[:scenarios]:
        for policy in [*BASELINES, "agent"]:
            for train_seed in range(train_seeds) if policy == "agent" else [np.nan]:
                for arm in range(1, arms + 1):
                    for seed in range(1000, 1000 + seeds):
                        scores = np.round(rng.normal(size=len(evaluation.SUMMARY_METRICS)), 2)  # ties, as in the data
                        rows.append({"scenario": scenario, "policy": policy, "arm_seed": arm, "seed": seed,
                                     "train_seed": train_seed, "success": bool(rng.integers(2)),
                                     **dict(zip(evaluation.SUMMARY_METRICS, scores))})
    return pd.DataFrame(rows)


@contextmanager
def rliables_own():
    """The evaluation with rliable's aggregate_iqm and probability_of_improvement (through scipy)."""
    mine = evaluation.interquartile_mean, evaluation.improvement_probability
    evaluation.interquartile_mean = metrics.aggregate_iqm
    evaluation.improvement_probability = metrics.probability_of_improvement
    try:
        yield
    finally:
        evaluation.interquartile_mean, evaluation.improvement_probability = mine


def statistics_of(frame: pd.DataFrame) -> tuple[float, float, pd.DataFrame]:
    start = time.perf_counter()
    intervals = pd.concat([evaluation.iqm_intervals(frame, m) for m in evaluation.SUMMARY_METRICS], ignore_index=True)
    middle = time.perf_counter()
    improved = evaluation.improvements(frame, ["agent"])
    end = time.perf_counter()
    return middle - start, end - middle, pd.concat([intervals, improved])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    frame = frame_of(3, 1, 8, 1) if args.quick else frame_of(3, 3, 30, 3)
    times: dict[str, list[tuple[float, float]]] = {"rliable (scipy)": [], "eval.reaction.aggregates": []}
    results = {}
    for r in range(args.rounds):
        for name in (list(times) if r % 2 == 0 else list(reversed(times))):
            if name == "rliable (scipy)":
                with rliables_own():
                    iqm, improvement, result = statistics_of(frame)
            else:
                iqm, improvement, result = statistics_of(frame)
            times[name].append((iqm, improvement))
            results[name] = result
    same = results["rliable (scipy)"].equals(results["eval.reaction.aggregates"])
    print(f"{len(frame)} episodes, {evaluation.RLIABLE_RESAMPLES} resamples, {args.rounds} rounds "
          f"(medians, s); the same bits: {same}")
    print("| aggregates | IQM CIs, 4 metrics | probability of improvement | total |")
    print("|---|---:|---:|---:|")
    for name, values in times.items():
        iqm, improvement = (statistics.median(v) for v in zip(*values))
        print(f"| {name} | {iqm:.2f} | {improvement:.2f} | {iqm + improvement:.2f} |")


if __name__ == "__main__":
    main()
