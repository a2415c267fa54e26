"""False positives before and after the arm changes, with and without online adaptation, on bench-v2's protocol.

    python benchmarks/adaptation.py [--change wear|payload] [--arms 8] [--seconds 120] [--out out/adaptation/wear]

Each as-built arm of bench-v2 (the paper tier, its pushes, its observable headline) is fitted, as in bench-v2,
on its collision-free excitation runs, and tested on two runs of the test motion with the same seeds: as fitted
("before"), and changed ("after"): worn (friction x1.5, the ``worn`` tier's factor: Bittencourt and Axelsson,
IEEE/ASME T-Mech 19(5), 2014) or carrying a payload (0.5 kg at the forearm's tip, the env's ``payload``: a
low-cost 4-DoF arm's rated load, ROBOTIS OpenMANIPULATOR-X). Each detector's threshold is the one that
gives 90 % TP on observable collision time before the change, kept after it, as a deployed detector keeps
its threshold. Reported per detector and
condition, median over arms with the paired difference after - before and its 95 % bootstrap CI over arms:
FP % over the run's second half (the adaptation's 30 s time constant has passed) and over all of it, TP % on
observable time, and TP % on observable press time (the slow "soft" pushes that adaptation may learn as the
arm's new normal). Writes ``adaptation.csv`` (per arm) and ``adaptation.md``.
"""

from __future__ import annotations

import argparse
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.stats import bootstrap

from detectors import GMMDetector, LowPassedAdaptiveGMM, LowPassedGMM
from detectors.adaptive import AdaptiveGMM
from eval.bench.rollouts import ensure_rollouts, load
from eval.bench.specs import BENCHMARKS
from eval.cache_dirs import rollout_cache
from eval.scoring.attribution import observable
from eval.scoring.metrics import roc
from gmmcd_env.core.durations import sample_durations

WORN_FRICTION = 1.5  # the worn tier's friction factor (gmmcd_env.sim.tiers)
PAYLOAD = 0.5  # kg: OpenMANIPULATOR-X's rated payload (ROBOTIS e-Manual, specification), as the env's docstring
CHANGES = ("wear", "payload")
DETECTORS = {"GMM": GMMDetector, "GMM-adapt": AdaptiveGMM, "GMM-lp": LowPassedGMM, "GMM-lp-adapt": LowPassedAdaptiveGMM}


def rates(score: np.ndarray, threshold: float, test: pd.DataFrame, positive: np.ndarray, rows: np.ndarray) -> dict:
    """FP % (free time), TP % (observable time) and TP % on observable press time at ``threshold`` over ``rows``."""
    weight = sample_durations(test["t"].to_numpy(), test["episode"].to_numpy())
    alarm = score >= threshold
    free = ~test["in_collision"].to_numpy(bool) & rows
    seen = positive & rows
    press = seen & (test["push_kind"].to_numpy() == "soft")

    def share(mask):
        return 100.0 * float(weight[mask & alarm].sum() / weight[mask].sum()) if weight[mask].sum() else np.nan

    return {"fp": share(free), "tp": share(seen), "tp_press": share(press)}


def arm_rows(arm, changed_test, paths, seconds: float) -> list[dict]:
    """Every detector's rates on one arm (``changed_test``: the arm's test runs after the change)."""
    fit = load(arm.fit, paths)
    before, after = load(arm.test, paths), load(changed_test, paths)
    rows = []
    for name, cls in DETECTORS.items():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            detector = cls().fit(fit)
            scores = {"before": detector.score_samples(before), "after": detector.score_samples(after)}
        positive = observable(before, fit)
        counted = positive | ~before["in_collision"].to_numpy(bool)
        weight = sample_durations(before["t"].to_numpy(), before["episode"].to_numpy())
        threshold = roc(scores["before"][counted], positive[counted], weight[counted]).threshold_at_tp(0.9)
        for condition, test in (("before", before), ("after", after)):
            positive = observable(test, fit)
            late = test["t"].to_numpy() >= seconds / 2
            whole = np.ones(len(test), bool)
            late_rates = rates(scores[condition], threshold, test, positive, late)
            all_rates = rates(scores[condition], threshold, test, positive, whole)
            rows.append({"arm": arm.arm_seed, "detector": name, "condition": condition,
                         "fp_late": late_rates["fp"], "fp_all": all_rates["fp"], "tp_all": all_rates["tp"],
                         "tp_press_all": all_rates["tp_press"]})
    return rows


def paired(frame: pd.DataFrame, metric: str) -> str:
    wide = frame.pivot_table(index="arm", columns="condition", values=metric)
    difference = (wide["after"] - wide["before"]).dropna().to_numpy()
    if len(difference) < 3:
        return f"{np.median(difference):+.1f}"
    ci = bootstrap((difference,), np.median, confidence_level=0.95, n_resamples=2000, random_state=0,
                   method="percentile").confidence_interval
    return f"{np.median(difference):+.1f} [{ci.low:+.1f}, {ci.high:+.1f}]"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--change", choices=CHANGES, default="wear")
    parser.add_argument("--payload", type=float, default=PAYLOAD, help="kg, for --change payload")
    parser.add_argument("--arms", type=int, default=8, help="bench-v2's first N arms")
    parser.add_argument("--seconds", type=float, default=120.0, help="length of each test run")
    parser.add_argument("--jobs", type=int, default=0)
    parser.add_argument("--out", type=Path, help="default out/adaptation/<change>")
    args = parser.parse_args()
    spec = replace(BENCHMARKS["bench-v2"].with_arms(args.arms), test_episodes=1, test_seconds=args.seconds)
    change, description = (({"friction_scale": WORN_FRICTION}, f"Wear (friction x{WORN_FRICTION})")
                           if args.change == "wear" else
                           ({"payload": args.payload}, f"A payload ({args.payload:g} kg at the forearm's tip)"))
    changed = replace(spec, env={**spec.env, **change})
    out = args.out or Path("out/adaptation") / args.change
    arms = spec.arms()
    changed_tests = {arm.arm_seed: other.test for arm, other in zip(arms, changed.arms())}
    runs = [run for arm in arms for run in (*arm.fit, *arm.test, *changed_tests[arm.arm_seed])]
    paths = ensure_rollouts(runs, rollout_cache(), args.jobs)
    rows = []
    for arm in arms:
        rows += arm_rows(arm, changed_tests[arm.arm_seed], paths, args.seconds)
        print(f"arm {arm.arm_seed} done", flush=True)
    frame = pd.DataFrame(rows)
    out.mkdir(parents=True, exist_ok=True)
    frame.to_csv(out / "adaptation.csv", index=False)
    metrics = {"fp_late": "FP % (second half)", "fp_all": "FP % (whole run)", "tp_all": "TP % (observable)",
               "tp_press_all": "TP % (observable presses)"}
    table = []
    for name in DETECTORS:
        part = frame[frame.detector == name]
        for metric, label in metrics.items():
            medians = part.groupby("condition")[metric].median()
            table.append({"detector": name, "measure": label, "before": round(medians["before"], 2),
                          "after": round(medians["after"], 2), "after - before": paired(part, metric)})
    text = (f"{description} on bench-v2's first {args.arms} arms, {args.seconds:g} s test runs; "
            "threshold at 90 % TP before the change, kept after it; medians over arms, paired differences with "
            "95 % bootstrap CIs over arms.\n\n" + pd.DataFrame(table).to_markdown(index=False) + "\n")
    (out / "adaptation.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
