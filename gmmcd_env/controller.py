"""Inverse-dynamics (computed-torque) joint controller on the nominal model, run at 500 Hz.

tau = M(q) (qdd_ref + Kd (qd_ref - qd) + Kp (q_ref - q)) + C(q, qd) qd + g(q), with the measured
angle and the estimated velocity: the controller sees only what the arm's sensors give.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ControllerGains:
    """Closed-loop error dynamics per joint: natural frequency (rad/s) and damping ratio.

    25 rad/s (4 Hz) stays well below the 25 Hz current loop and the 40 Hz velocity filter, which
    the nominal model does not know about, and well above the 0.5 Hz reference motion.
    """

    natural_frequency: float = 25.0
    damping_ratio: float = 1.0

    @property
    def kp(self) -> float:
        return self.natural_frequency**2

    @property
    def kd(self) -> float:
        return 2.0 * self.damping_ratio * self.natural_frequency


class ComputedTorqueController:
    """The control law above, with the reference's feed-forward part precomputed per episode."""

    def __init__(self, gains: ControllerGains = ControllerGains()):
        self.gains = gains
        self._feedforward = np.zeros((0, 0))

    def prepare(self, q_ref: np.ndarray, qd_ref: np.ndarray, qdd_ref: np.ndarray) -> None:
        """Take a reference (steps x n arrays) to track."""
        g = self.gains
        self._feedforward = qdd_ref + g.kd * qd_ref + g.kp * q_ref

    def torque(self, k: int, q: np.ndarray, qd: np.ndarray, mass: np.ndarray, coriolis: np.ndarray,
               gravity: np.ndarray) -> np.ndarray:
        """Torque command at reference sample ``k`` for the measured state, given M, C, g there."""
        g = self.gains
        return mass @ (self._feedforward[k] - g.kd * qd - g.kp * q) + coriolis @ qd + gravity
