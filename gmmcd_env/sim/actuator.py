"""The actuators: torque command -> saturation -> current command -> 25 Hz current loop -> joint torque.

The controller converts its torque command to a current with the datasheet torque constant; the
motor then turns the current into torque with its own (different) constant. Motor current is not
measured, so the observer only ever sees the command.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from gmmcd_env.sim.arm import MAX_TORQUE
from gmmcd_env.sim.as_built import DATASHEET_TORQUE_CONSTANT

CURRENT_LOOP_HZ = 25.0  # the paper's current-loop bandwidth (Section IV-A)


@dataclass(frozen=True)
class ActuatorConfig:
    """Actuator limits and dynamics shared by all joints."""

    max_torque: float = MAX_TORQUE  # Nm, saturation of the command
    bandwidth_hz: float = CURRENT_LOOP_HZ  # current loop, first order
    datasheet_torque_constant: float = DATASHEET_TORQUE_CONSTANT  # Nm/A
    saturation: bool = True
    current_loop: bool = True

    @property
    def time_constant(self) -> float:
        """Current-loop time constant, 1 / (2 pi bandwidth)."""
        return 1.0 / (2.0 * math.pi * self.bandwidth_hz)


@njit(cache=True)
def _step(tau_cmd, current, torque_constant, decay, average, limit, inv_kt):  # pragma: no cover - compiled
    """The joint torque averaged over one held step; advances ``current`` in place."""
    n = tau_cmd.shape[0]
    out = np.empty(n)
    for i in range(n):
        target = min(max(tau_cmd[i], -limit), limit) * inv_kt
        i0 = current[i]
        out[i] = (target + (i0 - target) * average) * torque_constant[i]
        current[i] = target + (i0 - target) * decay
    return out


class Actuators:
    """All joints' actuators, stepped once per held command of length ``dt``.

    The current loop is integrated exactly; ``step`` returns the torque averaged over the step,
    which gives the joint the same impulse as the exponential current would. The step is compiled: it
    runs every control step.
    """

    def __init__(self, torque_constant: np.ndarray, dt: float, config: ActuatorConfig = ActuatorConfig()):
        self.config = config
        self.torque_constant = np.array(torque_constant, dtype=float)
        self.current = np.zeros(len(self.torque_constant))
        if config.current_loop:
            a = dt / config.time_constant
            self._decay, self._average = math.exp(-a), (1.0 - math.exp(-a)) / a
        else:
            self._decay, self._average = 0.0, 0.0
        self._limit = config.max_torque if config.saturation else math.inf
        self._inv_kt = 1.0 / config.datasheet_torque_constant

    def current_command(self, tau_cmd) -> np.ndarray:
        """Current (A) the drive is asked for, given torque commands (Nm), after saturation."""
        return np.clip(np.asarray(tau_cmd, dtype=float), -self._limit, self._limit) * self._inv_kt

    def reset(self, tau_cmd) -> None:
        """Start in steady state under ``tau_cmd`` (the arm was already holding itself)."""
        self.current = self.current_command(tau_cmd)

    def torque(self) -> np.ndarray:
        """Joint torque the present currents produce."""
        return self.current * self.torque_constant

    def step(self, tau_cmd) -> np.ndarray:
        """Hold ``tau_cmd`` for one step; return the joint torque averaged over it."""
        return _step(np.asarray(tau_cmd, dtype=float), self.current, self.torque_constant, self._decay, self._average,
                     self._limit, self._inv_kt)
