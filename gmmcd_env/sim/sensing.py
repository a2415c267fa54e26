"""What the controller can measure: a motor-side encoder, and a velocity estimated by differentiating
it at the control rate and low-pass filtering (no torque sensor).

With the two-mass drive (``gmmcd_env.sim.drive``, v1) the encoder reads the rotor's simulated angle; without
it (v0) the rotor has no dynamics and ``Encoder`` places it on a flank of the play itself.

All of this runs every control step, so the per-sample work is compiled (numba), in the same floating-point
operations and order as the plain-float code it replaced (the env's rollouts are unchanged to the bit).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.signal import butter

from gmmcd_env.core.validation import check_int, check_number

ENCODER_RESOLUTION = math.radians(0.1)  # rad at the joint (motor encoder through the 10:1 gear)
CONTROL_RATE_HZ = 500.0


@dataclass(frozen=True)
class SensingConfig:
    """The sensors of a hardware tier: encoder resolution and the velocity filter (the paper's by default)."""

    resolution: float = ENCODER_RESOLUTION  # rad at the joint; 0 = exact angles
    filter_cutoff_hz: float = 40.0  # Butterworth low-pass after the finite difference
    filter_order: int = 2
    backlash_switch_torque: float = 0.05  # Nm: v0 only, transmitted torque that moves the encoder across the play

    def __post_init__(self) -> None:
        check_number("SensingConfig.resolution", self.resolution, minimum=0.0)
        check_number("SensingConfig.filter_cutoff_hz", self.filter_cutoff_hz, minimum=0.0, strict=True)
        if self.filter_cutoff_hz >= CONTROL_RATE_HZ / 2:
            raise ValueError(f"SensingConfig.filter_cutoff_hz: must be below the {CONTROL_RATE_HZ / 2:.0f} Hz "
                             f"Nyquist rate of the control loop, got {self.filter_cutoff_hz}")
        check_int("SensingConfig.filter_order", self.filter_order, minimum=1)
        check_number("SensingConfig.backlash_switch_torque", self.backlash_switch_torque, minimum=0.0)


_NO_PLAY = np.zeros(0)  # what _read is given without play (v1: the drive simulates the rotor)


@njit(cache=True)
def _read(angle, torque, flank, half_play, switch_torque, resolution, inverse):  # pragma: no cover - compiled
    """The motor-side angles (the flank moved by the torque, v0: ``half_play`` not empty) and their rounded counts."""
    n = angle.shape[0]
    motor = angle.copy()
    if half_play.shape[0]:
        for i in range(n):
            if torque[i] > switch_torque:
                flank[i] = 1.0
            elif torque[i] < -switch_torque:
                flank[i] = -1.0
            motor[i] = angle[i] + flank[i] * half_play[i]
    counts = motor.copy()
    if resolution > 0:
        for i in range(n):
            # half to even, as Python's round; + 0.0 turns rint's -0.0 into the 0.0 an integer count gives
            counts[i] = np.rint(motor[i] * inverse) * resolution + 0.0
    return motor, counts


class Encoder:
    """The motor-side encoder of each joint: it rounds the motor's angle to whole counts.

    With the drive train (v1) it is given the rotor's simulated angle and ``play=None``. Without it
    (v0) it is given the link angle and places the motor itself: the motor rests against whichever
    gear flank the transmitted torque presses on, so the motor-side angle is the link angle plus or
    minus half the play, and it crosses the gap within one control step when the torque reverses
    beyond a small switching torque (which stands for the motor-side drag). ``play=None`` /
    ``resolution=0`` switch either effect off.
    """

    def __init__(self, play: list[float] | None, resolution: float, switch_torque: float = 0.05):
        self.half_play = None if play is None else 0.5 * np.asarray(play, dtype=float)
        self.resolution = float(resolution)
        self._inverse = 1.0 / self.resolution if self.resolution > 0 else 0.0
        self.switch_torque = float(switch_torque)
        self.flank = np.ones(0 if play is None else len(play))
        self.motor_angle = np.zeros(0)

    def reset(self, torque) -> None:
        """Motor on the flank the present torque loads."""
        if self.half_play is not None:
            self.flank = np.where(np.asarray(torque, dtype=float) < 0, -1.0, 1.0)

    def read(self, q_link, torque) -> np.ndarray:
        """Encoder readings given the link angles (the motor angles if ``play`` is None) and the torques
        the gearboxes transmit."""
        self.motor_angle, counts = _read(np.asarray(q_link, dtype=float), np.asarray(torque, dtype=float), self.flank,
                                         _NO_PLAY if self.half_play is None else self.half_play, self.switch_torque,
                                         self.resolution, self._inverse)
        return counts


@njit(cache=True)
def _filter(q, previous, sections, state, inv_dt):  # pragma: no cover - compiled
    """Finite difference against ``previous``, then each second-order section in transposed direct form II
    (``state``: sections x joints x 2, advanced in place)."""
    n = q.shape[0]
    x = np.empty(n)
    for i in range(n):
        x[i] = (q[i] - previous[i]) * inv_dt
    for k in range(sections.shape[0]):
        b0, b1, b2, a1, a2 = sections[k, 0], sections[k, 1], sections[k, 2], sections[k, 3], sections[k, 4]
        for i in range(n):
            xi = x[i]
            yi = b0 * xi + state[k, i, 0]
            state[k, i, 0] = b1 * xi - a1 * yi + state[k, i, 1]
            state[k, i, 1] = b2 * xi - a2 * yi
            x[i] = yi
    return x


class VelocityEstimator:
    """Finite difference at the control rate, then an online Butterworth low-pass.

    scipy designs the filter (second-order sections); the per-sample update is compiled (transposed
    direct form II) because ``scipy.signal.lfilter`` costs tens of microseconds per call, too much at 500 Hz.
    """

    def __init__(self, n: int, dt: float, cutoff_hz: float = 40.0, order: int = 2):
        self.dt, self.n = float(dt), n
        self.sos = butter(order, cutoff_hz, fs=1.0 / dt, output="sos")
        self._sections = np.array([(b0, b1, b2, a1, a2) for b0, b1, b2, _, a1, a2 in self.sos], dtype=float)
        self.reset([0.0] * n)

    def reset(self, q, qd=None) -> None:
        """Start at angle ``q`` in steady state at velocity ``qd`` (default at rest)."""
        self.previous = np.array(q, dtype=float)
        x = [0.0] * self.n if qd is None else [float(v) for v in qd]
        self.state = np.zeros((len(self._sections), self.n, 2))  # per section, per joint: [s1, s2]
        for k, (b0, b1, b2, a1, a2) in enumerate(self._sections.tolist()):
            gain = (b0 + b1 + b2) / (1.0 + a1 + a2)
            self.state[k] = [[gain * xi - b0 * xi, b2 * xi - a2 * gain * xi] for xi in x]
            x = [gain * xi for xi in x]

    def update(self, q) -> np.ndarray:
        """Velocity estimate after measuring angle ``q``."""
        q = np.array(q, dtype=float)  # a copy: the next difference must not see the caller's later changes
        x = _filter(q, self.previous, self._sections, self.state, 1.0 / self.dt)
        self.previous = q
        return x
