"""Generalized momentum observer, Eq. (7)-(9) of the paper (its update compiled: it runs at 500 Hz).

With p = M(q) qd and beta = g(q) - C(q, qd)^T qd, the residual obeys dr/dt = K_O (tau_int +
tau_ext - r): it follows the total disturbance torque with a first-order lag of 1/K_O (20 ms at
K_O = 50, an 8 Hz bandwidth).

Sign of beta. Eq. (5) defines beta = g + C qd - Mdot qd; with Mdot = C + C^T (Eq. 6) that is
g - C^T qd, the form of De Luca's observer. The sentence after Eq. (6) prints "g + C^T qd", a sign
slip: with it the residual carries an extra 2 C^T qd (0.07 Nm on joint 2 of the ideal arm at
0.8 rad/s, which tests/gmmcd_env/control/test_observer.py detects).

Discretisation. Eq. (9) as printed sums tau_m - beta + r up to the current sample while using the
momentum of that same sample; the torque of the current sample has not acted on that momentum yet,
which leaves an error of K_O dt (tau_m - beta) ~ 10 % of the inertial torque at 500 Hz. The
recursion here sums up to the previous sample, the causal form of the same equation:

    r_k = K_O (p_k - p_0 - sum_{j<k} (tau_m,j - beta_j + r_j) dt)
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numba import njit

DEFAULT_GAIN = 50.0  # 1/s per joint


class MomentumObserver:
    """Residual of the momentum observer, fed one sample per control step.

    ``internal_torque`` optionally models part of tau_int (e.g. ``lambda q, qd: -friction(qd)``);
    it is added to the motor torque so that the residual estimates only what the model leaves out.
    """

    def __init__(self, n: int, dt: float, gain: float | np.ndarray = DEFAULT_GAIN,
                 internal_torque: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None):
        self.n, self.dt = n, float(dt)
        self.gain = np.broadcast_to(np.asarray(gain, dtype=float), (n,)).copy()
        if np.any(self.gain <= 0):
            raise ValueError("MomentumObserver: gain must be positive")
        self.internal_torque = internal_torque
        self.reset(np.eye(n), np.zeros((n, n)), np.zeros(n), np.zeros(n), np.zeros(n))

    def reset(self, mass: np.ndarray, coriolis: np.ndarray, gravity: np.ndarray, q: np.ndarray, qd: np.ndarray) -> None:
        """Start at state (q, qd), where the model gives M, C, g, with a zero residual."""
        p, self._beta = momentum_and_beta(mass, coriolis, gravity, qd)
        self.integral = p  # p_0 + the running sum of Eq. (9)
        self.residual = np.zeros(self.n)
        self._q, self._qd = q, qd

    def update(self, tau_m: np.ndarray, mass: np.ndarray, coriolis: np.ndarray, gravity: np.ndarray, q: np.ndarray,
               qd: np.ndarray) -> np.ndarray:
        """Residual at a new sample (q, qd) where the model gives M, C, g; ``tau_m`` acted since the last."""
        internal = self.internal_torque(self._q, self._qd) if self.internal_torque is not None else None
        self.residual, self._beta = _update(tau_m, self._beta, self.residual, internal, self.integral, self.dt, self.gain,
                                            mass, coriolis, gravity, qd)
        self._q, self._qd = q, qd
        return self.residual


@njit(cache=True)
def momentum_and_beta(mass: np.ndarray, coriolis: np.ndarray, gravity: np.ndarray,
                      qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    """p = M qd and beta = g - C^T qd (Eq. 5 with Mdot = C + C^T)."""
    return np.dot(mass, qd), gravity - np.dot(coriolis.T, qd)


@njit(cache=True)
def _update(tau_m, beta, residual, internal, integral, dt, gain, mass, coriolis, gravity, qd):  # pragma: no cover
    """Eq. (9)'s step (compiled): advances ``integral`` in place; returns the new residual and beta."""
    drive = tau_m - beta + residual
    if internal is not None:
        drive = drive + internal
    integral += drive * dt
    p, beta = momentum_and_beta(mass, coriolis, gravity, qd)
    return gain * (p - integral), beta
