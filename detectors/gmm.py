"""The paper's detector: per joint a Gaussian mixture on (qd_i, r_i) of collision-free data (Sec. III-C/D).

Fitting uses scikit-learn's ``GaussianMixture`` (EM, full covariances), one per joint, with the
number of components K at the elbow of the BIC curve over K = 1..``max_components``.

Elbow rule (the "L-method"): take the best BIC reachable with at most K components (the running
minimum of the curve, so a BIC that rises with K stays flat), scale it to the unit square, draw the
chord from its first to its last point, and take the K farthest below that chord, i.e. where the
curve bends from steep improvement to flat; the model used is the best-BIC one with at most that
many components. A curve that never falls below its chord gives the BIC minimum.

Scoring: score = max over joints of -log rho_i([qd_i, r_i]) (a collision when rho < eps on any
joint, Eq. 11-12). scikit-learn's ``score_samples`` on one sample costs about 0.2 ms per joint here,
0.8 ms of the 500 Hz loop's 2 ms for four joints (``benchmarks/gmm_speed.py``), so ``fit`` packs the
fitted mixtures into arrays and scores them in closed form:
log rho = logsumexp_k(log pi_k - log 2 pi + log det U_k - |(x - mu_k) U_k|^2 / 2), with U_k the
upper-triangular Cholesky factor of the precision (scikit-learn's ``precisions_cholesky_``).
"""

from __future__ import annotations

import numpy as np
from sklearn.mixture import GaussianMixture
from threadpoolctl import threadpool_limits

from detectors.base import SIGNALS, Detector

LOG_2PI = float(np.log(2 * np.pi))


def bic_elbow(bic: np.ndarray) -> int:
    """0-based index of the elbow of a BIC curve (see the module docstring)."""
    bic = np.asarray(bic, dtype=float)
    if len(bic) == 0:
        return 0
    best = np.minimum.accumulate(bic)
    if len(bic) < 3 or np.ptp(best) == 0:
        return int(np.argmin(bic))
    x = np.linspace(0.0, 1.0, len(best))
    y = (best - best.min()) / np.ptp(best)
    below_chord = y[0] + (y[-1] - y[0]) * x - y
    elbow = int(np.argmax(below_chord)) if below_chord.max() > 0 else len(bic) - 1
    return int(np.argmin(bic[: elbow + 1]))


class GMMDetector(Detector):
    """GMM: -log density of (qd_i, r_i) under a Gaussian mixture per joint, largest over joints."""

    track = "paper"

    def __init__(self, max_components: int = 8, n_components: int | None = None, max_samples: int = 20000,
                 random_state: int = 0, threshold: float | None = None, fit_quantile: float = 0.99):
        super().__init__(threshold, fit_quantile)
        self.max_components = max_components
        self.n_components = n_components
        self.max_samples = max_samples
        self.random_state = random_state

    def _fit(self, x: dict[str, np.ndarray]) -> None:
        # BLAS threads only cost time on 2-column data (20x slower on a busy 2-core machine): use one.
        with threadpool_limits(1):
            self._fit_mixtures(x)
        self.n_components_ = [m.n_components for m in self.mixtures_]
        self._pack()

    def _fit_mixtures(self, x: dict[str, np.ndarray]) -> None:
        if self.n_components is None and not (isinstance(self.max_components, int) and self.max_components >= 1):
            raise ValueError(f"max_components: expected an int >= 1, got {self.max_components!r}")
        rng = np.random.default_rng(self.random_state)
        n = len(x["qd"])
        rows = rng.choice(n, self.max_samples, replace=False) if n > self.max_samples else np.arange(n)
        self.mixtures_, self.bic_ = [], []
        for j in range(x["qd"].shape[1]):
            features = np.column_stack([x["qd"][rows, j], x["r"][rows, j]])
            candidates = ([self.n_components] if self.n_components is not None
                          else list(range(1, self.max_components + 1)))
            fits = [GaussianMixture(k, covariance_type="full", random_state=self.random_state).fit(features)
                    for k in candidates]
            bic = np.array([m.bic(features) for m in fits])
            self.bic_.append(bic)
            self.mixtures_.append(fits[bic_elbow(bic)] if self.n_components is None else fits[0])

    def _pack(self) -> None:
        """Mixtures as (joints x K) arrays; joints with fewer components get zero-weight padding.
        The Cholesky factors are stored divided by sqrt(2), so that the squared norm is already halved."""
        shape = (len(self.mixtures_), max(self.n_components_))
        self._m0, self._m1 = np.zeros(shape), np.zeros(shape)
        self._u00, self._u01, self._u11 = np.ones(shape), np.zeros(shape), np.ones(shape)
        self._const = np.full(shape, -np.inf)
        for j, m in enumerate(self.mixtures_):
            k = m.n_components
            u = m.precisions_cholesky_
            self._m0[j, :k], self._m1[j, :k] = m.means_[:, 0], m.means_[:, 1]
            half = u / np.sqrt(2.0)
            self._u00[j, :k], self._u01[j, :k], self._u11[j, :k] = half[:, 0, 0], half[:, 0, 1], half[:, 1, 1]
            self._const[j, :k] = np.log(m.weights_) - LOG_2PI + np.log(u[:, 0, 0]) + np.log(u[:, 1, 1])

    def log_density(self, qd: np.ndarray, r: np.ndarray) -> np.ndarray:
        """log rho_i of each sample and joint (n x joints), equal to the mixtures' score_samples.

        In place on (n x joints x K) arrays, with the max-shifted log-sum-exp written out: scipy's
        general logsumexp costs as much again here."""
        d0 = qd[:, :, None] - self._m0
        d1 = r[:, :, None] - self._m1
        y1 = d0 * self._u01
        d1 *= self._u11
        y1 += d1
        d0 *= self._u00
        d0 *= d0
        y1 *= y1
        y1 += d0
        lp = np.subtract(self._const, y1, out=y1)
        peak = lp.max(axis=2, keepdims=True)
        lp -= peak
        np.exp(lp, out=lp)
        return np.log(lp.sum(axis=2)) + peak[:, :, 0]

    def _score(self, x: dict[str, np.ndarray]) -> np.ndarray:
        return -self.log_density(x["qd"], x["r"]).min(axis=1)

    def update(self, obs: np.ndarray, info: dict) -> float:
        """The closed form for one sample, written out for the 500 Hz loop (no scipy call)."""
        self._check_fitted()
        qd = np.asarray(info[SIGNALS["qd"]], dtype=float)[self._joint_index, None]
        r = np.asarray(info[SIGNALS["r"]], dtype=float)[self._joint_index, None]
        d0 = qd - self._m0
        y0, y1 = d0 * self._u00, d0 * self._u01 + (r - self._m1) * self._u11
        lp = self._const - (y0 * y0 + y1 * y1)
        peak = lp.max(axis=1)
        log_rho = peak + np.log(np.exp(lp - peak[:, None]).sum(axis=1))
        return float(-log_rho.min())
