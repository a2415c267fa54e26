"""Slow onset, fast release: an alarm only while a slow and a fast low-passed detector both see a contact.

Where GMM-lp's false positives lie (``benchmarks/fp_after_push.py``, tuning arms 900-905): 0.90 of its 0.96
points of FP at 90 % TP come within 0.1 s after a push has ended, while its 50 ms low-pass still holds the
residual above the threshold. A shorter filter ends that tail sooner but lets more of the encoder's noise
through in free motion. ``FastRelease`` keeps both: its score is the smaller of a slow detector's and a fast
one's, so an alarm needs the slow filter's evidence to start and ends as soon as the fast filter has fallen
back (an envelope with a slow attack and a fast release, as in a dynamic-range compressor).

Joint by joint, as every registered row: joint i's score is min(z_slow_i, z_fast_i) and the row's the largest over
joints. The two detectors' scores are on different scales, so each is first put in units of its own collision-free
spread, one unit per detector for all joints (as the GMM's one threshold): z = (s - median) / (q - median), the
median and the ``NORMALISING_QUANTILE`` q of its row scores on the fitting data. Both parts are low-pass wrappers
(``detectors.smoothed.LowPassed``) of memoryless detectors, whose filters this detector runs online itself.

The registered row, ``GMM-lp-release``, is GMM-lp (50 ms) released by the GMM on signals low-passed at 15 ms, chosen
among the candidates of ``benchmarks/release_probe.py`` on the tuning arms 900-915, which bench-v2 never runs: the
lowest mean FP at 90 % TP, where candidates within 0.05 points of the best (a difference 16 arms do not resolve)
count as tied and the shortest median delay among them wins (the numbers are in the README).
(A first choice made on arms 900-905 alone, a fast TR, was far worse than GMM-lp on 4 of bench-v2's 32 arms, up
to 12.5 % FP on arm 28, where it flagged 74 % of the collision time on link 2 at 90 % TP (GMM-lp 93 %): the probe's
arms were then widened to 16, the combination made joint by joint, and the choice made again.)
"""

from __future__ import annotations

import warnings
from collections.abc import Hashable
from typing import Any

import numpy as np
import pandas as pd
from sklearn.base import clone

from detectors.base import (
    CollisionInFitDataWarning,
    Detector,
    UnfittedJointsWarning,
    largest_joint_score,
    shared_fits_key,
)
from detectors.gmm import GMMDetector
from detectors.smoothed import LowPassed, LowPassedGMM
from gmmcd_env.core.signals import DETECTOR_SIGNALS

NORMALISING_QUANTILE = 0.99  # the quantile that sets each score's unit: the detectors' own default threshold
FAST_TIME_CONSTANT = 0.015  # s, the release filter's (chosen on the tuning arms, see the module docstring)


class FastRelease(Detector):
    """Per joint min(z_slow, z_fast) of a ``slow`` low-passed detector (default GMM-lp, 50 ms) and a ``fast`` one
    (default the GMM on signals low-passed at 15 ms), each in units of its own collision-free spread; the score is
    the largest over joints."""

    track = "unsupervised"

    def __init__(self, slow: LowPassed | None = None, fast: LowPassed | None = None, threshold: float | None = None,
                 fit_quantile: float = 0.99):
        super().__init__(threshold, fit_quantile)
        self.slow = slow
        self.fast = fast

    @property
    def signals(self) -> tuple[str, ...]:  # type: ignore[override]
        parts = (self._slow_detector(), self._fast_detector())
        return tuple(dict.fromkeys(p for d in parts for p in d.signals))

    def _slow_detector(self) -> LowPassed:
        return clone(self.slow, safe=False) if self.slow is not None else LowPassedGMM()

    def _fast_detector(self) -> LowPassed:
        return clone(self.fast, safe=False) if self.fast is not None else LowPassedGMM(time_constant=FAST_TIME_CONSTANT)

    def fit(self, data: pd.DataFrame, y: Any = None) -> FastRelease:
        """Fit both detectors on ``data`` and set each one's unit from its scores there."""
        if not 0.0 < self.fit_quantile < 1.0:
            raise ValueError(f"fit_quantile: expected a fraction in (0, 1), got {self.fit_quantile!r}")
        self._check_frame(data)
        self._warn_collisions(data)
        parts = {"slow": self._slow_detector(), "fast": self._fast_detector()}
        for name, part in parts.items():
            inner = (part.detector or part.base()) if isinstance(part, LowPassed) else None
            if inner is None or type(inner).reset is not Detector.reset:  # a detector with memory overrides reset
                raise ValueError(f"FastRelease: {name} must be a low-pass wrapper (detectors.smoothed.LowPassed) of a "
                                 f"memoryless detector, got {part!r}")
        with warnings.catch_warnings():  # warned above, in this detector's name
            warnings.simplefilter("ignore", CollisionInFitDataWarning)
            for name, part in parts.items():
                try:
                    part.fit(data)
                except ValueError as err:  # both parts are low-passed GMMs by default: say which one
                    raise ValueError(f"FastRelease ({name} part): {err}") from err
        self.slow_, self.fast_ = parts.values()
        if list(self.slow_.joints_) != list(self.fast_.joints_):
            raise ValueError(f"FastRelease: the slow detector fitted joints {list(self.slow_.joints_)}, the fast one "
                             f"{list(self.fast_.joints_)}; both must read the same joints")
        self.joints_ = list(self.slow_.joints_)
        self._joint_index = np.asarray(self.joints_) - 1
        # read once: update runs at 500 Hz
        self._part_signals = [d.detector_.signals for d in (self.slow_, self.fast_)]
        self._signals_read = tuple(dict.fromkeys(p for part in self._part_signals for p in part))
        slow, fast = self._part_scores(data)
        self.units_ = [self._unit("slow", slow.max(axis=1)), self._unit("fast", fast.max(axis=1))]
        self._units = np.array(self.units_).ravel()
        score = self._combine(slow, fast).max(axis=1)
        self.threshold_ = (float(self.threshold) if self.threshold is not None
                           else float(np.quantile(score, self.fit_quantile)))
        self._compiled = all(type(d.detector_) is GMMDetector for d in (self.slow_, self.fast_))
        if self._compiled:  # both GMMs (the registered row): the compiled update
            self._packed = [np.stack([d._m0, d._m1, d._u00, d._u01, d._u11, d._const], axis=2)
                            for d in (self.slow_.detector_, self.fast_.detector_)]
        self.reset()
        return self

    @staticmethod
    def _unit(name: str, scores: np.ndarray) -> tuple[float, float]:
        """(median, quantile - median) of a detector's scores on collision-free data."""
        median, high = np.quantile(scores, [0.5, NORMALISING_QUANTILE])
        if not high > median:
            raise ValueError(f"FastRelease: the {name} detector's scores on the fitting data do not spread "
                             f"(median {median!r}, {NORMALISING_QUANTILE} quantile {high!r}); cannot put them in units")
        return float(median), float(high - median)

    def shared_fits(self) -> Hashable | None:
        """The slow detector's fits (GMM-lp's by default), the larger share: the fast filter's mixtures are its own."""
        return shared_fits_key(self._slow_detector())

    @largest_joint_score
    def score_samples(self, data: pd.DataFrame) -> np.ndarray:
        """The largest joint score of every row."""
        return self.joint_scores(data).max(axis=1)

    def joint_scores(self, data: pd.DataFrame) -> np.ndarray:
        """min(z_slow, z_fast) of every row and joint (n x joints)."""
        self._check_fitted()
        self._check_frame(data)
        self._warn_unfitted_joints(data)
        return self._combine(*self._part_scores(data))

    def _part_scores(self, data: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
        """The slow and the fast detector's joint scores of ``data``."""
        with warnings.catch_warnings():  # warned in this detector's name
            warnings.simplefilter("ignore", UnfittedJointsWarning)
            return self.slow_.joint_scores(data), self.fast_.joint_scores(data)

    def _combine(self, slow: np.ndarray, fast: np.ndarray) -> np.ndarray:
        (slow_median, slow_unit), (fast_median, fast_unit) = self.units_
        return np.minimum((slow - slow_median) / slow_unit, (fast - fast_median) / fast_unit)

    def reset(self) -> None:
        self._t: float | None = None
        self._states: dict[str, np.ndarray] = {}

    def _restarted_fast_residual(self, r: np.ndarray, t: float, previous: np.ndarray | None,
                                 coefficient: float) -> np.ndarray | None:
        """The fast part's residual filter after the sample ``r`` at ``t``, for a fast part whose filter is not a
        plain low-pass (``detectors.free_decay``); None: the plain low-pass, which ``update`` advances itself."""
        return None

    def update(self, obs: np.ndarray, info: dict[str, Any]) -> float:
        self._check_fitted()
        start = self._t is None
        step = self._sample_step(info)
        signals = {p: np.asarray(info[DETECTOR_SIGNALS[p]], dtype=float)[self._joint_index] for p in self._signals_read}
        coefficients = [0.0 if start else float(np.exp(-step / d.time_constant)) for d in (self.slow_, self.fast_)]
        if self._compiled:
            from detectors.kernels import release_sample_score  # numba, loaded on first use

            if start:  # each filter starts at the episode's first sample
                self._states = {"slow": np.array([signals["qd"], signals["r"]]),
                                "fast": np.array([signals["qd"], signals["r"]])}
            restarted = self._restarted_fast_residual(signals["r"], float(info["t"]),
                                                      None if start else self._states["fast"][1], coefficients[1])
            if restarted is not None:
                self._states["fast"][1] = restarted
            return release_sample_score(signals["qd"], signals["r"], self._states["slow"], self._states["fast"],
                                        *coefficients, *self._packed, self._units, restarted is None)
        restarted = (self._restarted_fast_residual(signals["r"], float(info["t"]),
                                                   None if start else self._states["fast r"], coefficients[1])
                     if "r" in self._part_signals[1] else None)
        scores = []
        for name, part, part_signals, a in zip(("slow", "fast"), (self.slow_, self.fast_), self._part_signals,
                                               coefficients):
            state = {p: signals[p] if start else a * self._states[f"{name} {p}"] + (1.0 - a) * signals[p]
                     for p in part_signals}
            if name == "fast" and restarted is not None:
                state["r"] = restarted
            self._states.update({f"{name} {p}": value for p, value in state.items()})
            scores.append(part.detector_._joint_scores({p: value[None, :] for p, value in state.items()}))
        return float(self._combine(*scores).max())
