"""Any detector on low-passed signals: trading a few tens of milliseconds of delay for less noise.

``threshold`` and ``fit_quantile`` left at None keep the wrapped detector's own.

On the low-cost arm the residual's noise is broadband (the differentiated 0.1 deg encoder, scaled
by the observer gain) while a collision lasts at least 0.2 s. Each signal the wrapped detector
reads therefore passes a causal first-order low-pass, y_k = a_k y_{k-1} + (1 - a_k) x_k with
a_k = exp(-(t_k - t_{k-1}) / time_constant), started at the first sample of each episode; the
sample period comes from the ``t`` column (offline) or ``info["t"]`` (online), so any sample rate
and uneven sampling work. The default 50 ms is a quarter of the shortest push of the benchmark.
"""

from __future__ import annotations

import warnings
from collections.abc import Hashable
from typing import Any

import numpy as np
import pandas as pd
from scipy.signal import lfilter
from sklearn.base import clone

from detectors.adaptive import AdaptiveGMM
from detectors.base import (
    CollisionInFitDataWarning,
    Detector,
    UnfittedJointsWarning,
    check_finite,
    joint_indices,
    sample_steps,
    shared_fits_key,
)
from detectors.gmm import GMMDetector
from detectors.residual import IdentifiedFriction, TotalResidual
from gmmcd_env.core.signals import DETECTOR_SIGNALS
from gmmcd_env.core.validation import check_number


def low_pass(x: np.ndarray, step: np.ndarray, time_constant: float) -> np.ndarray:
    """Rows of ``x`` through the causal first-order low-pass of ``time_constant`` seconds, started afresh at each
    episode; ``step``: each row's duration since the one before, 0 at an episode's first row (``sample_steps``)."""
    y = np.empty_like(x)
    bounds = [*np.flatnonzero(step == 0.0), len(x)]
    for lo, hi in zip(bounds, bounds[1:]):
        y[lo:hi] = _episode_low_pass(x[lo:hi], step[lo + 1 : hi], time_constant)
    return y


def _episode_low_pass(x: np.ndarray, steps: np.ndarray, time_constant: float) -> np.ndarray:
    """One episode's samples (rows) filtered, given the time steps between them."""
    if len(steps) == 0 or np.ptp(steps) <= 1e-9 * steps.mean():  # evenly sampled: scipy's lfilter
        a = float(np.exp(-steps.mean() / time_constant)) if len(steps) else 0.0
        return lfilter([1.0 - a], [1.0, -a], x, axis=0, zi=a * x[:1])[0]
    # uneven sampling needs a coefficient per sample, which lfilter cannot take: the recursion is
    # written out (about 3 us per sample)
    a = np.exp(-steps / time_constant)
    y = np.empty_like(x)
    y[0] = x[0]
    for k in range(1, len(x)):
        y[k] = a[k - 1] * y[k - 1] + (1.0 - a[k - 1]) * x[k]
    return y


class LowPassed(Detector):
    """The wrapped ``detector`` (default: a fresh ``base``) fitted on and applied to low-passed
    copies of its signals."""

    track = "unsupervised"
    base: type[Detector] = IdentifiedFriction

    def __init__(self, detector: Detector | None = None, time_constant: float = 0.05, threshold: float | None = None,
                 fit_quantile: float | None = None):
        super().__init__(threshold, fit_quantile)
        self.detector = detector
        self.time_constant = time_constant

    @property
    def signals(self) -> tuple[str, ...]:  # type: ignore[override]
        return (self.detector or self.base()).signals

    def fit(self, data: pd.DataFrame, y: Any = None) -> LowPassed:
        check_number("time_constant", self.time_constant, minimum=0.0, strict=True)
        inner = clone(self.detector) if self.detector is not None else self.base()
        inner.set_params(**{k: v for k, v in (("threshold", self.threshold), ("fit_quantile", self.fit_quantile))
                            if v is not None})
        self._check_frame(data)
        self._warn_collisions(data)
        with warnings.catch_warnings():  # warned above, in this detector's name
            warnings.simplefilter("ignore", CollisionInFitDataWarning)
            self.detector_ = inner.fit(self._fitting_signals(data))
        self.joints_, self.threshold_ = inner.joints_, inner.threshold_
        self._keys = [DETECTOR_SIGNALS[p] for p in inner.signals]
        self.reset()
        return self

    def shared_fits(self) -> Hashable | None:
        """The wrapped detector's fits, made on low-passed signals (shared with another wrapper of the same
        time constant only)."""
        inner = shared_fits_key(self.detector or self.base())
        return None if inner is None else ("low-passed", self.time_constant, inner)

    def score_samples(self, data: pd.DataFrame) -> np.ndarray:
        """The wrapped detector's scores of the low-passed ``data``."""
        return self._inner("score_samples", data)

    def joint_scores(self, data: pd.DataFrame) -> np.ndarray:
        """The wrapped detector's joint scores of the low-passed ``data``."""
        return self._inner("joint_scores", data)

    def score_samples_with_joints(self, data: pd.DataFrame) -> tuple[np.ndarray, np.ndarray | None]:
        """Both of the wrapped detector's scores of the low-passed ``data``, the signals low-passed once."""
        cls = type(self)
        if (cls.score_samples is not LowPassed.score_samples or cls.joint_scores is not LowPassed.joint_scores
                or not callable(getattr(self.detector_, "score_samples_with_joints", None))):
            return super().score_samples_with_joints(data)
        return self._inner("score_samples_with_joints", data)

    def _inner(self, method: str, data: pd.DataFrame) -> Any:
        """The wrapped detector's ``method`` on ``data`` with the fitted joints' signals low-passed."""
        self._check_fitted()
        self._check_frame(data)
        self._warn_unfitted_joints(data)
        smoothed = self._smooth(data, self.joints_)
        with warnings.catch_warnings():  # warned above, in this detector's name
            warnings.simplefilter("ignore", UnfittedJointsWarning)
            return getattr(self.detector_, method)(smoothed)

    def reset(self) -> None:
        self._state: dict[str, np.ndarray] | None = None
        self._t: float | None = None
        if hasattr(self, "detector_"):  # a wrapped detector with memory starts its episode too
            self.detector_.reset()

    def update(self, obs: np.ndarray, info: dict[str, Any]) -> float:
        self._check_fitted()
        step = self._sample_step(info)
        if self._state is None:
            self._state = {k: np.array(info[k], dtype=float) for k in self._keys}
        else:
            a = np.exp(-step / self.time_constant)
            for k in self._keys:
                self._state[k] = a * self._state[k] + (1.0 - a) * np.asarray(info[k], dtype=float)
        return self.detector_.update(obs, {**info, **self._state})

    def _fitting_signals(self, data: pd.DataFrame) -> pd.DataFrame:
        """What the wrapped detector is fitted on: ``data`` low-passed."""
        return self._smooth(data)

    def _smooth(self, data: pd.DataFrame, joints: list[int] | None = None) -> pd.DataFrame:
        """``data`` with the signal columns of ``joints`` (default: every joint it has) low-passed, episode
        by episode (in row order)."""
        name = type(self).__name__
        joints = joint_indices(data, self.signals) if joints is None else joints
        if len(data) == 0:
            raise ValueError(f"{name}: data has no rows")
        # an episode's first sample starts the filter (step 0); the gap before it is meaningless
        step = sample_steps(data, name, "sample times set the filter")
        columns = [f"{p}{i}" for p in self.signals for i in joints]
        missing = [c for c in columns if c not in data.columns]
        if missing:
            raise ValueError(f"{name}: data lacks column(s) {missing} (fitted on joints {joints})")
        x = data[columns].to_numpy(dtype=float)
        check_finite(name, x, columns)  # before the filter spreads a NaN over the rest of the episode
        out = data.copy()
        out[columns] = low_pass(x, step, self.time_constant)
        return out


class LowPassedTR(LowPassed):
    """TR on low-passed residuals."""

    base = TotalResidual


class LowPassedIDf(LowPassed):
    """ID-f on low-passed velocities and residuals."""

    base = IdentifiedFriction


class LowPassedGMM(LowPassed):
    """GMM on low-passed velocities and residuals."""

    base = GMMDetector


class LowPassedAdaptiveGMM(LowPassed):
    """GMM-lp-adapt: GMM-lp whose mixtures follow the arm (``detectors.adaptive``)."""

    base = AdaptiveGMM
