"""A higher-dimensional GMM: which features, chosen by held-out likelihood on collision-free data, and what it gives.

    python benchmarks/conditional_gmm_probe.py [--arms 900-905] [--jobs 0]

The paper's GMM models each joint's (qd_i, r_i). The residual of a free arm also depends on what the controller
asks (the torque command tau_cmd_i carries the accelerations and gravity the model errs on) and on the pose
(q_i). This fits, per joint, a Gaussian mixture of (features, r_i) on the low-passed signals (as GMM-lp) and
scores a sample by -log p(r_i | features), the conditional density (the joint density would also alarm on
rare but collision-free states). Which features: the feature set with the highest held-out conditional
log-likelihood of r on collision-free data (each excitation run held out in turn, fitted on the others, K by
the paper's BIC elbow), never a test score. Then every set's FP at 90 % TP on bench-v2's protocol (the paper
tier, its pushes, its observable headline), beside GMM-lp, on as-built tuning arms that bench-v2 never runs.
A probe, not a registered row.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
import pandas as pd
from scipy.special import logsumexp
from sklearn.mixture import GaussianMixture
from threadpoolctl import threadpool_limits

from detectors import Detector, LowPassed, LowPassedGMM
from detectors.base import joint_indices
from detectors.gmm import bic_elbow
from eval.bench.rollouts import arm_frames
from eval.bench.specs import tuning_spec
from eval.cache_dirs import rollout_cache
from eval.cli.common import print_over_arms, tuning_parser
from eval.scoring.evaluation import evaluate

FEATURE_SETS = (("qd",), ("qd", "tau_cmd"), ("qd", "q"), ("qd", "tau_cmd", "q"))
MAX_COMPONENTS, MAX_SAMPLES, SELECTION_SAMPLES = 8, 20000, 6000


def conditional_log_density(mixture: GaussianMixture, x: np.ndarray) -> np.ndarray:
    """log p(last column | the others) of each row under ``mixture`` (full covariances): the joint density less
    the marginal of the leading columns, which is the mixture of the components' leading blocks."""
    d = x.shape[1] - 1
    joint = mixture.score_samples(x)
    parts = []
    for weight, mean, cov in zip(mixture.weights_, mixture.means_, mixture.covariances_):
        block = cov[:d, :d]
        diff = x[:, :d] - mean[:d]
        _, logdet = np.linalg.slogdet(block)
        maha = np.einsum("ni,ij,nj->n", diff, np.linalg.inv(block), diff)
        parts.append(np.log(weight) - 0.5 * (d * np.log(2 * np.pi) + logdet + maha))
    return joint - logsumexp(np.array(parts), axis=0)


def fit_mixture(x: np.ndarray, seed: int = 0) -> GaussianMixture:
    """K = 1..MAX_COMPONENTS, the paper's BIC elbow."""
    with threadpool_limits(1):
        fits = [GaussianMixture(k, covariance_type="full", random_state=seed).fit(x) for k in range(1, MAX_COMPONENTS + 1)]
    return fits[bic_elbow(np.array([m.bic(x) for m in fits]))]


class ConditionalGMM(Detector):
    """Per joint, -log p(r_i | features_i) under a Gaussian mixture of (features_i, r_i) (offline scoring)."""

    track = "unsupervised"

    def __init__(self, features: tuple[str, ...] = ("qd",), random_state: int = 0, threshold: float | None = None,
                 fit_quantile: float = 0.99):
        super().__init__(threshold, fit_quantile)
        self.features = features
        self.random_state = random_state

    @property
    def signals(self) -> tuple[str, ...]:  # type: ignore[override]
        return (*self.features, "r")

    def _columns(self, x: dict[str, np.ndarray], j: int) -> np.ndarray:
        return np.column_stack([x[f][:, j] for f in self.signals])

    def _fit(self, x: dict[str, np.ndarray]) -> None:
        rng = np.random.default_rng(self.random_state)
        self.mixtures_ = []
        for j in range(x["r"].shape[1]):
            data = self._columns(x, j)
            rows = rng.choice(len(data), MAX_SAMPLES, replace=False) if len(data) > MAX_SAMPLES else slice(None)
            self.mixtures_.append(fit_mixture(data[rows], self.random_state))

    def _joint_scores(self, x: dict[str, np.ndarray]) -> np.ndarray:
        return np.column_stack([-conditional_log_density(m, self._columns(x, j)) for j, m in enumerate(self.mixtures_)])


def held_out_loglik(fit: pd.DataFrame, features: tuple[str, ...]) -> float:
    """Mean held-out log p(r | features) per sample and joint of the low-passed collision-free data, each
    excitation run held out in turn (every m-th row of the others fitted, at most SELECTION_SAMPLES)."""
    smoothed = LowPassed(ConditionalGMM(features))._smooth(fit)
    signals = (*features, "r")
    joints = joint_indices(fit, signals)
    scores = []
    for held in fit["episode"].unique():
        train, test = smoothed[smoothed.episode != held], smoothed[smoothed.episode == held]
        for j in joints:
            x_train = train[[f"{s}{j}" for s in signals]].to_numpy()
            x_train = x_train[:: -(-len(x_train) // SELECTION_SAMPLES)]
            mixture = fit_mixture(x_train)
            scores.append(conditional_log_density(mixture, test[[f"{s}{j}" for s in signals]].to_numpy()).mean())
    return float(np.mean(scores))


def main() -> None:
    parser = tuning_parser(__doc__.splitlines()[0])
    args = parser.parse_args()
    spec = tuning_spec(args.arms)
    rows: list[dict[str, Any]] = []
    for arm, fit, test in arm_frames(spec.arms(), rollout_cache(), args.jobs):
        detectors = {"GMM-lp": LowPassedGMM(),
                     **{"cond-lp " + "+".join(f): LowPassed(ConditionalGMM(f)) for f in FEATURE_SETS}}
        for name, detector in detectors.items():
            features = next((f for f in FEATURE_SETS if name.endswith("+".join(f)) and name.startswith("cond")), None)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                row = evaluate(name, detector, fit, test, spec.headline).row()
                loglik = held_out_loglik(fit, features) if features is not None else np.nan
            rows.append({"arm": arm.arm_seed, "detector": name, "held-out log p(r | features)": loglik,
                         "FP@TP90 %": 100 * row["fp_at_tp90"], "median delay ms": row["median_delay_ms"]})
        print(f"arm {arm.arm_seed} done", flush=True)
    print_over_arms(pd.DataFrame(rows), f"bench-v2's protocol on arms {list(args.arms)}, means over arms (the feature "
                    "set to pick is the one with the highest held-out log-likelihood, a collision-free figure)", digits=3)


if __name__ == "__main__":
    main()
