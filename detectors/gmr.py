"""Gaussian mixture regression on the paper's mixture: the residual a free arm is expected to show, and how far
each sample is from it.

The paper's GMM (``detectors.gmm``) models the joint density of (qd_i, r_i) on collision-free data and alarms
where it is low. The same mixture also gives the conditional density of r_i given qd_i (Sung, "Gaussian mixture
regression and classification", PhD thesis, Rice University, 2004; Calinon, "A tutorial on task-parameterized
movement learning and retrieval", Intelligent Service Robotics 9(1), 2016, Sec. 2.2): with component k's
responsibility w_k(qd) for the velocity, its regression line m_k(qd) = mu_r,k + S_rq,k / S_qq,k (qd - mu_q,k)
and its conditional variance s2_k = S_rr,k - S_rq,k^2 / S_qq,k,

    E[r | qd]   = sum_k w_k(qd) m_k(qd),
    Var[r | qd] = sum_k w_k(qd) (s2_k + m_k(qd)^2) - E[r | qd]^2.

E[r | qd] is what friction and the model's errors add to the residual of a free arm at that velocity: its
prediction is a friction compensation (``predict_residual``). The detector ``GMR`` alarms on the normalised
deviation |r - E[r | qd]| / sqrt(Var[r | qd]), largest over joints. ``GMR-cusum`` accumulates that deviation
over time (``detectors.evidence``).

No library conditions a fitted scikit-learn mixture (sklearn's ``GaussianMixture`` has no regression), hence the
closed form here. The mixtures are the GMM's own: the same candidates, the same elbow rule and the same cache, so
next to the GMM a GMR costs no extra EM.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from detectors.gmm import LOG_2PI, GMMDetector
from gmmcd_env.core.signals import DETECTOR_SIGNALS


class GMRDetector(GMMDetector):
    """GMR: |r_i - E[r_i | qd_i]| / sd[r_i | qd_i] under the paper's per-joint mixture, largest over joints."""

    track = "unsupervised"

    def _pack(self) -> None:
        """Per joint and component (joints x K, zero-weight padding): the velocity marginal's log-weight terms and
        the regression line's intercept, slope and conditional variance."""
        super()._pack()
        shape = self._m0.shape
        self._q_mean, self._q_precision = np.zeros(shape), np.ones(shape)
        self._q_const = np.full(shape, -np.inf)
        self._r_at_q_mean, self._slope, self._cond_var = np.zeros(shape), np.zeros(shape), np.ones(shape)
        for j, m in enumerate(self.mixtures_):
            k = m.n_components
            cov = m.covariances_
            var_q, cov_qr, var_r = cov[:, 0, 0], cov[:, 0, 1], cov[:, 1, 1]
            self._q_mean[j, :k], self._q_precision[j, :k] = m.means_[:, 0], 1.0 / var_q
            self._q_const[j, :k] = np.log(m.weights_) - 0.5 * (LOG_2PI + np.log(var_q))
            self._r_at_q_mean[j, :k] = m.means_[:, 1]
            self._slope[j, :k] = cov_qr / var_q
            self._cond_var[j, :k] = var_r - cov_qr**2 / var_q
        # rounding can take the mixture's variance below its narrowest component's, never physics
        self._var_floor = self._cond_var.min(axis=1)

    def conditional(self, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """E[r_i | qd_i] and Var[r_i | qd_i] for each sample and joint (``qd``: n x joints)."""
        d = qd[:, :, None] - self._q_mean
        log_w = self._q_const - 0.5 * self._q_precision * d * d
        log_w -= log_w.max(axis=2, keepdims=True)
        w = np.exp(log_w)
        w /= w.sum(axis=2, keepdims=True)
        line = self._r_at_q_mean + self._slope * d
        mean = (w * line).sum(axis=2)
        second = (w * (self._cond_var + line * line)).sum(axis=2)
        return mean, np.maximum(second - mean * mean, self._var_floor)

    def deviation(self, data: pd.DataFrame) -> np.ndarray:
        """The signed normalised deviation (r_i - E[r_i | qd_i]) / sd[r_i | qd_i] of every row and joint
        (n x joints, columns in ``joints_`` order)."""
        self._check_fitted()
        x = self._arrays(data)
        return self._deviation(x["qd"], x["r"])

    def predict_residual(self, data: pd.DataFrame) -> np.ndarray:
        """E[r_i | qd_i]: the residual a collision-free arm shows at each row's velocity (n x joints); ``r`` minus
        it is the friction-compensated external-torque estimate."""
        self._check_fitted()
        return self.conditional(self._arrays(data)["qd"])[0]

    def _deviation(self, qd: np.ndarray, r: np.ndarray) -> np.ndarray:
        mean, var = self.conditional(qd)
        return (r - mean) / np.sqrt(var)

    def _joint_scores(self, x: dict[str, np.ndarray]) -> np.ndarray:
        return np.abs(self._deviation(x["qd"], x["r"]))

    def _sample_deviation(self, info: dict[str, Any]) -> np.ndarray:
        """The deviation of the sample in an env's ``info`` (one per fitted joint)."""
        qd = np.asarray(info[DETECTOR_SIGNALS["qd"]], dtype=float)[self._joint_index]
        r = np.asarray(info[DETECTOR_SIGNALS["r"]], dtype=float)[self._joint_index]
        from detectors.kernels import sample_deviation  # numba, loaded on first use

        return sample_deviation(qd, r, self._q_mean, self._q_precision, self._q_const, self._r_at_q_mean, self._slope,
                                self._cond_var, self._var_floor)

    def update(self, obs: np.ndarray, info: dict) -> float:
        self._check_fitted()
        return float(np.abs(self._sample_deviation(info)).max())
