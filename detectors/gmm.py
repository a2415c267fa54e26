"""The paper's detector: per joint a Gaussian mixture on (qd_i, r_i) of collision-free data (Sec. III-C/D).

Fitting uses scikit-learn's ``GaussianMixture`` (EM, full covariances), one per joint, on at most
``max_samples`` rows drawn at random. The candidates are K = 1..``max_components``, and
``component_rule`` picks one per joint (``n_components`` instead fixes K on every joint):

- "elbow" (the paper's, ``GMM``): the elbow of the BIC curve, the "L-method": take the best BIC
  reachable with at most K components (the running minimum of the curve, so a BIC that rises with
  K stays flat), scale it to the unit square, draw the chord from its first to its last point, and
  take the K farthest below that chord, i.e. where the curve bends from steep improvement to flat;
  the model used is the best-BIC one with at most that many components. A curve that never falls
  below its chord gives the BIC minimum.
- "bic" (``GMM-bic``): the minimum of the BIC.
- "cv" (``GMM-cv``): the largest held-out log-likelihood. The sampled rows are split into folds by
  episode (the ``episode`` column, when it holds two or more: whole episodes, one per fold up to
  ``cv_folds`` folds) or else by time, into ``cv_folds`` contiguous blocks of the data; never into
  random rows, as samples 2 ms apart are not independent. Each candidate is fitted on all folds
  but one and scored by the mean log-likelihood per sample of the held-out fold (``cv_loglik_``,
  folds x candidates per joint; the folds' training rows thinned to at most ``cv_samples``); the K
  with the best mean over folds wins (a tie goes to the
  smaller K; no 1-SE rule: three folds give too rough a standard error to build on), and the
  model used is that K fitted on all sampled rows.

All three rules fit the same candidates on the same sampled rows; ``detectors.mixture_cache`` keeps
those fits, so the second and third of GMM, GMM-bic and GMM-cv fitted on the same data reuse them.

Scoring: each joint's score is -log rho_i([qd_i, r_i]), the score their largest (a collision when
rho < eps on any joint, Eq. 11-12). scikit-learn's ``score_samples`` on one sample costs about
0.2 ms per joint here, 0.8 ms of the 500 Hz loop's 2 ms for four joints
(``benchmarks/gmm_speed.py``), so ``fit`` packs the fitted mixtures into arrays and scores them in
closed form:
log rho = logsumexp_k(log pi_k - log 2 pi + log det U_k - |(x - mu_k) U_k|^2 / 2), with U_k the
upper-triangular Cholesky factor of the precision (scikit-learn's ``precisions_cholesky_``).
"""

from __future__ import annotations

from collections.abc import Hashable
from typing import Any

import numpy as np
import pandas as pd
from sklearn.mixture import GaussianMixture
from threadpoolctl import threadpool_limits

from detectors.base import Detector
from detectors.mixture_cache import MIXTURES
from gmmcd_env.core.signals import DETECTOR_SIGNALS

LOG_2PI = float(np.log(2 * np.pi))
COMPONENT_RULES = ("elbow", "bic", "cv")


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


def best_held_out(loglik: np.ndarray) -> int:
    """0-based index of the candidate with the best mean over folds of a (folds x candidates) array of
    held-out log-likelihoods; a tie goes to the first (the fewest components)."""
    return int(np.argmax(np.asarray(loglik, dtype=float).mean(axis=0)))


def fold_labels(episodes: np.ndarray | None, n: int, folds: int) -> np.ndarray:
    """The cross-validation fold (0, 1, ...) of each of ``n`` rows: with two or more distinct
    ``episodes``, runs of whole episodes in order of first appearance (one episode per fold when
    there are at most ``folds``), else ``folds`` contiguous blocks of rows."""
    if episodes is not None:
        codes, uniques = pd.factorize(episodes, use_na_sentinel=False)
        if len(uniques) >= 2:
            return codes * min(folds, len(uniques)) // len(uniques)
    return np.arange(n) * folds // n


class GMMDetector(Detector):
    """GMM: -log density of (qd_i, r_i) under a Gaussian mixture per joint, largest over joints; K
    per joint by ``component_rule`` ("elbow", "bic" or "cv", see the module docstring)."""

    track = "paper"

    def __init__(self, max_components: int = 8, n_components: int | None = None, component_rule: str = "elbow",
                 cv_folds: int = 3, max_samples: int = 20000, random_state: int = 0, threshold: float | None = None,
                 fit_quantile: float = 0.99, cv_samples: int = 6000):
        super().__init__(threshold, fit_quantile)
        self.max_components = max_components
        self.n_components = n_components
        self.component_rule = component_rule
        self.cv_folds = cv_folds
        self.cv_samples = cv_samples
        self.max_samples = max_samples
        self.random_state = random_state

    def fit(self, data: pd.DataFrame, y: Any = None) -> GMMDetector:
        """As ``Detector.fit``; the ``episode`` column, if any, sets the folds of the "cv" rule."""
        self._check_frame(data)
        self._episodes = data["episode"].to_numpy() if "episode" in data.columns else None
        try:
            return super().fit(data, y)
        finally:
            del self._episodes

    def _fit(self, x: dict[str, np.ndarray]) -> None:
        self._check_params()
        # BLAS threads only cost time on 2-column data (20x slower on a busy 2-core machine): use one.
        with threadpool_limits(1):
            self._fit_mixtures(x)
        self.n_components_ = [m.n_components for m in self.mixtures_]
        self._pack()

    def shared_fits(self) -> Hashable:
        """The candidate mixtures of every joint's (qd_i, r_i): the same for each rule and for the detectors built on
        them (GMR, its CUSUM, the adapting GMM)."""
        return ("mixtures of (qd, r)", self.max_components, self.n_components, self.max_samples, self.random_state)

    def _check_params(self) -> None:
        if self.n_components is None and not (isinstance(self.max_components, int) and self.max_components >= 1):
            raise ValueError(f"max_components: expected an int >= 1, got {self.max_components!r}")
        if self.component_rule not in COMPONENT_RULES:
            raise ValueError(f"component_rule: expected one of {COMPONENT_RULES}, got {self.component_rule!r}")
        if not (isinstance(self.cv_folds, int) and self.cv_folds >= 2):
            raise ValueError(f"cv_folds: expected an int >= 2, got {self.cv_folds!r}")
        if not (isinstance(self.cv_samples, int) and self.cv_samples >= 10):
            raise ValueError(f"cv_samples: expected an int >= 10, got {self.cv_samples!r}")

    def _fit_mixtures(self, x: dict[str, np.ndarray]) -> None:
        rng = np.random.default_rng(self.random_state)
        n = len(x["qd"])
        rows = rng.choice(n, self.max_samples, replace=False) if n > self.max_samples else np.arange(n)
        candidates = [self.n_components] if self.n_components is not None else list(range(1, self.max_components + 1))
        cv = self.component_rule == "cv"
        folds = fold_labels(self._episodes, n, self.cv_folds)[rows] if cv else None
        self.mixtures_, self.bic_ = [], []
        self.__dict__.pop("cv_loglik_", None)  # a refit under another rule must not keep the last one's
        if cv:
            self.cv_loglik_ = []
        for j in range(x["qd"].shape[1]):
            features = np.column_stack([x["qd"][rows, j], x["r"][rows, j]])
            fits, bics = zip(*(MIXTURES.fit_with_bic(self._unfitted(k), features) for k in candidates))
            self.bic_.append(np.array(bics))
            if cv:
                self.cv_loglik_.append(self._held_out_loglik(features, folds, candidates))
            self.mixtures_.append(fits[self._choice(j)])

    def _unfitted(self, k: int) -> GaussianMixture:
        """The mixture of K components that the rules fit."""
        return GaussianMixture(k, covariance_type="full", random_state=self.random_state)

    def _mixture(self, k: int, features: np.ndarray) -> GaussianMixture:
        """K components fitted on ``features`` (through the cache)."""
        return MIXTURES.fit(self._unfitted(k), features)

    def _held_out_loglik(self, features: np.ndarray, folds: np.ndarray, candidates: list[int]) -> np.ndarray:
        """(folds x candidates): each fold's mean log-likelihood per sample under each candidate
        fitted on the other folds' rows only (every m-th of them, at most ``cv_samples``: the choice of
        K needs far fewer rows than the final fit, and CV fits most of the rule's time)."""
        held_out = [folds == f for f in np.unique(folds)]
        rows = []
        for out in held_out:
            training = features[~out]
            training = training[:: -(-len(training) // self.cv_samples)]
            rows.append([self._mixture(k, training).score(features[out]) for k in candidates])
        return np.array(rows)

    def _choice(self, j: int) -> int:
        """Which candidate joint ``j`` uses (the only one when ``n_components`` is set)."""
        if self.n_components is not None:
            return 0
        if self.component_rule == "elbow":
            return bic_elbow(self.bic_[j])
        if self.component_rule == "bic":
            return int(np.argmin(self.bic_[j]))
        return best_held_out(self.cv_loglik_[j])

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

    def _joint_scores(self, x: dict[str, np.ndarray]) -> np.ndarray:
        return -self.log_density(x["qd"], x["r"])

    def update(self, obs: np.ndarray, info: dict) -> float:
        """The closed form for one sample, written out for the 500 Hz loop (no scipy call)."""
        self._check_fitted()
        qd = np.asarray(info[DETECTOR_SIGNALS["qd"]], dtype=float)[self._joint_index, None]
        r = np.asarray(info[DETECTOR_SIGNALS["r"]], dtype=float)[self._joint_index, None]
        d0 = qd - self._m0
        y0, y1 = d0 * self._u00, d0 * self._u01 + (r - self._m1) * self._u11
        lp = self._const - (y0 * y0 + y1 * y1)
        peak = lp.max(axis=1)
        log_rho = peak + np.log(np.exp(lp - peak[:, None]).sum(axis=1))
        return float(-log_rho.min())


class GMMBic(GMMDetector):
    """GMM-bic: the GMM with K per joint at the minimum of the BIC instead of its elbow."""

    track = "unsupervised"

    def __init__(self, max_components: int = 8, n_components: int | None = None, component_rule: str = "bic",
                 cv_folds: int = 3, max_samples: int = 20000, random_state: int = 0, threshold: float | None = None,
                 fit_quantile: float = 0.99, cv_samples: int = 6000):
        super().__init__(max_components, n_components, component_rule, cv_folds, max_samples, random_state,
                         threshold, fit_quantile, cv_samples)


class GMMCV(GMMDetector):
    """GMM-cv: the GMM with K per joint at the best held-out log-likelihood over episodes (or time blocks)."""

    track = "unsupervised"

    def __init__(self, max_components: int = 8, n_components: int | None = None, component_rule: str = "cv",
                 cv_folds: int = 3, max_samples: int = 20000, random_state: int = 0, threshold: float | None = None,
                 fit_quantile: float = 0.99, cv_samples: int = 6000):
        super().__init__(max_components, n_components, component_rule, cv_folds, max_samples, random_state,
                         threshold, fit_quantile, cv_samples)
