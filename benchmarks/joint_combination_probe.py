"""How the joints' scores are combined into one: the largest (every registered row) against joint-wise units and sums.

    python benchmarks/joint_combination_probe.py [--arms 900-915] [--jobs 0]

Every registered row alarms on the largest of its joints' scores, each joint's score in one unit shared by all
joints. Two things that choice ignores:

- the joints' free scores do not spread alike (joint 3, light and friction-dominated, sticks and slips), so one
  joint's tail can hold most of the false positives while another's holds few; putting each joint in its own unit
  (its median and 99.9 % quantile on the collision-free fitting runs) spends the false-positive budget evenly;
- a contact's external torque J^T F loads every joint between the base and the contact point at once, while a free
  motion's outliers (a stick-slip, a backlash crossing) come one joint at a time: summing evidence over joints would
  favour the first (the joint coupling issue 17 says no row models).

It prints bench-v2's headline (FP at 90 % TP on observable time, median delay) of GMM-lp and GMM-lp-decay, each
with its joints combined by: the registered largest; the largest in joint-wise units; the sum of the two largest in
joint-wise units; the sum of all four in joint-wise units (each floored at its median, so a quiet joint adds 0, not
a negative); and a soft maximum, log sum exp (z / 0.5) x 0.5. On as-built tuning arms that bench-v2 never runs. A
probe: none of it is registered.

On arms 900-915 (2026-12-25), GMM-lp and GMM-lp-decay: the largest 1.01 and 0.45 %; the largest in joint units 0.94
and 0.43; the two largest 0.98 and 0.46; the sum 1.00 and 0.48; the soft maximum 0.95 and 0.43 (median delays within
2 ms of the registered ones). Joint units gain a few hundredths of a point; sums gain nothing.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
import pandas as pd
from sklearn.base import clone

from detectors import FreeDecayRelease, LowPassedGMM
from detectors.base import Detector
from eval.bench.rollouts import ensure_rollouts
from eval.bench.specs import ArmRuns, tuning_spec
from eval.cache_dirs import rollout_cache
from eval.cli.common import candidate_rows, print_over_arms, tuning_parser
from eval.parallel import parallel_map

RULES = ("largest", "largest, joint units", "two largest, joint units", "sum, joint units", "soft max, joint units")
UNIT_QUANTILE = 0.999  # a joint's unit: its median to this quantile of its scores on the fitting runs
SOFT_MAX_TEMPERATURE = 0.5  # in joint units


class JointCombination(Detector):
    """``inner``'s joint scores combined by ``rule`` (one of ``RULES``) into a row's score."""

    def __init__(self, inner: Detector | None = None, rule: str = "largest", threshold: float | None = None,
                 fit_quantile: float = 0.99):
        super().__init__(threshold, fit_quantile)
        self.inner, self.rule = inner, rule

    def fit(self, data: pd.DataFrame, y: Any = None) -> JointCombination:
        if self.rule not in RULES:
            raise ValueError(f"rule: expected one of {RULES}, got {self.rule!r}")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            self.inner_ = clone(self.inner).fit(data)
        self.joints_ = list(self.inner_.joints_)
        free = self.inner_.joint_scores(data)
        median, high = np.quantile(free, [0.5, UNIT_QUANTILE], axis=0)
        self.median_, self.unit_ = median, high - median
        self.threshold_ = float(np.quantile(self.score_samples(data), self.fit_quantile))
        return self

    def joint_scores(self, data: pd.DataFrame) -> np.ndarray:
        raw = self.inner_.joint_scores(data)
        return raw if self.rule == "largest" else (raw - self.median_) / self.unit_

    def score_samples(self, data: pd.DataFrame) -> np.ndarray:
        z = self.joint_scores(data)
        if self.rule in ("largest", "largest, joint units"):
            return z.max(axis=1)
        if self.rule == "two largest, joint units":
            return np.sort(z, axis=1)[:, -2:].sum(axis=1)
        if self.rule == "sum, joint units":
            return np.maximum(z, 0.0).sum(axis=1)
        return SOFT_MAX_TEMPERATURE * np.logaddexp.reduce(z / SOFT_MAX_TEMPERATURE, axis=1)


def combination_candidates() -> dict[str, Detector]:
    """Every row and rule, by name."""
    rows = {"GMM-lp": LowPassedGMM(), "GMM-lp-decay": FreeDecayRelease()}
    return {f"{name}, {rule}": JointCombination(row, rule) for name, row in rows.items() for rule in RULES}


def arm_rows(arm: ArmRuns, paths: dict, headline: str) -> list[dict]:
    """Every candidate's FP at 90 % TP and median delay on one arm (a worker's task)."""
    return candidate_rows(arm, paths, headline, combination_candidates())


def main() -> None:
    args = tuning_parser(__doc__.splitlines()[0]).parse_args()
    spec = tuning_spec(args.arms)
    arms = spec.arms()
    paths = ensure_rollouts([run for arm in arms for run in (*arm.fit, *arm.test)], rollout_cache(), args.jobs)
    per_arm = parallel_map(arm_rows, [(arm, paths, spec.headline) for arm in arms], args.jobs)
    print_over_arms(pd.DataFrame([row for rows in per_arm for row in rows]),
                    f"bench-v2's protocol on arms {list(args.arms)}: mean over arms (FP@TP90 on observable time)")


if __name__ == "__main__":
    main()
