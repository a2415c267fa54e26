"""Online adaptation: the paper's mixtures follow a slowly changing arm (wear, a payload) from alarm-free data.

A GMM fitted once goes on flagging the free motion of an arm whose friction has grown or that carries a load:
its density was learnt on the arm as it was. ``AdaptiveGMM`` starts from the fitted mixtures and, after every
sample on which it raises no alarm (score at or below ``threshold_``), takes one step of online EM (Cappe and
Moulines, "On-line expectation-maximization algorithm for latent data models", J. R. Stat. Soc. B 71(3), 2009):
each component's sufficient statistics move towards the sample by its responsibility, with step dt /
``time_constant``, an exponential forgetting of about ``time_constant`` seconds of data. The default 30 s is
many times the longest push of the benchmark (4 s), so a push moves the mixture little; a slow press that
stays below the threshold for long is partly learnt as the arm's new normal (the false negatives adaptation
costs, reported by ``benchmarks/adaptation.py``). Adaptation starts afresh from the fitted mixtures at each
episode (``reset``), so that offline and online scores agree and an episode's scores do not depend on the
ones before it.

``GMM-lp-adapt`` (``detectors.smoothed.LowPassedAdaptiveGMM``) adapts the leaderboard's best row, GMM-lp.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from detectors.base import largest_joint_score, sample_steps
from detectors.gmm import GMMDetector
from gmmcd_env.core.signals import DETECTOR_SIGNALS
from gmmcd_env.core.validation import check_number

DEFAULT_TIME_CONSTANT = 30.0  # s: many times the benchmark's longest push (4 s), see the module docstring
REG_COVAR = 1e-6  # scikit-learn's GaussianMixture default, which the fitted mixtures used


class AdaptiveGMM(GMMDetector):
    """GMM-adapt: the GMM whose per-joint mixtures follow alarm-free samples by online EM (``time_constant`` s)."""

    track = "unsupervised"

    def __init__(self, time_constant: float = DEFAULT_TIME_CONSTANT, max_components: int = 8,
                 n_components: int | None = None, component_rule: str = "elbow", cv_folds: int = 3,
                 max_samples: int = 20000, random_state: int = 0, threshold: float | None = None,
                 fit_quantile: float = 0.99, cv_samples: int = 6000):
        super().__init__(max_components, n_components, component_rule, cv_folds, max_samples, random_state,
                         threshold, fit_quantile, cv_samples)
        self.time_constant = time_constant

    def fit(self, data: pd.DataFrame, y: Any = None) -> AdaptiveGMM:
        """As the GMM's (the threshold from the fitted mixtures' scores); ``t`` is needed to adapt at its pace."""
        check_number("time_constant", self.time_constant, minimum=0.0, strict=True)
        self._check_frame(data)
        if len(data):
            sample_steps(data, type(self).__name__, "it adapts at the pace of time")
        return super().fit(data, y)

    def _pack(self) -> None:
        """The fitted mixtures as packed parameters and sufficient statistics (joints x K x 6 each)."""
        super()._pack()
        self._packed0 = np.stack([self._m0, self._m1, self._u00, self._u01, self._u11, self._const], axis=2)
        stats = np.zeros_like(self._packed0)
        for j, m in enumerate(self.mixtures_):
            k = m.n_components
            w, mu, cov = m.weights_, m.means_, m.covariances_ - REG_COVAR * np.eye(2)
            second = cov + mu[:, :, None] * mu[:, None, :]
            stats[j, :k] = np.column_stack([w, w * mu[:, 0], w * mu[:, 1], w * second[:, 0, 0], w * second[:, 0, 1],
                                            w * second[:, 1, 1]])
        self._stats0 = stats

    @largest_joint_score
    def score_samples(self, data: pd.DataFrame) -> np.ndarray:
        """-log rho under the adapting mixtures, largest over joints, episode by episode in row order."""
        return self.joint_scores(data).max(axis=1)

    def joint_scores(self, data: pd.DataFrame) -> np.ndarray:
        """Each joint's -log rho under its adapting mixture (n x joints)."""
        from detectors.kernels import adapting_mixture_scores  # numba, loaded on first use

        self._check_fitted()
        x = self._arrays(data)
        steps = sample_steps(data, type(self).__name__, "it adapts at the pace of time")
        # C order, as the online update passes: one compiled signature (an episode's rows of a frame in numpy's F
        # order would otherwise compile one per layout, 2-3 s each; the arithmetic is the same).
        qd, r = np.ascontiguousarray(x["qd"]), np.ascontiguousarray(x["r"])
        out = np.empty_like(qd)
        starts = [*np.flatnonzero(steps == 0.0), len(steps)]
        for lo, hi in zip(starts, starts[1:]):
            out[lo:hi] = adapting_mixture_scores(qd[lo:hi], r[lo:hi], steps[lo:hi], self._stats0.copy(),
                                                 self._packed0.copy(), self.threshold_, float(self.time_constant),
                                                 REG_COVAR)
        return out

    def reset(self) -> None:
        self._stats = self._packed = None
        self._t: float | None = None

    def update(self, obs: np.ndarray, info: dict) -> float:
        from detectors.kernels import adapting_mixture_scores

        self._check_fitted()
        qd = np.asarray(info[DETECTOR_SIGNALS["qd"]], dtype=float)[self._joint_index][None, :]
        r = np.asarray(info[DETECTOR_SIGNALS["r"]], dtype=float)[self._joint_index][None, :]
        dt = self._sample_step(info)
        if self._stats is None:  # an episode's first sample: the fitted mixtures, as offline
            self._stats, self._packed = self._stats0.copy(), self._packed0.copy()
        scores = adapting_mixture_scores(qd, r, np.array([dt]), self._stats, self._packed, self.threshold_,
                                         float(self.time_constant), REG_COVAR)
        return float(scores.max())
