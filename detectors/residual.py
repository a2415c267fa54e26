"""The paper's threshold baselines: total residual (TR), nominal friction (Nom-f), identified friction (ID-f).

Sign convention. The env's residual estimates tau_int + tau_ext (Eq. 8), and joint friction enters
tau_int opposing the motion: without a collision r ~ -tau_f(qd). The estimated external torque is
therefore r + tau_f(qd) (the paper writes r - tau_f with the opposite sign for r).

Per-joint normalisation (one threshold for all joints). Each joint's estimate is divided by its
standard deviation on the collision-free fitting data, and the score is the largest over joints:
score = max_i |e_i| / s_i. A single threshold then means "so many standard deviations of that
joint's collision-free spread", which is what per-joint thresholds tuned on the same data amount to.
"""

from __future__ import annotations

from dataclasses import fields

import numpy as np
from scipy.optimize import least_squares

from detectors.base import Detector
from gmmcd_env.core.stribeck import NOMINAL_FRICTION, StribeckParams, stribeck_torque
from gmmcd_env.utils.blas import fixed_blas_threads


class _NormalisedResidual(Detector):
    """Joint score |r_i - expected_i(qd_i)| / s_i; score = its max over joints."""

    track = "paper"

    def _expected(self, qd: np.ndarray) -> np.ndarray:
        """The residual each joint shows without a collision (n x joints)."""
        return np.zeros_like(qd)

    def _fit_expected(self, x: dict[str, np.ndarray]) -> None:
        """Learn what ``_expected`` needs (nothing by default)."""

    def _fit(self, x: dict[str, np.ndarray]) -> None:
        self._fit_expected(x)
        self.scale_ = (x["r"] - self._expected(x["qd"])).std(axis=0)
        flat = [j for j, s in zip(self.joints_, self.scale_) if not s > 0]
        if flat:
            raise ValueError(f"{type(self).__name__}.fit: the residual of joint(s) {flat} does not vary in the "
                             "fitting data; cannot normalise it")

    def _joint_scores(self, x: dict[str, np.ndarray]) -> np.ndarray:
        return np.abs(x["r"] - self._expected(x["qd"])) / self.scale_


class TotalResidual(_NormalisedResidual):
    """TR: the total residual against a threshold, tau_int assumed zero."""


class NominalFriction(_NormalisedResidual):
    """Nom-f: the residual with the nominal friction curve of Eq. (13) compensated."""

    def __init__(self, friction: StribeckParams = NOMINAL_FRICTION, threshold: float | None = None,
                 fit_quantile: float = 0.99):
        super().__init__(threshold, fit_quantile)
        self.friction = friction

    def _expected(self, qd: np.ndarray) -> np.ndarray:
        return -stribeck_torque(qd, self.friction)


class IdentifiedFriction(_NormalisedResidual):
    """ID-f: as Nom-f, with Eq. (13)'s parameters identified per joint by least squares on the
    fitting data (bounded: f_s >= f_c >= 0, f_v >= 0, v_s in [1e-4, 10] rad/s), from the nominal
    values."""

    def __init__(self, initial: StribeckParams = NOMINAL_FRICTION, threshold: float | None = None,
                 fit_quantile: float = 0.99):
        super().__init__(threshold, fit_quantile)
        self.initial = initial

    def _fit_expected(self, x: dict[str, np.ndarray]) -> None:
        self.friction_ = [self._identify(x["qd"][:, j], x["r"][:, j]) for j in range(x["qd"].shape[1])]
        # the same parameters with each field an array over the joints (stribeck_torque broadcasts), for one sample
        # at a time (see _expected)
        self._friction_by_joint = StribeckParams(*(np.array([getattr(f, field.name) for f in self.friction_])
                                                   for field in fields(StribeckParams)))

    def _identify(self, qd: np.ndarray, r: np.ndarray) -> StribeckParams:
        p = self.initial

        def unpack(theta: np.ndarray) -> StribeckParams:
            coulomb, excess, viscous, log_vs = theta
            return StribeckParams(coulomb + excess, coulomb, viscous, float(np.exp(log_vs)))

        start = [p.coulomb, p.static - p.coulomb, p.viscous, np.log(p.stribeck_velocity)]
        lower, upper = [0.0, 0.0, 0.0, np.log(1e-4)], [np.inf, np.inf, np.inf, np.log(10.0)]
        with fixed_blas_threads():  # its last bits moved with the machine's cores
            fit = least_squares(lambda th: r + stribeck_torque(qd, unpack(th)), np.clip(start, lower, upper),
                                bounds=(lower, upper))
        return unpack(fit.x)

    def _expected(self, qd: np.ndarray) -> np.ndarray:
        # the online update's one sample: one call over the joints rather than one per joint (the calls, not the
        # arithmetic, cost its 30 us); more rows, as the benchmarks score them: one column at a time, as before
        if len(qd) == 1:
            return -stribeck_torque(qd, self._friction_by_joint)
        return -np.column_stack([stribeck_torque(qd[:, j], f) for j, f in enumerate(self.friction_)])
