"""Inverse-dynamics (computed-torque) joint controller on the nominal model, run at 500 Hz.

tau = M(q) (qdd_ref + Kd (qd_ref - qd) + Kp (q_ref - q)) + C(q, qd) qd + g(q), with the measured
angle and the estimated velocity: the controller sees only what the arm's sensors give.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from gmmcd_env.core.constants import N_JOINTS


@dataclass(frozen=True)
class ControllerGains:
    """Closed-loop error dynamics per joint: natural frequency (rad/s) and damping ratio.

    The 25 Hz current loop, the 40 Hz velocity filter and the sample delay, none of which the
    nominal model knows, make the loop oscillate from about 60 rad/s on this arm (uniform 60 rad/s
    does in some episodes, 70 in all; see ``benchmarks/controller_gains.py``). Joints 1 and 2 carry
    most of the arm's inertia, so velocity quantisation noise (times K_d M) limits them first:
    25 rad/s. Joints 3 and 4 are light and
    friction-dominated (0.52 Nm stiction against inertias of a few 1e-3 kg m^2): they get 50 and
    40 rad/s so that stiction costs them less tracking.
    """

    natural_frequency: float | tuple[float, ...] = (25.0, 25.0, 50.0, 40.0)  # one for every joint, or one per joint
    damping_ratio: float = 1.0

    def __post_init__(self) -> None:
        wn = np.asarray(self.natural_frequency, dtype=float)
        if wn.ndim > 1 or wn.size not in (1, N_JOINTS):
            raise ValueError(f"ControllerGains.natural_frequency: expected 1 or {N_JOINTS} values (rad/s), "
                             f"got {self.natural_frequency!r}")
        if np.any(~np.isfinite(wn)) or np.any(wn <= 0) or not (np.isfinite(self.damping_ratio) and self.damping_ratio > 0):
            raise ValueError("ControllerGains: natural frequencies and damping ratio must be positive")

    @property
    def kp(self) -> np.ndarray:
        return np.asarray(self.natural_frequency, dtype=float) ** 2

    @property
    def kd(self) -> np.ndarray:
        return 2.0 * self.damping_ratio * np.asarray(self.natural_frequency, dtype=float)


class ComputedTorqueController:
    """The control law above, with the reference's feed-forward part precomputed per episode."""

    def __init__(self, gains: ControllerGains = ControllerGains()):
        self.gains = gains
        self._feedforward = np.zeros((0, 0))
        self._start = 0

    def prepare(self, q_ref: np.ndarray, qd_ref: np.ndarray, qdd_ref: np.ndarray, start: int = 0) -> None:
        """Take a stretch of reference (steps x n arrays) to track: its row 0 is reference sample ``start``,
        so that a long reference can be handed over a stretch at a time."""
        # one gain per joint, also where one value serves all: the compiled law then has one signature
        joints = np.shape(q_ref)[1:]
        self._kp, self._kd = (np.array(np.broadcast_to(gain, joints), dtype=float) for gain in (self.gains.kp, self.gains.kd))
        self._feedforward = qdd_ref + self._kd * qd_ref + self._kp * q_ref
        self._start = int(start)

    def torque(self, k: int, q: np.ndarray, qd: np.ndarray, mass: np.ndarray, coriolis: np.ndarray,
               gravity: np.ndarray) -> np.ndarray:
        """Torque command at reference sample ``k`` for the measured state, given M, C, g there."""
        return _law(self._feedforward[k - self._start], self._kd, self._kp, q, qd, mass, coriolis, gravity)


@njit(cache=True)
def _law(feedforward, kd, kp, q, qd, mass, coriolis, gravity):  # pragma: no cover - compiled: it runs at 500 Hz
    return np.dot(mass, feedforward - kd * qd - kp * q) + np.dot(coriolis, qd) + gravity
