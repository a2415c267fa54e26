"""A release that knows the observer's free decay: GMM-lp-release whose fast filter restarts where the residual is.

What is left of GMM-lp-release's false positives lies mostly in the first 40 ms after a hard push has let go
(``benchmarks/fp_after_push.py``): the force is gone, yet the residual only decays, r_k = r_{k-1} exp(-K_O dt) (the
momentum observer's own law, dr/dt = K_O (tau_dist - r); DESIGN.md, K_O = 50 per joint), and the fast part's 15 ms
low-pass adds its lag on top. Estimating the force itself (r + (dr/dt) / K_O) would need its noise below the weak
pushes' level, which on this arm it is not (``benchmarks/release_probe.py --lead``).

This asks a question whose evidence grows with the residual's size instead: over each of the last 10, 20 and 40 ms,
does the residual follow the observer's free decay c exp(-K_O (t - t_0)) better than a constant (a held contact)?
Per joint both are one-parameter least-squares fits, compared by their log-likelihood ratio in white noise,
(RSS_constant - RSS_decay) / (2 sigma^2), sigma^2 the variance of the joint's residual about its own low-pass on the
collision-free fitting data. (The mixtures are fitted on the plain low-pass of those runs, which hold no release to
end; so they are GMM-lp-release's fast part's, and shared with it.) Where the largest ratio over the windows exceeds
``level``, the filter's state is set
to the decay fit's present value, if that is nearer zero: the filter then goes on from where the residual is, not
from where it was. A contact that holds fits the constant, so its filter runs as GMM-lp-release's does. Within the
first 40 ms after a release the longest window still holds samples of the contact, and its decay fit, if it is the
likeliest, lies below the residual: the filter then restarts lower still, which ends the alarm no later.

The registered row, ``GMM-lp-decay``, is GMM-lp-release with this filter on its fast part's residual, chosen on the
tuning arms 900-915 (``benchmarks/release_probe.py --decay``; the choice and its numbers are in the README).

``target="level"`` tests instead the observer's response to a step of the disturbance to any level b,
b + c exp(-K_O (t - t_0)) (two parameters against the constant's one), and restarts the filter at b, the disturbance
now, rather than at the residual. On the tuning arms it did worse than the registered row at every level tried
(``benchmarks/release_probe.py --step``; the README has the numbers): it is kept as that probe's candidate.

``target="zero"`` keeps the free-decay test and restarts the filter at zero, the disturbance that a free decay implies,
rather than at the residual, which still carries the observer's lag. On the tuning arms it did no better than the
registered row, tied on arms 900-915 and behind on 916-947 (``benchmarks/release_probe.py --zero``; the README has
the numbers): it is kept as that probe's candidate.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from detectors.base import Detector, joint_indices, sample_steps
from detectors.release import FAST_TIME_CONSTANT, FastRelease
from detectors.smoothed import LowPassed, LowPassedGMM, low_pass
from gmmcd_env.core.validation import check_number

OBSERVER_GAIN = 50.0  # 1/s: K_O of the env's momentum observer (DESIGN.md; gmmcd_env.control.observer.DEFAULT_GAIN)
WINDOWS = (0.01, 0.02, 0.04)  # s: the trailing windows the free decay is tested over
LEVEL = 4.0  # the log-likelihood ratio that counts as free decay (chosen on the tuning arms: see the module docstring)
TARGETS = ("present", "level", "zero")  # where the filter restarts: the decay fit's present value, the level it runs
# to, or zero (the disturbance a free decay implies); the compiled kernels take the index


class RecentSamples:
    """An episode's latest residuals and their times, as many as the longest window needs (the online filter's
    memory): the rows kept always include one sample older than that window, as the offline filter sees."""

    def __init__(self, joints: int, span: float):
        self.span = span
        self.r, self.t, self.count = np.empty((16, joints)), np.empty(16), 0

    def add(self, r: np.ndarray, t: float) -> None:
        if self.count == len(self.t):
            inside = np.flatnonzero(self.t[: self.count] > self.t[self.count - 1] - self.span)
            first = max(int(inside[0]) - 1, 0)
            kept = self.count - first
            if kept >= len(self.t) - 1:  # the window holds more samples than the buffer: grow it
                self.r = np.concatenate([self.r, np.empty_like(self.r)])
                self.t = np.concatenate([self.t, np.empty_like(self.t)])
            self.r[:kept], self.t[:kept] = self.r[first : self.count].copy(), self.t[first : self.count].copy()
            self.count = kept
        self.r[self.count], self.t[self.count] = r, t
        self.count += 1


class FreeDecayLowPassedGMM(LowPassedGMM):
    """The GMM on velocities low-passed at ``time_constant`` and on residuals low-passed with the free-decay restart
    (the module docstring); ``observer_gain`` is the env's K_O; ``target`` where the filter restarts, "present" (the
    decay fit's present value), "level" (the level a step response runs to) or "zero"."""

    def __init__(self, detector: Detector | None = None, time_constant: float = FAST_TIME_CONSTANT,
                 level: float = LEVEL, windows: tuple[float, ...] = WINDOWS, observer_gain: float = OBSERVER_GAIN,
                 target: str = "present", threshold: float | None = None, fit_quantile: float | None = None):
        super().__init__(detector, time_constant, threshold, fit_quantile)
        self.level = level
        self.windows = windows
        self.observer_gain = observer_gain
        self.target = target

    def fit(self, data: pd.DataFrame, y: Any = None) -> FreeDecayLowPassedGMM:
        """Set each joint's residual noise from ``data``, then fit the GMM on the filtered signals."""
        check_number("level", self.level)
        check_number("observer_gain", self.observer_gain, minimum=0.0, strict=True)
        windows = tuple(self.windows)
        if not windows or not all(check_number("windows", w, minimum=0.0, strict=True) for w in windows):
            raise ValueError(f"windows: expected one or more positive durations (s), got {self.windows!r}")
        check_number("time_constant", self.time_constant, minimum=0.0, strict=True)
        if self.target not in TARGETS:
            raise ValueError(f"target: expected one of {TARGETS}, got {self.target!r}")
        self._check_frame(data)
        joints = joint_indices(data, ("r",))
        r = data[[f"r{j}" for j in joints]].to_numpy(dtype=float)
        noise = r - low_pass(r, sample_steps(data, type(self).__name__, "sample times set the filter"), self.time_constant)
        self.variance_ = dict(zip(joints, noise.var(axis=0)))
        self._windows = np.array(windows, dtype=float)
        silent = [j for j in joint_indices(data, self.signals) if not self.variance_[j] > 0.0]
        if silent:
            raise ValueError(f"{type(self).__name__}: the residual of joint(s) {silent} does not vary on the fitting "
                             "data; the free-decay test needs its noise")
        super().fit(data, y)
        self._variance = np.array([self.variance_[j] for j in self.joints_])
        if self.threshold is None:  # the wrapped GMM's own quantile, of the scores as they are given
            self.threshold_ = float(np.quantile(self.score_samples(data), self.detector_.fit_quantile))
        return self

    def _fitting_signals(self, data: pd.DataFrame) -> pd.DataFrame:
        """The plain low-pass: collision-free runs hold no release, so the mixtures are fitted where a restart has no
        contact to end; they are then the plain fast part's (GMM-lp-release's), which the leaderboard's mixture
        cache shares."""
        return LowPassed._smooth(self, data)

    def _smooth(self, data: pd.DataFrame, joints: list[int] | None = None) -> pd.DataFrame:
        """The signals low-passed, the residuals with the free-decay restart."""
        from detectors.kernels import free_decay_low_pass  # numba, loaded on first use

        out = super()._smooth(data, joints)
        joints = list(joints if joints is not None else self.variance_)
        columns = [f"r{i}" for i in joints]
        step = sample_steps(data, type(self).__name__, "sample times set the filter")
        coefficient = np.where(step == 0.0, -1.0, np.exp(-step / self.time_constant))
        variance = np.array([self.variance_[j] for j in joints])
        # C order whatever the frame's (one joint gives C, several F), so that one compiled signature serves all
        out[columns] = free_decay_low_pass(np.ascontiguousarray(data[columns].to_numpy(dtype=float)),
                                           data["t"].to_numpy(dtype=float),
                                           coefficient, float(self.observer_gain), self._windows, variance,
                                           float(self.level), TARGETS.index(self.target))
        return out

    def recent_samples(self) -> RecentSamples:
        """An empty online memory for one episode of the fitted joints."""
        return RecentSamples(len(self.joints_), float(max(self._windows)))

    def restarted_residual(self, recent: RecentSamples, r: np.ndarray, t: float, previous: np.ndarray | None,
                           coefficient: float) -> np.ndarray:
        """The online residual filter's new value, after adding the sample (``r``, ``t``) to ``recent``;
        ``previous`` None at an episode's first sample."""
        from detectors.kernels import free_decay_step  # numba, loaded on first use

        recent.add(r, t)
        if previous is None:
            return np.array(r, dtype=float)
        out = np.empty(len(r))
        free_decay_step(recent.r[: recent.count], recent.t[: recent.count], previous, coefficient,
                        float(self.observer_gain), self._windows, self._variance, float(self.level),
                        TARGETS.index(self.target), out)
        return out

    def reset(self) -> None:
        super().reset()
        self._recent: RecentSamples | None = None

    def update(self, obs: np.ndarray, info: dict[str, Any]) -> float:
        self._check_fitted()
        start = self._state is None
        step = self._sample_step(info)
        if start:
            self._recent = self.recent_samples()
        a = 0.0 if start else float(np.exp(-step / self.time_constant))
        index = self.detector_._joint_index
        residual = np.asarray(info["residual"], dtype=float)[index]
        restarted = self.restarted_residual(self._recent, residual, float(info["t"]),
                                            None if start else self._state["r"], a)
        velocity = np.asarray(info["qd"], dtype=float)
        self._state = {"qd": velocity.copy() if start else a * self._state["qd"] + (1.0 - a) * velocity,
                       "r": restarted}
        full = np.array(info["residual"], dtype=float)
        full[index] = restarted
        return self.detector_.update(obs, {**info, "qd": self._state["qd"], "residual": full})


class FreeDecayRelease(FastRelease):
    """GMM-lp-release whose fast part's residual filter restarts at the observer's free decay
    (``FreeDecayLowPassedGMM``; the module docstring)."""

    def _fast_detector(self) -> LowPassed:
        return super()._fast_detector() if self.fast is not None else FreeDecayLowPassedGMM()

    def _restarted_fast_residual(self, r: np.ndarray, t: float, previous: np.ndarray | None,
                                 coefficient: float) -> np.ndarray | None:
        if not isinstance(self.fast_, FreeDecayLowPassedGMM):
            return None
        if previous is None:
            self._recent = self.fast_.recent_samples()
        return self.fast_.restarted_residual(self._recent, r, t, previous, coefficient)
