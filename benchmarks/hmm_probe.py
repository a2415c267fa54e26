"""Evidence over time by a hidden Markov model over free motion and contact: a probe on tuning arms.

    python benchmarks/hmm_probe.py [--arms 900-905] [--jobs 0] [--wide | --raw]

Issue 17 asks for evidence over time: CUSUM (GMR-cusum, registered), an HMM over free and contact, or a short
filter. CUSUM raises one alarm at a change and decays slowly after it; an HMM's posterior says, sample by sample,
whether a contact is on, and it falls back as soon as the samples look free again. Per joint a two-state HMM
(Rabiner, "A tutorial on hidden Markov models", Proc. IEEE 77, 1989), filtered forward in log-odds:

- free: the paper's mixture of (qd_i, r_i) on collision-free data (the GMM's, or GMM-lp's on signals low-passed at
  a short time constant); contact: the same mixture with the residual's variance widened by ``contact_torque``^2, i.e.
  an unknown external torque of that spread added to the free residual (the convolution of each component with
  N(0, s^2) in r, in closed form). The per-sample evidence is ``evidence_weight`` x their log-likelihood ratio: the
  free residual is not white, and a weight below 1 counts its correlated samples as fewer;
- the transitions: contacts start at a rate 1 / ``free_seconds`` and end at 1 / ``contact_seconds``;
- the score: the posterior log-odds of contact. Its prediction step bounds it between log(a / (1 - a)) and
  log((1 - b) / b) (a, b the per-step switching probabilities), so after a contact it needs only as many free
  samples as the bound's height over their evidence, not a filter's decay: the release a plain low-pass lacks.

It prints bench-v2's headline (FP at 90 % TP on observable time, median delay) of the candidates beside GMM-lp,
GMM-lp-release and GMM-lp-decay on as-built tuning arms that bench-v2 never runs: by default the chain on the
signals low-passed at 15 ms (GMM-lp-release's fast part) and on GMM-lp-decay's restarted ones; ``--wide`` other
transition rates and filters of 10 and 20 ms; ``--raw`` the chain on the raw signals (the GMM's own mixtures).
A probe: none of it is registered.

On arms 900-915 (2026-12-22; GMM-lp 1.01 %, GMM-lp-release 0.55 %, GMM-lp-decay 0.45 % in the same runs) the chain on
the 15 ms signals gives 0.53-0.73 % (0.55-0.61 at w = 0.3, 34-37 ms; 0.53-0.55 at w = 0.1, 44-48 ms), 0.56-0.60 %
with the other rates and filters, and on GMM-lp-decay's restarted signals 0.44 % (w = 0.3, 36 ms) and 0.41 % (w =
0.1, 46 ms): the release the -lp rows already have, no more. On the raw signals (arms 900 and 901 only, a first
screen) it gives 10-16 %: the raw residual is far from the independent samples the chain assumes.
"""

from __future__ import annotations

import copy
import warnings
from typing import Any

import numpy as np
import pandas as pd
from numba import njit
from sklearn.base import clone

from detectors import FastRelease, FreeDecayLowPassedGMM, FreeDecayRelease, GMMDetector, LowPassedGMM
from detectors.base import Detector, sample_steps
from detectors.smoothed import LowPassed
from eval.bench.rollouts import ensure_rollouts
from eval.bench.specs import ArmRuns, tuning_spec
from eval.cache_dirs import rollout_cache
from eval.cli.common import candidate_rows, print_over_arms, tuning_parser
from eval.parallel import parallel_map


@njit(cache=False)
def forward_log_odds(llr: np.ndarray, steps: np.ndarray, on_rate: float, off_rate: float) -> np.ndarray:
    """Each joint's posterior log-odds of contact after every sample (n x joints), restarted at the chain's
    stationary odds where ``steps`` is 0 (an episode's first sample). Written out: no library filters a
    two-state chain with per-sample steps and episode restarts in place (hmmlearn fits, it does not stream)."""
    n, joints = llr.shape
    out = np.empty_like(llr)
    prior = np.log(on_rate / off_rate)
    for j in range(joints):
        odds = prior
        for k in range(n):
            dt = steps[k]
            if dt <= 0.0:
                predicted = prior
            else:
                a, b = -np.expm1(-on_rate * dt), -np.expm1(-off_rate * dt)
                p = 1.0 / (1.0 + np.exp(-min(max(odds, -500.0), 500.0)))
                c = p * (1.0 - b) + (1.0 - p) * a
                predicted = np.log(c) - np.log1p(-c)
            odds = predicted + llr[k, j]
            out[k, j] = odds
    return out


def widened(gmm: GMMDetector, spread: float) -> GMMDetector:
    """A copy of ``gmm`` whose components' residual variance is widened by ``spread``^2 (each component convolved
    with N(0, spread^2) in r), repacked for its closed-form log-density."""
    out = copy.deepcopy(gmm)
    for m in out.mixtures_:
        covariances = m.covariances_.copy()
        covariances[:, 1, 1] += spread**2
        m.covariances_ = covariances
        m.precisions_cholesky_ = np.stack([np.linalg.inv(np.linalg.cholesky(c)).T for c in covariances])
    out._pack()
    return out


class FreeContactHMM(Detector):
    """HMM: per joint the posterior log-odds of contact of a two-state chain over free motion and contact (module
    docstring); the score their largest."""

    def __init__(self, inner: LowPassed | None = None, contact_torque: float = 2.0, evidence_weight: float = 1.0,
                 free_seconds: float = 2.0, contact_seconds: float = 1.0, threshold: float | None = None,
                 fit_quantile: float = 0.99):
        super().__init__(threshold, fit_quantile)
        self.inner, self.contact_torque, self.evidence_weight = inner, contact_torque, evidence_weight
        self.free_seconds, self.contact_seconds = free_seconds, contact_seconds

    def fit(self, data: pd.DataFrame, y: Any = None) -> FreeContactHMM:
        inner = GMMDetector() if self.inner is None else clone(self.inner)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            self.inner_ = inner.fit(data)
        self.free_ = inner if self.inner is None else inner.detector_
        self.contact_ = widened(self.free_, self.contact_torque)
        self.joints_ = inner.joints_
        self.threshold_ = float(np.quantile(self.score_samples(data), self.fit_quantile))
        return self

    def score_samples(self, data: pd.DataFrame) -> np.ndarray:
        return self.joint_scores(data).max(axis=1)

    def joint_scores(self, data: pd.DataFrame) -> np.ndarray:
        signals = data if self.inner is None else self.inner_._smooth(data, self.joints_)
        x = self.free_._arrays(signals)
        llr = self.evidence_weight * (self.contact_.log_density(x["qd"], x["r"])
                                      - self.free_.log_density(x["qd"], x["r"]))
        steps = sample_steps(data, "HMM", "the chain steps with time")
        return forward_log_odds(np.ascontiguousarray(llr), steps, 1.0 / self.free_seconds, 1.0 / self.contact_seconds)


def hmm_candidates(kind: str = "fast") -> dict[str, Detector]:
    """The reference rows and the HMM candidates of ``kind`` ("fast", "wide" or "raw"), by name."""
    out: dict[str, Detector] = {"GMM-lp": LowPassedGMM(), "GMM-lp-release": FastRelease(),
                                "GMM-lp-decay": FreeDecayRelease()}
    if kind == "raw":
        for spread in (1.0, 3.0):
            for weight in (1.0, 0.3, 0.1):
                out[f"HMM raw, s {spread:g}, w {weight:g}"] = FreeContactHMM(None, spread, weight)
    elif kind == "wide":
        for free, contact in ((5.0, 1.0), (2.0, 0.3), (10.0, 0.3)):
            out[f"HMM 15 ms, s 1, w 0.3, T {free:g}/{contact:g} s"] = FreeContactHMM(
                LowPassedGMM(time_constant=0.015), 1.0, 0.3, free_seconds=free, contact_seconds=contact)
        for tc in (0.01, 0.02):
            out[f"HMM {tc * 1e3:g} ms, s 1, w 0.3"] = FreeContactHMM(LowPassedGMM(time_constant=tc), 1.0, 0.3)
    else:
        for spread in (0.5, 1.0, 2.0):
            for weight in (0.3, 0.1, 0.03):
                out[f"HMM 15 ms, s {spread:g}, w {weight:g}"] = FreeContactHMM(LowPassedGMM(time_constant=0.015),
                                                                               spread, weight)
        for weight in (0.3, 0.1):
            out[f"HMM restarted 15 ms, s 1, w {weight:g}"] = FreeContactHMM(FreeDecayLowPassedGMM(), 1.0, weight)
    return out


def arm_rows(arm: ArmRuns, paths: dict, headline: str, kind: str) -> list[dict]:
    """Every candidate's FP at 90 % TP and median delay on one arm (a worker's task)."""
    return candidate_rows(arm, paths, headline, hmm_candidates(kind))


def main() -> None:
    parser = tuning_parser(__doc__.splitlines()[0])
    kind = parser.add_mutually_exclusive_group()
    kind.add_argument("--wide", action="store_const", const="wide", dest="kind", help="other rates and filters")
    kind.add_argument("--raw", action="store_const", const="raw", dest="kind", help="on the raw signals")
    args = parser.parse_args()
    spec = tuning_spec(args.arms)
    arms = spec.arms()
    paths = ensure_rollouts([run for arm in arms for run in (*arm.fit, *arm.test)], rollout_cache(), args.jobs)
    per_arm = parallel_map(arm_rows, [(arm, paths, spec.headline, args.kind or "fast") for arm in arms], args.jobs)
    print_over_arms(pd.DataFrame([row for rows in per_arm for row in rows]),
                    f"bench-v2's protocol on arms {list(args.arms)}: mean over arms (FP@TP90 on observable time)")


if __name__ == "__main__":
    main()
