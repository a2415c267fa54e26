"""The cable harness running outside the arm: its elastic pull and drag on the joints.

The cable bends across the joints it spans, so it pulls each joint back towards a rest
configuration (a stiffness matrix, coupled across neighbouring joints) and drags against motion
(a damping matrix). Its mass is merged into the links by ``gmmcd_env.sim.as_built``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit


@dataclass(frozen=True)
class CableParams:
    """Symmetric positive semi-definite stiffness (Nm/rad) and damping (Nm s/rad), rest pose (rad)."""

    stiffness: np.ndarray
    damping: np.ndarray
    rest: np.ndarray

    def __post_init__(self) -> None:
        n = len(self.rest)
        for name in ("stiffness", "damping"):
            m = np.asarray(getattr(self, name), dtype=float)
            if m.shape != (n, n) or not np.allclose(m, m.T) or np.linalg.eigvalsh(m).min() < -1e-12:
                raise ValueError(f"CableParams.{name} must be a symmetric positive semi-definite {n}x{n} matrix")
            object.__setattr__(self, name, m)
        object.__setattr__(self, "rest", np.asarray(self.rest, dtype=float))
        object.__setattr__(self, "_rest_torque", self.stiffness @ self.rest)

    @classmethod
    def none(cls, n: int) -> CableParams:
        """No cable: zero torque everywhere."""
        return cls(np.zeros((n, n)), np.zeros((n, n)), np.zeros(n))

    def torque(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Joint torque the cable exerts at configuration ``q`` and velocity ``qd``."""
        return _torque(self._rest_torque, self.stiffness, self.damping, q, qd)


@njit(cache=True)
def _torque(rest_torque, stiffness, damping, q, qd):  # pragma: no cover - compiled: it runs every control step
    return rest_torque - np.dot(stiffness, q) - np.dot(damping, qd)
