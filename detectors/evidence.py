"""Evidence over time: a two-sided CUSUM of the GMR's normalised deviation, instead of an alarm from one sample.

A push shifts the residual's mean; the noise of a free arm does not. Page's cumulative sum ("Continuous
inspection schemes", Biometrika 41, 1954) is the classical detector of a mean shift, optimal in Lorden's sense
(worst-case delay for a given false-alarm rate) for a known shift. On each joint, with z the GMR's deviation
(``detectors.gmr``) and dt the sample's duration,

    S+ <- max(0, S+ + (z - k) dt),    S- <- max(0, S- + (-z - k) dt),

started at 0 at each episode's first sample; the score is the largest S over joints and both signs (in
standard deviations x seconds, so that it does not depend on the sample rate). A sustained shift of d > k
standard deviations reaches a threshold h after h / (d - k) seconds; a noise excursion has to last to get there.

The reference value k. The textbook choice is half the smallest shift to detect (Montgomery, "Introduction to
statistical quality control", Sec. 9.1), 0.5 here (bench-v2 calls a push observable once its torque exceeds one
standard deviation of the free residual), but it assumes independent samples, and the GMR's deviation of a free
arm is not: it drifts with the state the mixture does not see (50 ms low-passed, |z| > 0.5 for 57-64 % of the
fitting time on joints 3 and 4 of arm 0). k = 2 is the best FP at 90 % TP of k = 0.5-4 on tuning arms 900-905,
which bench-v2 never runs (``benchmarks/cusum_reference.py``). Even so the CUSUM loses to the plain GMR there: a
sum built up during a push decays at only k standard deviations per second after it, and the benchmark counts
that tail as false positives. CUSUM is built to raise one alarm at a change and restart, not to say, sample by
sample, whether a contact is on.

No library runs a CUSUM with episode resets at this cost (scipy's ``lfilter`` is linear), so the recursion is
compiled with numba (``detectors.kernels``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from detectors.base import largest_joint_score, sample_steps
from detectors.gmr import GMRDetector
from gmmcd_env.core.validation import check_number

DEFAULT_REFERENCE = 2.0  # standard deviations, chosen on tuning arms 900-905 (see the module docstring)


class GMRCusum(GMRDetector):
    """GMR-cusum: the two-sided CUSUM of the GMR's deviation on each joint (reference ``reference`` standard
    deviations), largest over joints; reset at each episode's start."""

    def __init__(self, reference: float = DEFAULT_REFERENCE, max_components: int = 8, n_components: int | None = None,
                 component_rule: str = "elbow", cv_folds: int = 3, max_samples: int = 20000, random_state: int = 0,
                 threshold: float | None = None, fit_quantile: float = 0.99, cv_samples: int = 6000):
        super().__init__(max_components, n_components, component_rule, cv_folds, max_samples, random_state,
                         threshold, fit_quantile, cv_samples)
        self.reference = reference

    def fit(self, data: pd.DataFrame, y: Any = None) -> GMRCusum:
        check_number("reference", self.reference, minimum=0.0)
        self._check_frame(data)
        # the threshold's quantile is of the sequential scores (no rows: the base's fit says so)
        self._steps = sample_steps(data, type(self).__name__, "evidence accumulates over time") if len(data) else np.zeros(0)
        try:
            return super().fit(data, y)
        finally:
            del self._steps

    @largest_joint_score
    def score_samples(self, data: pd.DataFrame) -> np.ndarray:
        """The CUSUM statistic at every row, episode by episode in row order (needs ``t``; ``episode`` if several)."""
        return self.joint_scores(data).max(axis=1)

    def joint_scores(self, data: pd.DataFrame) -> np.ndarray:
        """Each joint's CUSUM statistic (the larger of its two signs) at every row (n x joints)."""
        self._check_fitted()
        self._check_frame(data)
        x = self._arrays(data)
        return self._cusum(x, sample_steps(data, type(self).__name__, "evidence accumulates over time"))

    def _joint_scores(self, x: dict[str, np.ndarray]) -> np.ndarray:  # the fit data's, for the threshold's quantile
        return self._cusum(x, self._steps)

    def _cusum(self, x: dict[str, np.ndarray], steps: np.ndarray) -> np.ndarray:
        from detectors.kernels import cusum  # numba, loaded on first use

        # one array layout for every caller, so that one compiled signature serves all (the kernel's arithmetic is
        # the same in any layout): a frame of one joint gives C order, one of several F order
        return cusum(np.ascontiguousarray(self._deviation(x["qd"], x["r"])), steps, float(self.reference))

    def reset(self) -> None:
        self._up = self._down = None
        self._t: float | None = None

    def update(self, obs: np.ndarray, info: dict) -> float:
        self._check_fitted()
        z = self._sample_deviation(info)
        dt = self._sample_step(info)
        if self._up is None:  # an episode's first sample starts the sums, as offline
            self._up, self._down = np.zeros_like(z), np.zeros_like(z)
        from detectors.kernels import cusum_step

        return cusum_step(self._up, self._down, z, dt, float(self.reference))
